//! The A1 in Bullet, for bound.
//!
//! [`Sim`] is the pure step function: `step(command) -> state`, with the
//! state identical in type and meaning to what the real robot's driver
//! publishes (`a1_state_t`), plus ground truth (`sim_truth_t`). Everything
//! about the robot comes from the URDF through `bound-model`; every setting
//! from `[sim]` in config/bound.toml. Runs are deterministic: the same
//! commands give the same states, bit for bit.
//!
//! [`process`] wraps it as the `sim` process on LCM, in real time or in
//! lockstep with the controller.

pub mod actuator;
mod config;
mod description;
mod ffi;
pub mod process;
mod world;

pub use config::{SimConfig, StartPose};
pub use description::Description;
pub use world::Contacts;

use bound_model::{Leg, Robot, Shape, JOINTS_PER_LEG, NUM_JOINTS, STAND_Q_RAD};
use bound_types::bound::{A1Command, A1State, SimControl, SimTruth};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{rngs::StdRng, Rng, SeedableRng};
use std::collections::VecDeque;
use world::{BaseState, World};

/// Clearance between the lowest point and the ground at a reset, m.
const RESET_CLEARANCE_M: f64 = 0.0005;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("the robot cannot be simulated: {0}")]
    Robot(String),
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
}

/// A simulated A1.
pub struct Sim {
    cfg: SimConfig,
    robot: Robot,
    desc: Description,
    world: World,
    tick: i64,
    link_q: Vec<f64>,
    link_dq: Vec<f64>,
    link_tau: Vec<f64>,
    /// Joint limits per Bullet link (lower > upper: none), for the hard stops.
    link_lower: Vec<f64>,
    link_upper: Vec<f64>,
    q: [f64; NUM_JOINTS],
    dq: [f64; NUM_JOINTS],
    tau: [f64; NUM_JOINTS],
    trunk: Isometry3<f64>,
    trunk_vel: Vector3<f64>,
    omega: Vector3<f64>,
    accel_world: Vector3<f64>,
    contacts: Contacts,
    push: Option<(Vector3<f64>, u64)>,
    pending: VecDeque<A1Command>,
    friction: f64,
    rng: StdRng,
    pub stats: SimStats,
}

fn stand_pose_q() -> [f64; NUM_JOINTS] {
    bound_model::stand_q_all()
}

impl Sim {
    /// A simulation of `robot` with `cfg`, reset to the configured start pose.
    pub fn new(cfg: SimConfig, robot: Robot) -> Result<Sim, SimError> {
        let desc = Description::from_robot(&robot).map_err(SimError::Robot)?;
        let world = Self::make_world(&cfg, &desc, cfg.friction)?;
        let n = desc.links.len();
        let mut sim = Sim {
            friction: cfg.friction,
            rng: StdRng::seed_from_u64(cfg.noise_seed),
            cfg,
            robot,
            desc,
            world,
            tick: 0,
            link_q: vec![0.0; n],
            link_dq: vec![0.0; n],
            link_tau: vec![0.0; n],
            link_lower: vec![1.0; n],
            link_upper: vec![-1.0; n],
            q: [0.0; NUM_JOINTS],
            dq: [0.0; NUM_JOINTS],
            tau: [0.0; NUM_JOINTS],
            trunk: Isometry3::identity(),
            trunk_vel: Vector3::zeros(),
            omega: Vector3::zeros(),
            accel_world: Vector3::zeros(),
            contacts: Contacts {
                force_world_n: vec![Vector3::zeros(); n + 1],
                points: vec![0; n + 1],
                max_penetration_m: 0.0,
            },
            push: None,
            pending: VecDeque::new(),
            stats: SimStats::default(),
        };
        for (i, &l) in sim.desc.joint_link.iter().enumerate() {
            (sim.link_lower[l], sim.link_upper[l]) = sim.desc.limits_rad[i];
        }
        let pose = sim.cfg.start_pose;
        sim.reset(pose)?;
        Ok(sim)
    }

