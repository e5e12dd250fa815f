//! The deadman: an operator link that goes quiet stops the robot.
//!
//! A `USER_COMMAND` with `deadman_ms > 0` (what `bound teleop` sends, several
//! times a second) is in force only while such commands keep coming: once
//! none has come for `deadman_ms`, the command acted on becomes [`Deadman::fallback`]
//! (stand, or damping on a real robot) until the operator is heard again. A
//! command with `deadman_ms = 0` (`bound send`, scripted runs and experiments
//! that send one command and expect it to stay) holds until replaced.
//!
//! The clock is the caller's (microseconds, monotonic), read where the command
//! was received: the wall clock of a real-time loop. Lockstep runs have no
//! deadman: their operator answers every tick by construction.

use bound_types::bound::UserCommand;

/// What happens to the robot when the link is lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fallback {
    Stand,
    Damping,
}

/// Watches the operator's link.
#[derive(Debug, Clone, Default)]
pub struct Deadman {
    /// When the last command came (caller's clock, µs), and its `deadman_ms`.
    heard: Option<(i64, i32)>,
    lapsed: bool,
    /// Times the link lapsed.
    pub trips: u64,
}

impl Deadman {
    pub fn new() -> Deadman {
        Deadman::default()
    }

    /// A command came at `now_us`.
    pub fn heard(&mut self, cmd: &UserCommand, now_us: i64) {
        self.heard = Some((now_us, cmd.deadman_ms));
        self.lapsed = false;
    }

    /// Whether the link has lapsed at `now_us`; true once per lapse is counted in `trips`.
    pub fn lapsed(&mut self, now_us: i64) -> bool {
        let expired = self.heard.is_some_and(|(at, ms)| ms > 0 && now_us.saturating_sub(at) > i64::from(ms) * 1000);
        if expired && !self.lapsed {
            self.trips += 1;
        }
        self.lapsed = expired;
        expired
    }

    /// Whether the link is lapsed now (as of the last [`Deadman::lapsed`]).
    pub fn is_lapsed(&self) -> bool {
        self.lapsed
    }

    /// The command to act on while the link is lapsed: `last` with the mode `to`
    /// and no speed (the template stays).
    pub fn fallback(last: &UserCommand, to: Fallback) -> UserCommand {
        let mode = match to {
            Fallback::Stand => UserCommand::MODE_STAND,
            Fallback::Damping => UserCommand::MODE_DAMPING,
        };
        UserCommand { mode, vx_mps: 0.0, vy_mps: 0.0, yaw_rate_radps: 0.0, ..last.clone() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(deadman_ms: i32) -> UserCommand {
        UserCommand { mode: UserCommand::MODE_BOUND, vx_mps: 2.0, deadman_ms, ..Default::default() }
    }

    #[test]
    fn a_quiet_link_lapses_after_deadman_ms_and_recovers_when_heard() {
        let mut d = Deadman::new();
        assert!(!d.lapsed(10_000_000), "nothing heard: nothing to lapse (the loops damp until heard)");
        d.heard(&cmd(300), 0);
        assert!(!d.lapsed(300_000), "exactly deadman_ms: still in force");
        assert!(d.lapsed(300_001));
        assert!(d.lapsed(400_000));
        assert_eq!(d.trips, 1, "one lapse, counted once");
        d.heard(&cmd(300), 500_000);
        assert!(!d.lapsed(600_000) && !d.is_lapsed());
        assert!(d.lapsed(900_000));
        assert_eq!(d.trips, 2);
    }

    #[test]
    fn a_command_without_a_deadman_holds_until_replaced() {
        let mut d = Deadman::new();
        d.heard(&cmd(0), 0);
        assert!(!d.lapsed(i64::MAX));
        // A streamed command, then a one-off: the one-off holds.
        d.heard(&cmd(100), 0);
        d.heard(&cmd(0), 50_000);
        assert!(!d.lapsed(10_000_000));
        assert_eq!(d.trips, 0);
    }

    #[test]
    fn the_fallback_keeps_the_template_and_stops() {
        let last = UserCommand { template_id: UserCommand::TEMPLATE_LIP, yaw_rate_radps: 0.5, ..cmd(300) };
        let s = Deadman::fallback(&last, Fallback::Stand);
        assert_eq!((s.mode, s.template_id, s.vx_mps, s.yaw_rate_radps), (UserCommand::MODE_STAND, 1, 0.0, 0.0));
        assert_eq!(Deadman::fallback(&last, Fallback::Damping).mode, UserCommand::MODE_DAMPING);
    }
}
