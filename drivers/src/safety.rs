//! The driver's safety layer: the last step between the bus and the robot.
//!
//! [`Safety::output`] turns the latest `A1_COMMAND` into the twelve motor
//! commands actually sent, under these rules (in this order):
//! - no command yet, or none fresher than `watchdog_ms`: damping (kd only,
//!   no position gain) until commands return;
//! - `MODE_OFF`: motors stopped (no torque); `MODE_DAMPING`: damping;
//! - `MODE_SERVO` while not armed (or after a protection trip): damping;
//! - a command with a non-finite value: damping, counted;
//! - otherwise the servo command with the position target clamped to the
//!   URDF joint limits, the gains to what the fixed point carries, and the
//!   feed-forward torque limited so that feed-forward plus the PD term
//!   (predicted from the latest measured state) stays within
//!   `torque_limit_nm`; a PD term that alone exceeds it has its gains scaled
//!   down to the limit.
//!
//! [`Safety::observe`] runs the SDK's protections on each measured state
//! while the servo command is going out: PositionProtect (a joint within
//! `position_margin_rad` of a limit) and PowerProtect (the SDK's up/down
//! counter on `Σ|τ·dq|`). The SDK stops the program on a trip; here a trip
//! disarms (damping) and is kept, with its reason, until the operator arms
//! again. A joint already within twice the margin when servoing starts (a
//! folded leg at start-up sags to about -149.5° under damping, a1.md's
//! pitfall) is exempt until it is twice the margin out, so a folded robot
//! can still stand up.
//! While damping, nothing drives the joints, so nothing is checked.

use crate::config::DriverConfig;
use crate::protocol::{LowState, MotorCmd, KD_MAX, KP_MAX, MODE_SERVO, MOTORS};
use bound_model::{Leg, Robot};
use bound_types::bound::A1Command;

/// Why a protection stopped the robot.
#[derive(Debug, Clone, PartialEq)]
pub enum Trip {
    Position { joint: usize, q_rad: f32, lower_rad: f32, upper_rad: f32 },
    Power { watts: f32, limit_w: f32 },
}

impl std::fmt::Display for Trip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Trip::Position { joint, q_rad, lower_rad, upper_rad } => {
                let leg = Leg::ALL[joint / 3];
                write!(
                    f,
                    "position protection: {} at {q_rad:.3} rad, within the margin of its limits [{lower_rad:.3}, {upper_rad:.3}]",
                    leg.joint_name(joint % 3)
                )
            }
            Trip::Power { watts, limit_w } => write!(f, "power protection: {watts:.0} W over the {limit_w:.0} W limit"),
        }
    }
}

/// What the motors were sent this cycle, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// The (limited) servo command.
    Servo,
    /// Motors stopped, as commanded (`MODE_OFF`).
    Off,
    /// Damping, as commanded (`MODE_DAMPING`).
    Damping,
    /// Damping: no command has arrived yet.
    NoCommand,
    /// Damping: the latest command is older than the watchdog.
    Watchdog,
    /// Damping: a servo command while not armed.
    NotArmed,
    /// Damping: a protection tripped (not armed since).
    Tripped,
    /// Damping: the command held a non-finite value or an unknown mode.
    BadCommand,
}

/// Counters of the safety layer.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SafetyCounters {
    /// Cycles damped because the latest command was too old (while armed).
    pub watchdog_cycles: u64,
    pub clamped_torques: u64,
    pub clamped_positions: u64,
    pub bad_commands: u64,
    pub trips: u64,
}

pub struct Safety {
    cfg: DriverConfig,
    lower_rad: [f32; MOTORS],
    upper_rad: [f32; MOTORS],
    armed: bool,
    trip: Option<Trip>,
    power_count: u32,
    exempt: [bool; MOTORS],
    /// The last output was the servo command (the protections watch only then).
    servoing: bool,
    measured: Option<([f32; MOTORS], [f32; MOTORS])>,
    pub counters: SafetyCounters,
}

/// A joint within this many margins of a limit when servoing starts is exempt
/// from PositionProtect until it is that far out: standing up from a folded
/// pose first pushes the calves further into their stops (measured with the
/// fake robot: from -2.60 to -2.615 rad, inside the -2.61 margin).
const EXEMPT_BAND: f32 = 2.0;

/// Largest value of PowerProtect's counter (safety.h).
const POWER_COUNT_MAX: u32 = 10;

impl Safety {
    /// Limits from `robot` (the URDF), settings from `cfg`; starts disarmed.
    pub fn new(cfg: DriverConfig, robot: &Robot) -> Safety {
        let limits: Vec<(f64, f64)> = Leg::ALL.iter().flat_map(|&l| robot.leg_limits(l)).collect();
        Safety {
            cfg,
            lower_rad: std::array::from_fn(|i| limits[i].0 as f32),
            upper_rad: std::array::from_fn(|i| limits[i].1 as f32),
            armed: false,
            trip: None,
            power_count: 0,
            exempt: [false; MOTORS],
            servoing: false,
            measured: None,
            counters: SafetyCounters::default(),
        }
    }

    pub fn armed(&self) -> bool {
        self.armed
    }

    /// The protection that tripped since the last arming, if any.
    pub fn trip(&self) -> Option<&Trip> {
        self.trip.as_ref()
    }

    /// Allows servo commands; clears a trip.
    pub fn arm(&mut self) {
        self.armed = true;
        self.trip = None;
        self.power_count = 0;
    }

    pub fn disarm(&mut self) {
        self.armed = false;
    }