    /// The A1 from the bundled URDF with the default configuration.
    pub fn a1_default() -> Sim {
        Sim::new(SimConfig::defaults(), Robot::a1()).expect("the bundled A1 simulates (tested)")
    }

    fn make_world(cfg: &SimConfig, desc: &Description, friction: f64) -> Result<World, SimError> {
        let settings = ffi::bs_settings {
            dt_s: cfg.dt_s,
            gravity_z: -cfg.gravity_mps2,
            solver_iterations: cfg.solver_iterations,
            contact_erp: cfg.contact_erp,
            joint_limit_erp: cfg.joint_limit_erp,
            friction_erp: cfg.friction_erp,
            linear_slop: cfg.linear_slop,
            split_impulse: i32::from(cfg.split_impulse),
            residual_threshold: cfg.residual_threshold,
            cone_friction: i32::from(cfg.cone_friction),
            ground_friction: 1.0,
            restitution: cfg.restitution,
        };
        World::new(&settings, desc, cfg.collision_margin_m, friction, cfg.self_collision).map_err(SimError::Robot)
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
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

    /// Puts the robot at rest in `pose` at the origin, in a fresh world.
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
        let height = self.resting_height_m(&q);
        self.reset_to(&Isometry3::from_parts(Translation3::new(0.0, 0.0, height), UnitQuaternion::identity()), &q)
    }

    /// Puts the trunk at `trunk_world` with joint angles `q`, at rest, in a fresh world.
    pub fn reset_to(&mut self, trunk_world: &Isometry3<f64>, q: &[f64; NUM_JOINTS]) -> Result<(), SimError> {
        self.world = Self::make_world(&self.cfg, &self.desc, self.friction)?;
        let mut link_q = vec![0.0; self.desc.links.len()];
        for (i, &l) in self.desc.joint_link.iter().enumerate() {
            link_q[l] = q[i];
        }
        let base =
            BaseState { pose: trunk_world * self.desc.base_inertial, vel: Vector3::zeros(), omega: Vector3::zeros() };
        self.world.set_state(&base, &link_q, &vec![0.0; link_q.len()]);
        self.tick = 0;
        self.push = None;
        self.pending.clear();
        self.tau = [0.0; NUM_JOINTS];
        self.accel_world = Vector3::zeros();
        self.read_back(true);
        Ok(())
    }

