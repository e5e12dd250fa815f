//! What the driver did with an operator's `DRIVER_CONTROL`, as data its heartbeat carries
//! (counters `armed`, `robot_link`, `control_utime` and `control_result`), so that
//! `bound arm`, `bound status` and teleop read the state instead of matching the
//! heartbeat's free text.
//!
//! The driver refuses to arm while the robot is silent: arming tells the operator that
//! servo commands reach the robot, which is not true without a live link, and a robot
//! that comes back must not start moving on an ARM given while nobody could see it.

use crate::arm_auth::Refusal;
use bound_types::bound::ProcessStatus;

/// The robot counts as silent after this long without a valid reply, ms: 25 cycles of the
/// A1's 500 Hz loop (50 at 1 kHz), far above a healthy link's 1-2 ms and below the time an
/// operator waits for `bound arm`.
pub const ROBOT_SILENT_MS: f64 = 50.0;

/// Heartbeat counter: 1 while armed, else 0.
pub const ARMED: &str = "armed";
/// Heartbeat counter: 1 while the robot replied within [`ROBOT_SILENT_MS`], else 0.
pub const ROBOT_LINK: &str = "robot_link";
/// Heartbeat counter: `utime` of the last DRIVER_CONTROL handled (0: none yet).
pub const CONTROL_UTIME: &str = "control_utime";
/// Heartbeat counter: [`ControlResult`] of that request, as its code.
pub const CONTROL_RESULT: &str = "control_result";
/// Heartbeat counter: ARM requests refused because the robot was silent.
pub const REFUSED_NO_ROBOT: &str = "refused_arms_no_robot";

/// What the driver did with a DRIVER_CONTROL request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlResult {
    /// Armed by this request.
    Armed,
    /// The same request as the last accepted one again (`bound arm` repeats it): no change.
    Repeat,
    /// Disarmed (whatever it was before).
    Disarmed,
    /// ARM refused: the driver has no arm key.
    RefusedNoKey,
    /// ARM refused: unsigned, or signed with another key.
    RefusedBadCode,
    /// ARM refused: older than the last accepted, or not fresh.
    RefusedReplayed,
    /// ARM refused: no reply from the robot for this many ms (none at all: -1).
    RefusedNoRobot { silent_ms: i64 },
}

impl ControlResult {
    pub fn from_refusal(r: Refusal) -> ControlResult {
        match r {
            Refusal::NoKey => ControlResult::RefusedNoKey,
            Refusal::BadCode => ControlResult::RefusedBadCode,
            Refusal::Replayed => ControlResult::RefusedReplayed,
        }
    }

    /// The heartbeat's code: 1 armed, 2 repeat, 3 disarmed, 4-6 key refusals, and for a
    /// silent robot 1000 + the silence in ms (1000 - 1 when it never replied).
    pub fn code(self) -> i64 {
        match self {
            ControlResult::Armed => 1,
            ControlResult::Repeat => 2,
            ControlResult::Disarmed => 3,
            ControlResult::RefusedNoKey => 4,
            ControlResult::RefusedBadCode => 5,
            ControlResult::RefusedReplayed => 6,
            ControlResult::RefusedNoRobot { silent_ms } => NO_ROBOT_BASE + silent_ms,
        }
    }

    pub fn from_code(code: i64) -> Option<ControlResult> {
        Some(match code {
            1 => ControlResult::Armed,
            2 => ControlResult::Repeat,
            3 => ControlResult::Disarmed,
            4 => ControlResult::RefusedNoKey,
            5 => ControlResult::RefusedBadCode,
            6 => ControlResult::RefusedReplayed,
            c if c >= NO_ROBOT_BASE - 1 => ControlResult::RefusedNoRobot { silent_ms: c - NO_ROBOT_BASE },
            _ => return None,
        })
    }

