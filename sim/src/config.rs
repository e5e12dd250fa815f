//! The `[sim]` section of config/bound.toml (defaults and their sources are there).

use crate::actuator::ActuatorModel;
use crate::engine::Engine;
use crate::terrain::TerrainSpec;
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    pub engine: Engine,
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
    /// The A1's damping gain in `MODE_DAMPING`, N m s/rad: `[driver] damping_kd`.
    #[serde(skip)]
    pub damping_kd: f64,
    /// Real time: no command for this long and the simulated robot damps, as the
    /// driver's safety layer does (`[driver] watchdog_ms`), ms.
    #[serde(skip)]
    pub watchdog_ms: f64,
    pub actuator: ActuatorModel,
    /// Each motor's torque as a fraction of the URDF's effort (its whole curve scales), 1: as rated.
    pub motor_torque_scale: f64,
    /// A point mass strapped to the trunk, kg, at `payload_offset_m` in the trunk frame.
    pub payload_kg: f64,
    pub payload_offset_m: [f64; 3],
    pub armature_kgm2: f64,
    pub joint_friction_nm: f64,
    pub joint_damping_nms: f64,
    pub command_latency_steps: usize,
    pub noise_seed: u64,
    pub q_noise_rad: f64,
    pub dq_noise_radps: f64,
    pub gyro_noise_radps: f64,
    pub accel_noise_mps2: f64,
    pub q_bias_rad: f64,
    pub gyro_bias_radps: f64,
    pub accel_bias_mps2: f64,
    pub foot_force_raw_per_n: f64,
    pub foot_force_raw_offset: f64,
    /// Gaussian noise on each foot force reading, raw units (standard deviation; 0: none).
    pub foot_force_noise_raw: f64,
    pub lockstep_timeout_s: f64,
    pub start_pose: StartPose,
    pub lie_q_rad: [f64; 3],
    pub mujoco: MujocoConfig,
    pub terrain: TerrainSpec,
}

/// `[sim.mujoco]`: MuJoCo's own contact and solver settings.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MujocoConfig {
    pub solref: [f64; 2],
    pub solimp: [f64; 3],
    pub cone: String,
    pub impratio: f64,
    pub condim: u32,
    pub torsional_friction: f64,
    pub rolling_friction: f64,
    pub integrator: String,
    pub iterations: u32,
    pub noslip_iterations: u32,
    pub limit_solref: [f64; 2],
    pub limit_solimp: [f64; 3],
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
        let mut s: SimConfig = c.section("sim")?;
        s.damping_kd = c.key("driver", "damping_kd")?;
        s.watchdog_ms = c.key("driver", "watchdog_ms")?;
        let bad = |m: &str| bound_config::ConfigError::Section { section: "sim".into(), message: m.into() };
        if !(s.dt_s > 0.0 && s.dt_s <= 0.01) {
            return Err(bad("dt_s must be in (0, 0.01] s"));
        }
        if s.friction < 0.0 || s.solver_iterations < 1 {
            return Err(bad("friction must be >= 0 and solver_iterations >= 1"));
        }
        if !(s.motor_torque_scale > 0.0 && s.motor_torque_scale.is_finite()) {
            return Err(bad("motor_torque_scale must be > 0 (1 is the URDF's effort)"));
        }
        if !(s.payload_kg >= 0.0 && s.payload_kg.is_finite() && s.payload_offset_m.iter().all(|x| x.is_finite())) {
            return Err(bad("payload_kg must be >= 0 and payload_offset_m finite"));
        }
        if [s.armature_kgm2, s.joint_friction_nm, s.joint_damping_nms].iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(bad("armature_kgm2, joint_friction_nm and joint_damping_nms must be finite and >= 0"));
        }
        let m = &s.mujoco;
        if !["pyramidal", "elliptic"].contains(&m.cone.as_str()) {
            return Err(bad("mujoco.cone must be \"pyramidal\" or \"elliptic\""));
        }
        if !["Euler", "RK4"].contains(&m.integrator.as_str()) {
            return Err(bad("mujoco.integrator must be \"Euler\" or \"RK4\""));
        }
        if ![1, 3, 4, 6].contains(&m.condim) {
            return Err(bad("mujoco.condim must be 1, 3, 4 or 6"));
        }
        if !(m.solref[0] > 0.0 && m.solref[1] > 0.0 && m.impratio >= 1.0) {
            return Err(bad("mujoco.solref must be > 0 and mujoco.impratio >= 1"));
        }
        Ok(s)
    }

    /// The defaults of config/bound.toml.
    pub fn defaults() -> SimConfig {
        SimConfig::from_config(&bound_config::Config::defaults()).expect("the bundled [sim] section is valid (tested)")
    }
}
