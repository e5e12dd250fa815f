//! Pushes while bounding: how large an impulse the robot survives, per direction.
//!
//! A trial stands the robot up, bounds with SLIP ramping to a speed, holds
//! it there, then pushes the trunk (`SIM_CONTROL` PUSH: a constant force at
//! the base for [`PUSH_DURATION_S`]) and watches [`WATCH_S`] for a fall. The
//! impulse is force times duration, N·s. [`largest_survived`] raises it in
//! steps until the robot falls.

use crate::{Metrics, Scenario, Stack};
use bound_sim::Engine;
use bound_types::bound::{SimControl, UserCommand};

/// How long a push lasts, s: a shove, not a slope.
pub const PUSH_DURATION_S: f64 = 0.1;
/// Standing before bounding, s.
const STAND_S: f64 = 2.0;
/// The command's ramp to the speed, m/s².
const RAMP_MPS2: f64 = 0.5;
/// Bounding at the speed before the push, s.
const SETTLE_S: f64 = 2.0;
/// Watched for a fall after the push, s.
pub const WATCH_S: f64 = 3.0;

/// A push direction in the world frame, horizontal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Forward,
    Backward,
    Left,
    Right,
}

impl Direction {
    pub const ALL: [Direction; 4] = [Direction::Forward, Direction::Backward, Direction::Left, Direction::Right];

    pub fn name(self) -> &'static str {
        match self {
            Direction::Forward => "forward",
            Direction::Backward => "backward",
            Direction::Left => "left",
            Direction::Right => "right",
        }
    }

    fn unit(self) -> [f32; 3] {
        match self {
            Direction::Forward => [1.0, 0.0, 0.0],
            Direction::Backward => [-1.0, 0.0, 0.0],
            Direction::Left => [0.0, 1.0, 0.0],
            Direction::Right => [0.0, -1.0, 0.0],
        }
    }
}

/// What one push did.
#[derive(Debug, Clone, PartialEq)]
pub struct PushOutcome {
    /// Fell within [`WATCH_S`] of the push (or before it: then the push is not to blame).
    pub fell: bool,
    /// Fell before the push came.
    pub fell_before: bool,
    /// Mean forward speed over the last second watched, m/s.
    pub speed_after_mps: f64,
}

/// One trial: SLIP at `speed_mps` in `engine`, pushed with `impulse_ns` towards `dir`.
pub fn trial(engine: Engine, speed_mps: f64, dir: Direction, impulse_ns: f64) -> PushOutcome {
    let mut st = Stack::a1_in(engine);
    let dt = 0.001;
    let sc = Scenario {
        template: UserCommand::TEMPLATE_SLIP,
        speed: speed_mps,
        ramp: RAMP_MPS2,
        stand_s: STAND_S,
        dt,
        flights: None,
        ..Default::default()
    };
    let push_at_s = STAND_S + speed_mps / RAMP_MPS2 + SETTLE_S;
    let end_s = push_at_s + WATCH_S;
    let mut m = Metrics::from(end_s - 1.0);
    let force = (impulse_ns / PUSH_DURATION_S) as f32;
    let u = dir.unit();
    let push = SimControl {
        command: SimControl::PUSH,
        push_force_world_n: [u[0] * force, u[1] * force, u[2] * force],
        push_duration_s: PUSH_DURATION_S as f32,
        ..Default::default()
    };
    let (mut pushed, mut fell_before) = (false, false);
    for _ in 0..(end_s / dt).round() as u64 {
        let t_s = st.state().tick as f64 * dt;
        if !pushed && t_s >= push_at_s {
            st.sim.control(&push).expect("a push is always accepted");
            pushed = true;
        }
        let t = st.step(&sc.user(st.state().tick));
        if !m.observe(t.state.tick as f64 * dt, &t.truth, &t.estimate) {
            fell_before = !pushed;
            break;
        }
    }
    PushOutcome { fell: m.fell_at.is_some(), fell_before, speed_after_mps: m.mean_speed_mps() }
}

/// The largest impulse, in steps of `step_ns` up to `max_ns`, that the robot survives
/// (0 if it falls at the first step; `None` if it falls without a push).
pub fn largest_survived(engine: Engine, speed_mps: f64, dir: Direction, step_ns: f64, max_ns: f64) -> Option<f64> {
    let mut survived = 0.0;
    let mut j = step_ns;
    while j <= max_ns + 1e-9 {
        let o = trial(engine, speed_mps, dir, j);
        if o.fell_before {
            return None;
        }
        if o.fell {
            break;
        }
        survived = j;
        j += step_ns;
    }
    Some(survived)
}
