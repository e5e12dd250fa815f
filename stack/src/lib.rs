//! The whole bound stack in one loop.
//!
//! [`Stack`] wires the step functions directly: the sim (Bullet or MuJoCo,
//! from `[sim] engine`), wbc answering each state, and the planner on the
//! [`PlanSchedule`](bound_planner::PlanSchedule). It is the loop the
//! processes run over LCM, in one place: `bound run`, the experiment, the
//! tests and the benchmarks step it, and give it the operator's commands
//! from a [`Scenario`]. [`Metrics`] is what a run measured, with the one
//! definition of a fall.

pub mod evaluation;
mod figures_json;
pub mod ground_profile;
pub mod joint_speed_causes;
mod loss;
mod metrics;
pub mod motion;
pub mod push;
mod record;
pub mod robustness;
mod scenario;
pub mod scene;
pub mod spread;
mod stack;
pub mod stance_torque;

pub use figures_json::figures_json;
pub use loss::{Loss, NotInProcess};
pub use metrics::{Fall, Metrics, FALLEN_HEIGHT_M, FALLEN_TILT_RAD};
pub use record::record_tick;
pub use scenario::{CommandStep, FlightRamp, Scenario};
pub use stack::{Stack, StackError, Tick};

/// Log time origin: sim time 0 is this utime (2026-01-01), so logs look like logs.
pub const LOG_EPOCH_UTIME: i64 = 1_767_225_600_000_000;
