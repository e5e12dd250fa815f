//! What a physics engine does for the simulated A1, and what it reads back.
//!
//! [`Sim`](crate::Sim) owns everything engine-independent: the servo law, the
//! actuator model, latency, sensors and noise, pushes. An engine only holds
//! the robot's bodies and contacts, in the stack's joint order (legs FR, FL,
//! RR, RL; hip, thigh, calf) and the trunk frame of the URDF, so Bullet and
//! MuJoCo are interchangeable behind [`Physics`].

use bound_model::NUM_JOINTS;
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;

/// The physics engines bound can run.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// Bullet's Featherstone multibody (Debian's libbullet, double precision).
    Bullet,
    /// MuJoCo (Debian's libmujoco), the model written from the same URDF.
    Mujoco,
}

impl Engine {
    pub const ALL: [Engine; 2] = [Engine::Bullet, Engine::Mujoco];

    pub fn name(self) -> &'static str {
        match self {
            Engine::Bullet => "bullet",
            Engine::Mujoco => "mujoco",
        }
    }

    /// The engine called `name`, or an error listing the known ones.
    pub fn from_name(name: &str) -> Result<Engine, String> {
        Engine::ALL
            .into_iter()
            .find(|e| e.name() == name)
            .ok_or_else(|| format!("unknown engine '{name}': use bullet or mujoco"))
    }
}

impl Engine {
    /// `cfg` with `[sim] engine` set to this engine (`source_name` labels errors).
    pub fn in_config(
        self,
        cfg: bound_config::Config,
        source_name: &str,
    ) -> Result<bound_config::Config, bound_config::ConfigError> {
        cfg.overlaid(&format!("[sim]\nengine = \"{}\"\n", self.name()), source_name)
    }
}

impl std::fmt::Display for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The robot as an engine sees it after a step or a reset.
#[derive(Debug, Clone)]
pub struct Reading {
    /// The URDF trunk frame in world.
    pub trunk_world: Isometry3<f64>,
    /// Velocity of the trunk frame's origin, world frame, m/s.
    pub v_trunk_world_mps: Vector3<f64>,
    /// Angular velocity of the trunk, world frame, rad/s.
    pub omega_world_radps: Vector3<f64>,
    pub q_rad: [f64; NUM_JOINTS],
    pub dq_radps: [f64; NUM_JOINTS],
    /// Force of the ground on each foot, world frame, N.
    pub f_foot_world_n: [Vector3<f64>; 4],
    /// Contact points of each foot with the ground.
    pub foot_points: [i32; 4],
    /// Foot centres in world, m.
    pub p_foot_world_m: [Vector3<f64>; 4],
    /// Magnitude of the ground's force on anything but the feet, N.
    pub non_foot_contact_n: f64,
    /// Deepest ground penetration of this step, m.
    pub max_penetration_m: f64,
    /// Contact points of the robot with itself (legs meeting; 0 without self-collision).
    pub self_contact_points: i32,
}

impl Default for Reading {
    fn default() -> Self {
        Reading {
            trunk_world: Isometry3::identity(),
            v_trunk_world_mps: Vector3::zeros(),
            omega_world_radps: Vector3::zeros(),
            q_rad: [0.0; NUM_JOINTS],
            dq_radps: [0.0; NUM_JOINTS],
            f_foot_world_n: [Vector3::zeros(); 4],
            foot_points: [0; 4],
            p_foot_world_m: [Vector3::zeros(); 4],
            non_foot_contact_n: 0.0,
            max_penetration_m: 0.0,
            self_contact_points: 0,
        }
    }
}

/// One physics engine holding the A1 (see the module docs).
pub trait Physics: Send {
    fn engine(&self) -> Engine;

    /// A fresh world: the trunk frame at `trunk_world`, joints at `q_rad`, all at rest.
    fn reset(&mut self, trunk_world: &Isometry3<f64>, q_rad: &[f64; NUM_JOINTS]) -> Result<(), String>;

    /// One step with these joint torques (N m) and a force on the trunk's centre of mass (world, N).
    fn step(&mut self, tau_nm: &[f64; NUM_JOINTS], push_world_n: &Vector3<f64>);

    /// Puts joints found past their limits back on them, with the velocity that
    /// points further out zeroed (the A1's mechanical stops), where the engine's own
    /// limits do not push back; how many moved.
    fn hold_joint_stops(&mut self, limits_rad: &[(f64, f64); NUM_JOINTS]) -> usize;

    /// The robot now.
    fn read(&mut self) -> Reading;

    /// Foot-ground sliding friction coefficient.
    fn set_friction(&mut self, mu: f64);
}
