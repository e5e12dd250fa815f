//! The simulated A1, for bound, in Bullet or MuJoCo.
//!
//! [`Sim`] is the pure step function: `step(command) -> state`, with the
//! state identical in type and meaning to what the real robot's driver
//! publishes (`a1_state_t`), plus ground truth (`sim_truth_t`). Everything
//! about the robot comes from the URDF through `bound-model`; every setting
//! from `[sim]` in config/bound.toml. The servo, the actuator model, latency,
//! sensors and pushes are the sim's own; the bodies and contacts are a
//! [`Physics`] engine's ([`Engine::Bullet`] or [`Engine::Mujoco`]). Runs are
//! deterministic: the same commands give the same states, bit for bit.
//!
//! [`process`] wraps it as the `sim` process on LCM, in real time or in
//! lockstep with the controller.

pub mod actuator;
pub mod bullet;
mod config;
pub mod engine;
pub mod mujoco;
pub mod process;
pub mod terrain;

pub use config::{MujocoConfig, SimConfig, StartPose};
pub use engine::{Engine, Physics, Reading};
pub use terrain::{Terrain, TerrainError, TerrainKind, TerrainSpec};

use bound_model::{Leg, Robot, Shape, JOINTS_PER_LEG, NUM_JOINTS, STAND_Q_RAD};
use bound_types::bound::{A1Command, A1State, SimControl, SimTruth};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{rngs::StdRng, Rng, SeedableRng};
use std::collections::VecDeque;

/// Clearance between the lowest point and the ground at a reset, m.
const RESET_CLEARANCE_M: f64 = 0.0005;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("the robot cannot be simulated: {0}")]
    Robot(String),
    #[error(transparent)]
    Terrain(#[from] terrain::TerrainError),
}

/// Counters of a simulation run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimStats {
    pub steps: u64,
    /// Commands with a non-finite value (their torque was zeroed).
    pub bad_commands: u64,
    /// Joint torques that hit their limit.
    pub clamped_torques: u64,
    /// Steps on which a joint was put back on its limit (hard stops).
    pub joint_stop_corrections: u64,
    /// Deepest ground penetration seen, m.
    pub max_penetration_m: f64,
    /// Steps on which the robot touched itself (legs meeting; only with self-collision).
    pub self_contact_steps: u64,
}

/// A simulated A1.
pub struct Sim {
    cfg: SimConfig,
    robot: Robot,
    physics: Box<dyn Physics>,
    /// The ground, as built in the engine.
    terrain: Terrain,
    /// The engine's reading after the last step or reset.
    now: Reading,
    /// The sensors' reading of this tick (noise drawn once per tick).
    sensed: A1State,
    tick: i64,
    limits_rad: [(f64, f64); NUM_JOINTS],
    effort_nm: [f64; NUM_JOINTS],
    velocity_radps: [f64; NUM_JOINTS],
    tau: [f64; NUM_JOINTS],
    accel_world: Vector3<f64>,
    push: Option<(Vector3<f64>, u64)>,
    pending: VecDeque<A1Command>,
    rng: StdRng,
    /// Constant sensor offsets, drawn once per simulation.
    bias: SensorBias,
    pub stats: SimStats,
}

/// Calibration errors of the sensors: joint encoders, gyro and accelerometer axes.
#[derive(Debug, Clone, Copy, Default)]
struct SensorBias {
    q_rad: [f64; NUM_JOINTS],
    gyro_radps: [f64; 3],
    accel_mps2: [f64; 3],
}

