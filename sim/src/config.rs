//! The `[sim]` section of config/bound.toml (defaults and their sources are there).

use serde::Deserialize;

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    pub dt_s: f64,
    pub gravity_mps2: f64,
    pub solver_iterations: i32,
    pub contact_erp: f64,
    pub joint_limit_erp: f64,
    pub hard_joint_stops: bool,
    pub friction_erp: f64,
    pub linear_slop: f64,
    pub split_impulse: bool,
    pub residual_threshold: f64,
    pub cone_friction: bool,
    pub friction: f64,
    pub restitution: f64,
    pub collision_margin_m: f64,
    pub self_collision: bool,
    pub damping_kd: f64,
    pub torque_speed_limit: bool,
    pub torque_speed_knee: f64,
    pub command_latency_steps: usize,
    pub noise_seed: u64,
    pub q_noise_rad: f64,
    pub dq_noise_radps: f64,
    pub gyro_noise_radps: f64,
    pub accel_noise_mps2: f64,
    pub lockstep_timeout_s: f64,
    pub start_pose: StartPose,
    pub lie_q_rad: [f64; 3],
}

/// Where a reset puts the robot.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum StartPose {
    Stand,
    Lie,
}

impl SimConfig {
    /// The `[sim]` section of a merged configuration.
    pub fn from_config(c: &bound_config::Config) -> Result<SimConfig, bound_config::ConfigError> {
        let s: SimConfig = c.section("sim")?;
        let bad = |m: &str| bound_config::ConfigError::Section { section: "sim".into(), message: m.into() };
        if !(s.dt_s > 0.0 && s.dt_s <= 0.01) {
            return Err(bad("dt_s must be in (0, 0.01] s"));
        }
        if s.friction < 0.0 || s.solver_iterations < 1 {
            return Err(bad("friction must be >= 0 and solver_iterations >= 1"));
        }
        Ok(s)
    }

    /// The defaults of config/bound.toml.
    pub fn defaults() -> SimConfig {
        SimConfig::from_config(&bound_config::Config::defaults()).expect("the bundled [sim] section is valid (tested)")
    }
}