    /// Reads joints, base and contacts from Bullet after a step or reset.
    fn read_back(&mut self, at_rest: bool) {
        self.world.joints(&mut self.link_q, &mut self.link_dq);
        for (i, &l) in self.desc.joint_link.iter().enumerate() {
            self.q[i] = self.link_q[l];
            self.dq[i] = self.link_dq[l];
        }
        let base = self.world.base();
        let trunk = base.pose * self.desc.base_inertial.inverse();
        let arm = trunk.translation.vector - base.pose.translation.vector;
        let trunk_vel = base.vel + base.omega.cross(&arm);
        self.accel_world = if at_rest { Vector3::zeros() } else { (trunk_vel - self.trunk_vel) / self.cfg.dt_s };
        self.trunk = trunk;
        self.trunk_vel = trunk_vel;
        self.omega = base.omega;
        self.contacts = self.world.contacts();
        self.stats.max_penetration_m = self.stats.max_penetration_m.max(self.contacts.max_penetration_m);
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
        for i in 0..NUM_JOINTS {
            let raw = actuator::servo_torque(cmd, i, self.q[i], self.dq[i], self.cfg.damping_kd);
            let t = actuator::clamp_torque(
                raw,
                self.dq[i],
                self.desc.effort_nm[i],
                self.desc.velocity_radps[i],
                self.cfg.torque_speed_limit,
                self.cfg.torque_speed_knee,
            );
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
        self.link_tau.iter_mut().for_each(|t| *t = 0.0);
        for (i, &l) in self.desc.joint_link.iter().enumerate() {
            self.link_tau[l] = self.tau[i];
        }
        let push = match &mut self.push {
            Some((f, left)) if *left > 0 => {
                *left -= 1;
                *f
            }
            _ => Vector3::zeros(),
        };
        self.world.step(&self.link_tau, &push);
        if self.cfg.hard_joint_stops && self.world.project_joint_limits(&self.link_lower, &self.link_upper) > 0 {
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

    /// The robot's sensors now, as `a1_state_t`.
    pub fn state(&mut self) -> A1State {
        let r = self.trunk.rotation;
        let gyro = r.inverse() * self.omega;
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
            s.q[i] = (self.q[i] + self.noise(qn)) as f32;
            s.dq[i] = (self.dq[i] + self.noise(dqn)) as f32;
            s.tau_est[i] = self.tau[i] as f32;
        }
        s.quat = [r.w as f32, r.i as f32, r.j as f32, r.k as f32];
        for k in 0..3 {
            s.gyro[k] = (gyro[k] + self.noise(gn)) as f32;
            s.accel[k] = (specific_force[k] + self.noise(an)) as f32;
        }
        for leg in Leg::ALL {
            let f = self.foot_force_world(leg);
            s.foot_force[leg.index()] = f.z.round().clamp(0.0, i16::MAX as f64) as i16;
        }
        s
    }

    /// Contact force of the ground on a foot, world frame, N.
    pub fn foot_force_world(&self, leg: Leg) -> Vector3<f64> {
        self.contacts.force_world_n[self.desc.foot_link[leg.index()] + 1]
    }

    /// Contact force of the ground on every Bullet link but the feet, N (knees, trunk: should be zero).
    pub fn non_foot_contact_n(&self) -> f64 {
        let feet: Vec<usize> = self.desc.foot_link.iter().map(|l| l + 1).collect();
        self.contacts.force_world_n.iter().enumerate().filter(|(i, _)| !feet.contains(i)).map(|(_, f)| f.norm()).sum()
    }

    /// Foot centre in world, m.
    pub fn foot_position_world(&self, leg: Leg) -> Vector3<f64> {
        self.world.link_pose(self.desc.foot_link[leg.index()]).translation.vector
    }

    /// The trunk frame in world.
    pub fn trunk_pose(&self) -> Isometry3<f64> {
        self.trunk
    }

    pub fn trunk_velocity(&self) -> Vector3<f64> {
        self.trunk_vel
    }

    /// Joint angles and velocities, legs FR, FL, RR, RL.
    pub fn joints(&self) -> (&[f64; NUM_JOINTS], &[f64; NUM_JOINTS]) {
        (&self.q, &self.dq)
    }

    /// Torques applied in the last step, N·m.
    pub fn applied_torques(&self) -> &[f64; NUM_JOINTS] {
        &self.tau
    }

    /// The truth, as `sim_truth_t`.
    pub fn truth(&self) -> SimTruth {
        let p = self.trunk.translation.vector;
        let r = self.trunk.rotation;
        let mut t = SimTruth {
            utime: (self.time_s() * 1e6).round() as i64,
            tick: self.tick,
            p_world_m: [p.x, p.y, p.z],
            quat: [r.w, r.i, r.j, r.k],
            v_world_mps: [self.trunk_vel.x, self.trunk_vel.y, self.trunk_vel.z],
            omega_world_radps: [self.omega.x, self.omega.y, self.omega.z],
            ..Default::default()
        };
        for leg in Leg::ALL {
            let i = leg.index();
            let f = self.foot_force_world(leg);
            let pf = self.foot_position_world(leg);
            t.f_foot_world_n[i] = [f.x as f32, f.y as f32, f.z as f32];
            t.p_foot_world_m[i] = [pf.x as f32, pf.y as f32, pf.z as f32];
            t.foot_contact[i] = self.contacts.points[self.desc.foot_link[i] + 1] > 0;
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
                self.friction = c.friction.into();
                self.world.set_friction(self.friction);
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