    /// Whether the request was refused.
    pub fn refused(self) -> bool {
        !matches!(self, ControlResult::Armed | ControlResult::Repeat | ControlResult::Disarmed)
    }
}

const NO_ROBOT_BASE: i64 = 1000;

impl std::fmt::Display for ControlResult {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ControlResult::Armed => write!(f, "armed"),
            ControlResult::Repeat => write!(f, "armed (the request again)"),
            ControlResult::Disarmed => write!(f, "disarmed"),
            ControlResult::RefusedNoKey => write!(f, "not armed: the driver has no arm key (`bound arm --init`, copy the key to its computer, restart it)"),
            ControlResult::RefusedBadCode => write!(f, "not armed: the request is not signed with the driver's arm key"),
            ControlResult::RefusedReplayed => write!(f, "not armed: the request is older than the last one accepted, or not fresh (check both computers' clocks)"),
            ControlResult::RefusedNoRobot { silent_ms: -1 } => {
                write!(f, "not armed: no reply from the robot yet (is it on, and is the driver's --robot address right?)")
            }
            ControlResult::RefusedNoRobot { silent_ms } => write!(f, "not armed: no reply from the robot for {silent_ms} ms"),
        }
    }
}

/// The driver's arming as its heartbeat tells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArmingState {
    pub armed: bool,
    pub robot_link: bool,
    /// The last request handled: its utime and what was done with it.
    pub last: Option<(i64, ControlResult)>,
}

impl ArmingState {
    /// Read from a driver's heartbeat; `None` if it is not one (no `armed` counter).
    pub fn of(s: &ProcessStatus) -> Option<ArmingState> {
        let armed = s.counter(ARMED)? != 0;
        let robot_link = s.counter(ROBOT_LINK).unwrap_or(0) != 0;
        let utime = s.counter(CONTROL_UTIME).unwrap_or(0);
        let last = s.counter(CONTROL_RESULT).and_then(ControlResult::from_code).filter(|_| utime != 0);
        Some(ArmingState { armed, robot_link, last: last.map(|r| (utime, r)) })
    }

    /// What the driver did with the request of `utime`, once its heartbeat says.
    pub fn answer_to(&self, utime: i64) -> Option<ControlResult> {
        self.last.filter(|(u, _)| *u == utime).map(|(_, r)| r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_result_survives_its_code() {
        for r in [
            ControlResult::Armed,
            ControlResult::Repeat,
            ControlResult::Disarmed,
            ControlResult::RefusedNoKey,
            ControlResult::RefusedBadCode,
            ControlResult::RefusedReplayed,
            ControlResult::RefusedNoRobot { silent_ms: -1 },
            ControlResult::RefusedNoRobot { silent_ms: 0 },
            ControlResult::RefusedNoRobot { silent_ms: 4321 },
        ] {
            assert_eq!(ControlResult::from_code(r.code()), Some(r), "{r:?}");
        }
        assert_eq!(ControlResult::from_code(0), None);
        assert_eq!(ControlResult::from_code(7), None);
    }

    #[test]
    fn the_state_reads_from_the_counters_and_answers_only_its_request() {
        let s = ProcessStatus::heartbeat(
            "a1-driver",
            ProcessStatus::DEGRADED,
            "whatever the text says".into(),
            0.0,
            0,
            &[(ARMED, 0), (ROBOT_LINK, 0), (CONTROL_UTIME, 77), (CONTROL_RESULT, 1000 + 120)],
        );
        let a = ArmingState::of(&s).unwrap();
        assert!(!a.armed && !a.robot_link);
        assert_eq!(a.answer_to(77), Some(ControlResult::RefusedNoRobot { silent_ms: 120 }));
        assert_eq!(a.answer_to(78), None);
        let other = ProcessStatus::heartbeat("wbc", ProcessStatus::RUNNING, "armed".into(), 0.0, 0, &[]);
        assert_eq!(ArmingState::of(&other), None, "a heartbeat without the counter is not a driver's");
    }
}
