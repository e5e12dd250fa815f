//! bound's planner: everything that runs at 500 Hz.
//!
//! [`Planner::step`] is the pure step function `(state_estimate_t,
//! user_command_t) -> leg_plan_t`: the bounding gait schedule corrected by
//! the contact estimate ([`gait`]), the stance hip reference of the chosen
//! template, CoM driving, LIP (eq 2) or SLIP (eq 3) ([`templates`]), the
//! CoM target from the hip (eqs 4-5) and the body PD, the stance-force QP
//! of eq 6 solved with clarabel ([`qp`]), and Raibert footholds with cycloid
//! swing trajectories ([`swing`]). Every gain is in `[planner]` of
//! config/bound.toml with its source; the single rigid body comes from the
//! URDF through `bound-model`. [`process`] runs it on LCM.

pub mod clock;
pub mod command_gate;
pub mod command_shaping;
pub mod config;
pub mod deadman;
pub mod gait;
pub mod hip_rise;
pub mod joint_speed;
mod planner;
pub mod process;
pub mod qp;
pub mod schedule;
pub mod speed_governor;
pub mod speed_trim;
pub mod swing;
pub mod templates;

pub use clock::{FrozenClock, Stopwatch, WallClock};
pub use command_gate::{CommandGate, CommandLimits, Rejection};
pub use config::PlannerConfig;
pub use deadman::{Deadman, Fallback};
pub use planner::{BodyModel, Planner, PlannerStats};
pub use schedule::PlanSchedule;