    /// Whether joint `i` at `q` is within `margins` protection margins of a limit.
    fn near_limit(&self, i: usize, q: f32, margins: f32) -> bool {
        let m = margins * self.cfg.position_margin_rad as f32;
        q < self.lower_rad[i] + m || q > self.upper_rad[i] - m
    }

    fn trip_now(&mut self, trip: Trip) {
        self.trip = Some(trip);
        self.armed = false;
        self.counters.trips += 1;
    }

    /// Takes a measured state: remembers it for the torque limit and, while
    /// armed, runs PositionProtect and PowerProtect.
    pub fn observe(&mut self, s: &LowState) {
        let q: [f32; MOTORS] = std::array::from_fn(|i| s.motors[i].q_rad);
        let dq: [f32; MOTORS] = std::array::from_fn(|i| s.motors[i].dq_radps);
        self.measured = Some((q, dq));
        if !(self.armed && self.servoing) {
            return;
        }
        for i in 0..MOTORS {
            let near = self.near_limit(i, q[i], 1.0);
            if self.exempt[i] {
                self.exempt[i] = self.near_limit(i, q[i], EXEMPT_BAND);
            } else if near {
                let (lower_rad, upper_rad) = (self.lower_rad[i], self.upper_rad[i]);
                return self.trip_now(Trip::Position { joint: i, q_rad: q[i], lower_rad, upper_rad });
            }
        }
        let watts: f32 = s.motors[..MOTORS].iter().map(|m| (m.tau_est_nm * m.dq_radps).abs()).sum();
        let limit_w = self.cfg.power_limit_w() as f32;
        self.power_count = if watts > limit_w {
            (self.power_count + 1).min(POWER_COUNT_MAX)
        } else {
            self.power_count.saturating_sub(1)
        };
        if self.power_count > self.cfg.power_trip_count {
            self.trip_now(Trip::Power { watts, limit_w });
        }
    }

    /// Every motor damping (kd only, position loop off).
    pub fn damping_motors(&self) -> [MotorCmd; MOTORS] {
        self.damping()
    }

    fn damping(&self) -> [MotorCmd; MOTORS] {
        [MotorCmd::damping(self.cfg.damping_kd as f32); MOTORS]
    }

    /// The motor commands for this cycle at `now_us`, from the latest command
    /// and the time it was received (same clock).
    pub fn output(&mut self, now_us: i64, latest: Option<(&A1Command, i64)>) -> ([MotorCmd; MOTORS], Output) {
        let (motors, why) = self.decide(now_us, latest);
        let starting = why == Output::Servo && !self.servoing;
        if let (true, Some((q, _))) = (starting, self.measured) {
            self.exempt = std::array::from_fn(|i| self.near_limit(i, q[i], EXEMPT_BAND));
        }
        self.servoing = why == Output::Servo;
        (motors, why)
    }

    fn decide(&mut self, now_us: i64, latest: Option<(&A1Command, i64)>) -> ([MotorCmd; MOTORS], Output) {
        let Some((c, received_us)) = latest else {
            return (self.damping(), Output::NoCommand);
        };
        if (now_us - received_us) as f64 >= self.cfg.watchdog_ms * 1e3 {
            if self.armed {
                self.counters.watchdog_cycles += 1;
            }
            return (self.damping(), Output::Watchdog);
        }
        match c.mode {
            A1Command::MODE_OFF => ([MotorCmd::stop(); MOTORS], Output::Off),
            A1Command::MODE_DAMPING => (self.damping(), Output::Damping),
            A1Command::MODE_SERVO if !finite(c) => {
                self.counters.bad_commands += 1;
                (self.damping(), Output::BadCommand)
            }
            A1Command::MODE_SERVO if self.trip.is_some() => (self.damping(), Output::Tripped),
            A1Command::MODE_SERVO if !self.armed => (self.damping(), Output::NotArmed),
            A1Command::MODE_SERVO => (std::array::from_fn(|i| self.servo(c, i)), Output::Servo),
            _ => {
                self.counters.bad_commands += 1;
                (self.damping(), Output::BadCommand)
            }
        }
    }

    /// Joint `i` of a servo command, limited.
    fn servo(&mut self, c: &A1Command, i: usize) -> MotorCmd {
        let lim = self.cfg.torque_limit_nm as f32;
        let q_des = c.q_des[i].clamp(self.lower_rad[i], self.upper_rad[i]);
        if q_des != c.q_des[i] {
            self.counters.clamped_positions += 1;
        }
        let (mut kp, mut kd) = (c.kp[i].clamp(0.0, KP_MAX), c.kd[i].clamp(0.0, KD_MAX));
        let mut tau = c.tau_ff[i].clamp(-lim, lim);
        if let Some((q, dq)) = self.measured {
            let pd = kp * (q_des - q[i]) + kd * (c.dq_des[i] - dq[i]);
            if pd.abs() > lim {
                let scale = lim / pd.abs();
                (kp, kd, tau) = (kp * scale, kd * scale, 0.0);
            } else {
                tau = tau.clamp(-lim - pd, lim - pd);
            }
        }
        if tau != c.tau_ff[i] || kp != c.kp[i] || kd != c.kd[i] {
            self.counters.clamped_torques += 1;
        }
        MotorCmd { mode: MODE_SERVO, q_rad: q_des, dq_radps: c.dq_des[i], tau_nm: tau, kp, kd }
    }
}

fn finite(c: &A1Command) -> bool {
    c.q_des.iter().chain(&c.dq_des).chain(&c.kp).chain(&c.kd).chain(&c.tau_ff).all(|x| x.is_finite())
}