/// `robot` with a point mass `mass_kg` fixed at `at_trunk_m` in the trunk frame: the trunk's
/// mass, centre of mass and inertia (parallel axes) take it in.
fn with_payload(mut robot: Robot, mass_kg: f64, at_trunk_m: Vector3<f64>) -> Robot {
    if mass_kg == 0.0 {
        return robot;
    }
    let trunk = &mut robot.links[robot.root];
    let total = trunk.mass_kg + mass_kg;
    let com = (trunk.com_m * trunk.mass_kg + at_trunk_m * mass_kg) / total;
    let shifted = |m: f64, d: Vector3<f64>| (nalgebra::Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m;
    trunk.inertia_kgm2 += shifted(trunk.mass_kg, trunk.com_m - com) + shifted(mass_kg, at_trunk_m - com);
    (trunk.mass_kg, trunk.com_m) = (total, com);
    robot
}

fn stand_pose_q() -> [f64; NUM_JOINTS] {
    bound_model::stand_q_all()
}

impl Sim {
    /// A simulation of `robot` with `cfg` in its configured engine, reset to the configured start pose.
    pub fn new(cfg: SimConfig, robot: Robot) -> Result<Sim, SimError> {
        let terrain = Terrain::build(&cfg.terrain)?;
        let robot = with_payload(robot, cfg.payload_kg, Vector3::from(cfg.payload_offset_m));
        let physics: Box<dyn Physics> = match cfg.engine {
            Engine::Bullet => Box::new(bullet::BulletPhysics::new(&cfg, &robot, &terrain).map_err(SimError::Robot)?),
            Engine::Mujoco => Box::new(mujoco::MujocoPhysics::new(&cfg, &robot, &terrain).map_err(SimError::Robot)?),
        };
        let (mut limits_rad, mut effort_nm, mut velocity_radps) =
            ([(0.0, 0.0); NUM_JOINTS], [0.0; NUM_JOINTS], [0.0; NUM_JOINTS]);
        for leg in Leg::ALL {
            for (k, &ji) in robot.leg(leg).joints.iter().enumerate() {
                let j = &robot.joints[ji];
                let i = leg.index() * JOINTS_PER_LEG + k;
                (limits_rad[i], effort_nm[i], velocity_radps[i]) =
                    ((j.lower_rad, j.upper_rad), j.effort_nm * cfg.motor_torque_scale, j.velocity_radps);
            }
        }
        let mut sim = Sim {
            rng: StdRng::seed_from_u64(cfg.noise_seed),
            cfg,
            robot,
            physics,
            terrain,
            now: Reading::default(),
            sensed: A1State::default(),
            tick: 0,
            limits_rad,
            effort_nm,
            velocity_radps,
            tau: [0.0; NUM_JOINTS],
            accel_world: Vector3::zeros(),
            push: None,
            pending: VecDeque::new(),
            bias: SensorBias::default(),
            stats: SimStats::default(),
        };
        let (qb, gb, ab) = (sim.cfg.q_bias_rad, sim.cfg.gyro_bias_radps, sim.cfg.accel_bias_mps2);
        sim.bias = SensorBias {
            q_rad: std::array::from_fn(|_| sim.noise(qb)),
            gyro_radps: std::array::from_fn(|_| sim.noise(gb)),
            accel_mps2: std::array::from_fn(|_| sim.noise(ab)),
        };
        let pose = sim.cfg.start_pose;
        sim.reset(pose)?;
        Ok(sim)
    }

    /// The A1 from the bundled URDF with the default configuration.
    pub fn a1_default() -> Sim {
        Sim::new(SimConfig::defaults(), Robot::a1()).expect("the bundled A1 simulates (tested)")
    }

    /// The engine this simulation runs on.
    pub fn engine(&self) -> Engine {
        self.physics.engine()
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The ground the robot runs on.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    pub fn tick(&self) -> i64 {
        self.tick
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.cfg.dt_s
    }

    /// Height of the trunk frame that puts the lowest foot or trunk corner on the ground.
    fn resting_height_m(&self, q: &[f64; NUM_JOINTS]) -> f64 {
        let mut lowest = f64::INFINITY;
        for leg in Leg::ALL {
            let ql = [q[leg.index() * 3], q[leg.index() * 3 + 1], q[leg.index() * 3 + 2]];
            lowest = lowest.min(self.robot.foot_position(leg, ql).z - self.robot.foot_radius_m(leg));
        }
        for c in &self.robot.links[self.robot.root].collisions {
            if let Shape::Box { size_m } = c.shape {
                for corner in 0..8 {
                    let s = |bit: usize| if corner & (1 << bit) != 0 { 0.5 } else { -0.5 };
                    let p = c.origin * nalgebra::Point3::new(s(0) * size_m.x, s(1) * size_m.y, s(2) * size_m.z);
                    lowest = lowest.min(p.z);
                }
            }
        }
        -lowest + RESET_CLEARANCE_M
    }

    /// Puts the robot at rest in `pose` at the origin (on the ground there), in a fresh world.
    pub fn reset(&mut self, pose: StartPose) -> Result<(), SimError> {
        let q = match pose {
            StartPose::Stand => stand_pose_q(),
            StartPose::Lie => {
                let mut q = [0.0; NUM_JOINTS];
                for leg in 0..4 {
                    q[leg * 3..leg * 3 + 3].copy_from_slice(&self.cfg.lie_q_rad);
                }
                q
            }
        };
        let height = self.resting_height_m(&q) + self.terrain.height_at(0.0, 0.0);
        self.reset_to(&Isometry3::from_parts(Translation3::new(0.0, 0.0, height), UnitQuaternion::identity()), &q)
    }

    /// Puts the trunk at `trunk_world` with joint angles `q`, at rest, in a fresh world.
    pub fn reset_to(&mut self, trunk_world: &Isometry3<f64>, q: &[f64; NUM_JOINTS]) -> Result<(), SimError> {
        self.physics.reset(trunk_world, q).map_err(SimError::Robot)?;
        self.tick = 0;
        self.push = None;
        self.pending.clear();
        self.tau = [0.0; NUM_JOINTS];
        self.read_back(true);
        Ok(())
    }

    /// Reads the engine after a step or reset, and the sensors once.
    fn read_back(&mut self, at_rest: bool) {
        let now = self.physics.read();
        self.accel_world = if at_rest {
            Vector3::zeros()
        } else {
            (now.v_trunk_world_mps - self.now.v_trunk_world_mps) / self.cfg.dt_s
        };
        self.stats.max_penetration_m = self.stats.max_penetration_m.max(now.max_penetration_m);
        self.stats.self_contact_steps += u64::from(!at_rest && now.self_contact_points > 0);
        self.now = now;
        self.sensed = self.sense();
    }

    /// The command that acts on this step, after the configured latency.
    fn acting_command(&mut self, cmd: &A1Command) -> A1Command {
        self.pending.push_back(cmd.clone());
        if self.pending.len() > self.cfg.command_latency_steps {
            self.pending.pop_front().expect("non-empty")
        } else {
            A1Command::default()
        }
    }

    /// Torques from `cmd` at the current joint state, clamped.
    fn joint_torques(&mut self, cmd: &A1Command) -> [f64; NUM_JOINTS] {
        let all_finite =
            cmd.q_des.iter().chain(&cmd.dq_des).chain(&cmd.kp).chain(&cmd.kd).chain(&cmd.tau_ff).all(|x| x.is_finite());
        if !all_finite {
            self.stats.bad_commands += 1;
        }
        let mut tau = [0.0; NUM_JOINTS];
        let (q, dq) = (self.now.q_rad, self.now.dq_radps);
        for i in 0..NUM_JOINTS {
            let raw = actuator::servo_torque(cmd, i, q[i], dq[i], self.cfg.damping_kd);
            let t = actuator::clamp_torque(raw, dq[i], self.effort_nm[i], self.velocity_radps[i], self.cfg.actuator);
            if t != raw {
                self.stats.clamped_torques += 1;
            }
            tau[i] = t;
        }
        tau
    }

    /// One physics step under `cmd`; returns the new state.
    pub fn step(&mut self, cmd: &A1Command) -> A1State {
        let acting = self.acting_command(cmd);
        self.tau = self.joint_torques(&acting);
        // The joints' own viscous damping, beside the motor (not limited by it).
        let mut applied = self.tau;
        for (t, dq) in applied.iter_mut().zip(&self.now.dq_radps) {
            *t -= self.cfg.joint_damping_nms * dq;
        }
        let push = match &mut self.push {
            Some((f, left)) if *left > 0 => {
                *left -= 1;
                *f
            }
            _ => Vector3::zeros(),
        };
        self.physics.step(&applied, &push);
        if self.cfg.hard_joint_stops && self.physics.hold_joint_stops(&self.limits_rad) > 0 {
            self.stats.joint_stop_corrections += 1;
        }
        self.tick += 1;
        self.stats.steps += 1;
        self.read_back(false);
        self.state()
    }

    fn noise(&mut self, sigma: f64) -> f64 {
        if sigma <= 0.0 {
            return 0.0;
        }
        // Box-Muller from the seeded generator.
        let (u1, u2): (f64, f64) = (self.rng.gen::<f64>().max(f64::MIN_POSITIVE), self.rng.gen());
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The robot's sensors at this tick, as `a1_state_t` (the same on every call).
    pub fn state(&self) -> A1State {
        self.sensed.clone()
    }

    /// Reads the sensors, drawing this tick's noise.
    fn sense(&mut self) -> A1State {
        let r = self.now.trunk_world.rotation;
        let gyro = r.inverse() * self.now.omega_world_radps;
        let specific_force = r.inverse() * (self.accel_world + Vector3::new(0.0, 0.0, self.cfg.gravity_mps2));
        let mut s = A1State {
            utime: (self.time_s() * 1e6).round() as i64,
            tick: self.tick,
            source: "sim".into(),
            ..Default::default()
        };
        let (qn, dqn, gn, an) =
            (self.cfg.q_noise_rad, self.cfg.dq_noise_radps, self.cfg.gyro_noise_radps, self.cfg.accel_noise_mps2);
        for i in 0..NUM_JOINTS {
            s.q[i] = (self.now.q_rad[i] + self.bias.q_rad[i] + self.noise(qn)) as f32;
            s.dq[i] = (self.now.dq_radps[i] + self.noise(dqn)) as f32;
            s.tau_est[i] = self.tau[i] as f32;
        }
        s.quat = [r.w as f32, r.i as f32, r.j as f32, r.k as f32];
        for k in 0..3 {
            s.gyro[k] = (gyro[k] + self.bias.gyro_radps[k] + self.noise(gn)) as f32;
            s.accel[k] = (specific_force[k] + self.bias.accel_mps2[k] + self.noise(an)) as f32;
        }
        for leg in Leg::ALL {
            let f = self.foot_force_world(leg);
            let noise = self.noise(self.cfg.foot_force_noise_raw);
            let raw = self.cfg.foot_force_raw_offset + self.cfg.foot_force_raw_per_n * f.z + noise;
            s.foot_force[leg.index()] = raw.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16;
        }
        s
    }

    /// Contact force of the ground on a foot, world frame, N.
    pub fn foot_force_world(&self, leg: Leg) -> Vector3<f64> {
        self.now.f_foot_world_n[leg.index()]
    }

    /// Contact force of the ground on anything but the feet, N (knees, trunk: should be zero).
    pub fn non_foot_contact_n(&self) -> f64 {
        self.now.non_foot_contact_n
    }

    /// Foot centre in world, m.
    pub fn foot_position_world(&self, leg: Leg) -> Vector3<f64> {
        self.now.p_foot_world_m[leg.index()]
    }

    /// The trunk frame in world.
    pub fn trunk_pose(&self) -> Isometry3<f64> {
        self.now.trunk_world
    }

    pub fn trunk_velocity(&self) -> Vector3<f64> {
        self.now.v_trunk_world_mps
    }

    /// Joint angles and velocities, legs FR, FL, RR, RL.
    pub fn joints(&self) -> (&[f64; NUM_JOINTS], &[f64; NUM_JOINTS]) {
        (&self.now.q_rad, &self.now.dq_radps)
    }

    /// Torques the motors gave in the last step, N·m.
    pub fn applied_torques(&self) -> &[f64; NUM_JOINTS] {
        &self.tau
    }

    /// The truth, as `sim_truth_t`.
    pub fn truth(&self) -> SimTruth {
        let p = self.now.trunk_world.translation.vector;
        let r = self.now.trunk_world.rotation;
        let mut t = SimTruth {
            utime: (self.time_s() * 1e6).round() as i64,
            tick: self.tick,
            p_world_m: [p.x, p.y, p.z],
            ground_z_m: self.terrain.height_at(p.x, p.y),
            quat: [r.w, r.i, r.j, r.k],
            v_world_mps: [self.now.v_trunk_world_mps.x, self.now.v_trunk_world_mps.y, self.now.v_trunk_world_mps.z],
            omega_world_radps: [
                self.now.omega_world_radps.x,
                self.now.omega_world_radps.y,
                self.now.omega_world_radps.z,
            ],
            ..Default::default()
        };
        for leg in Leg::ALL {
            let i = leg.index();
            let f = self.foot_force_world(leg);
            let pf = self.foot_position_world(leg);
            t.f_foot_world_n[i] = [f.x as f32, f.y as f32, f.z as f32];
            t.p_foot_world_m[i] = [pf.x as f32, pf.y as f32, pf.z as f32];
            t.foot_contact[i] = self.now.foot_points[i] > 0;
        }
        t
    }

    /// Applies a `sim_control_t`. Pause and resume are the process's business
    /// (the step function has no clock); they are accepted and ignored here.
    pub fn control(&mut self, c: &SimControl) -> Result<(), SimError> {
        match c.command {
            SimControl::RESET_STAND => self.reset(StartPose::Stand)?,
            SimControl::RESET_LIE => self.reset(StartPose::Lie)?,
            SimControl::PUSH => {
                let f = Vector3::new(
                    c.push_force_world_n[0].into(),
                    c.push_force_world_n[1].into(),
                    c.push_force_world_n[2].into(),
                );
                let steps = (f64::from(c.push_duration_s) / self.cfg.dt_s).round().max(0.0) as u64;
                self.push = Some((f, steps));
            }
            SimControl::SET_FRICTION if c.friction.is_finite() && c.friction >= 0.0 => {
                self.physics.set_friction(c.friction.into());
            }
            _ => {}
        }
        Ok(())
    }

    /// A joint-PD command holding `q_des` (all legs) with gains `kp`, `kd`.
    pub fn hold_command(q_des: &[f64; NUM_JOINTS], kp: f32, kd: f32) -> A1Command {
        let mut c = A1Command { mode: A1Command::MODE_SERVO, ..Default::default() };
        for i in 0..NUM_JOINTS {
            c.q_des[i] = q_des[i] as f32;
            c.kp[i] = kp;
            c.kd[i] = kd;
        }
        c
    }
}

/// Standing pose joint angles of one leg, re-exported for callers.
pub const STAND_LEG_Q_RAD: [f64; JOINTS_PER_LEG] = STAND_Q_RAD;
