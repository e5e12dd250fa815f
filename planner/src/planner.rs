//! The planner's step: `(state estimate, user command) -> leg plan`.

use crate::command_shaping::Shaper;
use crate::config::{InertiaSource, PitchReference, PlannerConfig, StanceGains};
use crate::gait::{self, Gait, LegPhase};
use crate::hip_rise::HipRise;
use crate::qp::{FootTorques, ForceRequest, Qp, QpOutcome, QpSolver, QpWeights};
use crate::speed_governor::{GovernorLimits, SpeedGovernor};
use crate::speed_trim::SpeedTrim;
use crate::swing;
use crate::templates::{self, StanceTime, Template, Touchdown};
use bound_model::{stand_q_all, Leg, Robot};
use bound_types::bound::{LegPlan, StateEstimate, UserCommand};
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// The unitree_guide controller's tuned body inertia (control.md), kg m².
const UNITREE_GUIDE_INERTIA: [f64; 3] = [0.132, 0.3475, 0.3775];
/// Leg pairs: front (FR, FL) and rear (RR, RL).
pub(crate) const PAIRS: [[usize; 2]; 2] = [[0, 1], [2, 3]];

/// The single rigid body the QP plans for, from the URDF.
#[derive(Debug, Clone)]
pub struct BodyModel {
    pub mass_kg: f64,
    /// Inertia about the CoM, body axes.
    pub inertia_kgm2: Matrix3<f64>,
    /// CoM in the body (trunk) frame, standing.
    pub com_body_m: Vector3<f64>,
    /// Hip joints in the body frame.
    pub hips_body_m: [Vector3<f64>; 4],
    /// Standing feet in the body frame.
    pub feet_body_m: [Vector3<f64>; 4],
    /// Height of a foot's frame (its sphere's centre) standing on flat ground, m.
    pub foot_radius_m: [f64; 4],
    /// The hips' height above the ground in the URDF's stand pose, m: where wbc stands
    /// them when the operator asks for no height (`Robot::stand_hip_height_m`).
    pub stand_hip_height_m: f64,
}

impl BodyModel {
    pub fn from_robot(robot: &Robot, cfg: &PlannerConfig) -> BodyModel {
        let mp = robot.mass_properties(&stand_q_all());
        let inertia_kgm2 = match cfg.inertia {
            InertiaSource::Urdf => mp.inertia_com_kgm2,
            InertiaSource::UnitreeGuide => Matrix3::from_diagonal(&Vector3::from(UNITREE_GUIDE_INERTIA)),
        };
        BodyModel {
            mass_kg: mp.total_mass_kg,
            inertia_kgm2,
            com_body_m: mp.com_m,
            hips_body_m: Leg::ALL.map(|l| robot.leg(l).hip_position()),
            feet_body_m: Leg::ALL.map(|l| robot.foot_position(l, bound_model::STAND_Q_RAD)),
            foot_radius_m: Leg::ALL.map(|l| robot.foot_radius_m(l)),
            stand_hip_height_m: robot.stand_hip_height_m(),
        }
    }
}

/// Counters of the planner.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlannerStats {
    pub plans: u64,
    pub qp_infeasible: u64,
    pub qp_failed: u64,
    pub bad_estimates: u64,
    /// Times the estimates jumped (a new state source, a restart) and the gait started over.
    pub resets: u64,
    /// USER_COMMANDs rejected (non-finite, unknown, out of range); the last valid one stayed.
    pub rejected_commands: u64,
    /// Swings whose every profile was predicted past the joints' velocity limits.
    pub swings_past_joint_limits: u64,
    /// Plans in which the speed governor lowered its ceiling (a stance joint at its limit).
    pub governed_steps: u64,
}

/// An estimate this little older than the last one planned from (or of its
/// time) is a duplicate or a late datagram, µs; further back is a restart.
const REPEAT_WINDOW_US: i64 = 20_000;

/// Estimates further apart than this (or going back in time) come from a new
/// state source: the planner starts over, µs. (wbc uses the same 0.5 s: a
/// machine stalling for tens of ms is not a new source.)
const DISCONTINUITY_US: i64 = 500_000;

/// Below this commanded forward speed the speed loop lets its trim go, m/s (a robot told to
/// stop is not trimmed to keep moving).
const SPEED_TRIM_MIN_COMMAND_MPS: f64 = 0.1;

/// The governor's levels in rad/s: the config's fractions of the robot's velocity limit.
fn governor_limits(cfg: &PlannerConfig, robot: &Robot) -> GovernorLimits {
    let limit = robot.velocity_limit_radps();
    GovernorLimits {
        limit_radps: cfg.speed_governor_limit * limit,
        release_radps: cfg.speed_governor_release * limit,
        sustain_s: cfg.speed_governor_sustain_s,
        fall_mps2: cfg.speed_governor_fall_mps2,
        rise_mps2: cfg.speed_governor_rise_mps2,
        backoff: cfg.speed_governor_backoff,
    }
}

/// A pair's touchdown as it happened, world frame: the templates take it along the
/// heading of the moment ([`TouchdownState::along_heading`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct TouchdownState {
    hip_m: Vector3<f64>,
    hip_v_mps: Vector3<f64>,
    /// The pair's feet, their mean.
    foot_m: Vector3<f64>,
}

impl TouchdownState {
    /// The template's touchdown: positions and velocity along the heading `to_heading`
    /// (world to heading frame) looks along.
    fn along_heading(&self, to_heading: &Rotation3<f64>) -> Touchdown {
        Touchdown {
            hip_x_m: (to_heading * self.hip_m).x,
            hip_vx_mps: (to_heading * self.hip_v_mps).x,
            foot_x_m: (to_heading * self.foot_m).x,
        }
    }
}

/// How the robot turns: the heading of its path now (the commanded yaw, about world z) and
/// the shaped yaw rate command, rad/s.
struct Turn {
    heading: Rotation3<f64>,
    yaw_rate_radps: f64,
}

/// The planner's memory between steps.
pub struct Planner {
    cfg: PlannerConfig,
    model: BodyModel,
    gait: Gait,
    gravity: f64,
    bound_start_utime: Option<i64>,
    prev_stance: [bool; 4],
    touchdown: [Option<TouchdownState>; 2],
    front_touchdown_t: f64,
    /// When each pair last touched down (estimate clock), s.
    touchdown_t: [f64; 2],
    swing_start: [Option<Vector3<f64>>; 4],
    /// Each swing's foothold at its last tick on schedule: where a late leg keeps aiming
    /// (`[planner] late_touchdown_holds_foothold`).
    swing_end: [Option<Vector3<f64>>; 4],
    /// Each swing's speed profile, chosen at its lift-off ([`crate::joint_speed`]).
    swing_ramp: [Option<f64>; 4],
    /// The robot, for the joint rates a swing asks for.
    robot: Robot,
    /// The forward speed loop of LIP and SLIP (`[planner] speed_trim_gain_per_s`).
    speed_trim: SpeedTrim,
    /// The ceiling the stance joints' rates put on the speed (`[planner] speed_governor_*`).
    governor: SpeedGovernor,
    /// The hip templates' rise with the pitch mean (`[planner] hip_height_with_pitch`).
    hip_rise: HipRise,
    f_prev: [Vector3<f64>; 4],
    /// The forward speed and yaw rate the templates follow: the operator's, shaped
    /// ([`crate::command_shaping`]).
    vx_shaped: Shaper,
    yaw_rate_shaped: Shaper,
    yaw_des: Option<f64>,
    last_utime: Option<i64>,
    last_tick: Option<i64>,
    solver: QpSolver,
    pub stats: PlannerStats,
    /// Times the QP (the caller's clock; see [`crate::clock`]).
    clock: Box<dyn crate::Stopwatch>,
    /// The operator's command, checked (see [`crate::command_gate`]).
    gate: crate::CommandGate,
}

/// An estimate the planner can use: every value finite and a unit quaternion
/// (wbc sends a zero quaternion with the estimate of a state it rejected).
fn finite(e: &StateEstimate) -> bool {
    let norm2: f32 = e.quat.iter().map(|q| q * q).sum();
    e.p_world_m.iter().chain(&e.v_world_mps).chain(&e.quat).chain(&e.omega_world_radps).all(|x| x.is_finite())
        && e.p_foot_world_m.iter().flatten().all(|x| x.is_finite())
        && (norm2 - 1.0).abs() < QUATERNION_NORM_TOLERANCE
}

/// The fastest |dq| among the joints of the legs in `stance` (the last plan's), rad/s; 0 with
/// none.
fn stance_joint_speed(stance: &[bool; 4], est: &StateEstimate) -> f64 {
    let legs = (0..4).filter(|&i| stance[i]);
    legs.flat_map(|i| est.dq[3 * i..3 * i + 3].iter()).map(|d| f64::from(d.abs())).fold(0.0, f64::max)
}

/// How far from 1 the squared norm of an estimate's quaternion may be.
const QUATERNION_NORM_TOLERANCE: f32 = 0.1;

fn v3(a: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(a[0].into(), a[1].into(), a[2].into())
}

fn put(out: &mut [f32; 3], v: &Vector3<f64>) {
    *out = [v.x as f32, v.y as f32, v.z as f32];
}

fn clamp3(v: Vector3<f64>, limit: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(v.x.clamp(-limit[0], limit[0]), v.y.clamp(-limit[1], limit[1]), v.z.clamp(-limit[2], limit[2]))
}

fn mul3(a: &[f64; 3], v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a[0] * v.x, a[1] * v.y, a[2] * v.z)
}

/// How points of the torso (the CoM, each hip) hang off one another in the targets.
#[derive(Debug, Clone, Copy)]
enum Attachment {
    /// LIP, SLIP and standing (eqs 4-5): through the measured, turning body.
    Turning { r: Rotation3<f64>, w_world: Vector3<f64> },
    /// CoM driving (the paper, after Bledt 2018): a torso that does not turn, so every point
    /// of it moves as the hip does; offsets are taken in the desired (yaw-only) orientation.
    Translating { rot_des: UnitQuaternion<f64> },
}

impl Attachment {
    /// World position and velocity offsets of a body-frame vector between two torso points.
    fn offset(&self, body_m: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Attachment::Turning { r, w_world } => {
                let arm = r * body_m;
                (arm, w_world.cross(&arm))
            }
            Attachment::Translating { rot_des } => (rot_des.transform_vector(body_m), Vector3::zeros()),
        }
    }

    /// The target of the point `body_m` away (body frame) from a point with target `p`, `v`.
    fn carry(&self, p: &Vector3<f64>, v: &Vector3<f64>, body_m: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let (dp, dv) = self.offset(body_m);
        (p + dp, v + dv)
    }
}

/// What the body PD is asked to do this step.
struct BodyTarget {
    /// Free pitch: the QP gets no pitch-torque objective at all.
    pitch_free: bool,
    p_com: Vector3<f64>,
    v_com: Vector3<f64>,
    rot: UnitQuaternion<f64>,
    /// The trunk's desired angular velocity, world frame, rad/s: the commanded turn about z.
    w_world_radps: Vector3<f64>,
    /// How the hips' targets follow from the CoM's.
    attach: Attachment,
    kp_pos: [f64; 3],
    kd_pos: [f64; 3],
    kp_rot: [f64; 3],
    kd_rot: [f64; 3],
    /// Feed-forward acceleration of the CoM beside the PD, world frame, m/s².
    a_ff_world_mps2: Vector3<f64>,
}

impl Planner {
    pub fn new(cfg: PlannerConfig, robot: &Robot) -> Planner {
        let gate = crate::CommandGate::new(crate::CommandLimits::from_config(&cfg));
        let speed_trim =
            SpeedTrim::new(cfg.speed_trim_gain_per_s, cfg.speed_trim_max_mps, cfg.period_s, SPEED_TRIM_MIN_COMMAND_MPS);
        let model = BodyModel::from_robot(robot, &cfg);
        let hip_rise = HipRise::for_body(&model);
        let governor = SpeedGovernor::new(governor_limits(&cfg, robot));
        Planner {
            model,
            gait: Gait::bounding(&cfg),
            gravity: cfg.gravity_mps2,
            cfg,
            bound_start_utime: None,
            prev_stance: [true; 4],
            touchdown: [None; 2],
            front_touchdown_t: 0.0,
            touchdown_t: [0.0; 2],
            swing_start: [None; 4],
            swing_end: [None; 4],
            swing_ramp: [None; 4],
            robot: robot.clone(),
            speed_trim,
            governor,
            hip_rise,
            f_prev: [Vector3::zeros(); 4],
            vx_shaped: Shaper::default(),
            yaw_rate_shaped: Shaper::default(),
            yaw_des: None,
            last_utime: None,
            last_tick: None,
            solver: QpSolver::default(),
            stats: PlannerStats::default(),
            clock: Box::new(crate::WallClock::default()),
            gate,
        }
    }

    /// This planner timing its QP with `clock` (a [`FrozenClock`](crate::FrozenClock)
    /// makes every plan deterministic, `qp_solve_us` included).
    pub fn with_clock(mut self, clock: Box<dyn crate::Stopwatch>) -> Planner {
        self.clock = clock;
        self
    }

    /// Forgets the gait, touchdowns, swing starts and heading: after a swap of
    /// the state source the world frame and the clock are new.
    fn restart(&mut self) {
        self.stats.resets += 1;
        self.bound_start_utime = None;
        self.prev_stance = [true; 4];
        self.touchdown = [None; 2];
        self.front_touchdown_t = 0.0;
        self.touchdown_t = [0.0; 2];
        self.swing_start = [None; 4];
        self.swing_end = [None; 4];
        self.speed_trim.reset();
        self.governor.reset();
        self.f_prev = [Vector3::zeros(); 4];
        self.vx_shaped.reset(0.0);
        self.yaw_rate_shaped.reset(0.0);
        self.yaw_des = None;
        self.last_utime = None;
        self.last_tick = None;
    }

    pub fn a1_default() -> Planner {
        Planner::new(PlannerConfig::defaults(), &Robot::a1())
    }

    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    pub fn model(&self) -> &BodyModel {
        &self.model
    }

    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    pub fn weights(&self) -> QpWeights {
        let c = &self.cfg;
        QpWeights {
            s: c.s_weights,
            w: c.w_weights,
            u: c.u_weight,
            alpha: c.alpha,
            beta: c.beta,
            mu: c.mu,
            min_fz_n: c.min_normal_force_n,
            max_fz_n: c.max_normal_force_n,
        }
    }

    /// Whether `est` repeats an estimate already planned from: of its time or
    /// up to [`REPEAT_WINDOW_US`] before it (a duplicated or overtaken
    /// datagram). Such an estimate must not be planned from again: to
    /// [`Planner::step`] time that goes back is a restart.
    pub fn is_repeat(&self, est: &StateEstimate) -> bool {
        bound_bus::stamped::is_repeat(self.last_utime, est.utime, REPEAT_WINDOW_US)
    }

    /// One plan.
    pub fn step(&mut self, est: &StateEstimate, cmd: &UserCommand) -> LegPlan {
        self.stats.plans += 1;
        let cmd = &self.gate.pass(cmd).clone();
        self.stats.rejected_commands = self.gate.rejected;
        let mut plan =
            LegPlan { utime: est.utime, tick: est.tick, qp_status: LegPlan::QP_NOT_RUN, ..Default::default() };
        if !finite(est) {
            self.stats.bad_estimates += 1;
            plan.stance = [true; 4];
            return plan;
        }
        let jumped = self.last_utime.is_some_and(|u| est.utime <= u || est.utime - u > DISCONTINUITY_US)
            || self.last_tick.is_some_and(|t| est.tick <= t || est.tick - t > DISCONTINUITY_US / 1000);
        if jumped {
            self.restart();
        }
        self.last_tick = Some(est.tick);
        let dt = self.last_utime.map_or(0.0, |u| (est.utime - u) as f64 * 1e-6).clamp(0.0, 0.1);
        self.last_utime = Some(est.utime);
        let q = est.quat;
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(q[0].into(), q[1].into(), q[2].into(), q[3].into()));
        let r = rot.to_rotation_matrix();
        let p = v3(&est.p_world_m);
        let v = v3(&est.v_world_mps);
        let w = v3(&est.omega_world_radps);
        let com_arm = r * self.model.com_body_m;
        let com = p + com_arm;
        let v_com = v + w.cross(&com_arm);
        let feet: [Vector3<f64>; 4] = est.p_foot_world_m.map(|f| v3(&f));
        let (_, _, yaw) = rot.euler_angles();
        let yaw_des = *self.yaw_des.get_or_insert(yaw);
        let yaw_rate = self.yaw_rate_shaped.step(f64::from(cmd.yaw_rate_radps), dt, &self.cfg.yaw_shaping());
        self.yaw_des = Some(yaw_des + yaw_rate * dt);
        plan.yaw_rate_shaped_radps = yaw_rate as f32;
        let template = Template::from_id(cmd.template_id).unwrap_or(Template::Slip);
        plan.template_id = template.id();
        let swing_height_m = self.cfg.swing_height_for(template);

        let bounding = cmd.mode == UserCommand::MODE_BOUND;
        let forward_mps = v_com.x * yaw.cos() + v_com.y * yaw.sin();
        let vx_cmd_max = self.cfg.max_speed_mps;
        let vx_asked = f64::from(cmd.vx_mps).clamp(-vx_cmd_max, vx_cmd_max);
        let mut vx_cmd = if bounding {
            if self.bound_start_utime.is_none() {
                // A bound begins from the speed the robot has (rest, or a run a restarted
                // planner takes over), never with a jump to the command.
                self.vx_shaped.reset(forward_mps.clamp(-vx_cmd_max, vx_cmd_max));
            }
            let shaped = self.vx_shaped.step(vx_asked, dt, &self.cfg.speed_shaping());
            plan.vx_shaped_mps = shaped as f32;
            shaped
        } else {
            0.0
        };
        let (scheduled, phases): ([LegPhase; 4], [LegPhase; 4]) = if bounding {
            self.gait.follow_template(&self.cfg, template);
            self.gait.follow_speed(forward_mps, self.bound_start_utime.map(|_| dt));
            self.hip_rise.update(&self.cfg, &self.robot, &self.gait, template);
            if self.cfg.speed_governor_templates.contains(&template) {
                let commanded = vx_cmd;
                let stance_radps = stance_joint_speed(&self.prev_stance, est);
                let average = self.speed_trim.average_mps().unwrap_or(forward_mps);
                let t_s = est.utime as f64 * 1e-6;
                vx_cmd = self.governor.step(t_s, dt, stance_radps, commanded, average, self.gait.period_now_s());
                plan.vx_governed_mps = (commanded - vx_cmd) as f32;
                self.stats.governed_steps = self.governor.governed_steps;
            }
            if template != Template::Com {
                let commanded = vx_cmd;
                self.speed_trim.max_mps = self.cfg.speed_trim_max_for(template);
                vx_cmd = self.speed_trim.step(commanded, forward_mps, dt);
                plan.vx_trim_mps = (vx_cmd - commanded) as f32;
            }
            if self.bound_start_utime.is_none() {
                self.gait.restart_stride();
            }
            let start = *self.bound_start_utime.get_or_insert(est.utime);
            let t = (est.utime - start) as f64 * 1e-6;
            let scheduled = self.gait.schedule(t);
            plan.period_s = self.gait.period_now_s() as f32;
            (scheduled, gait::with_contacts(&self.cfg, scheduled, &est.contact))
        } else {
            self.bound_start_utime = None;
            self.speed_trim.reset();
            self.governor.reset();
            (gait::standing(), gait::standing())
        };
        let stance = phases.map(|l| l.stance);
        let heading = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
        let v_cmd_world = heading * Vector3::new(vx_cmd, f64::from(cmd.vy_mps), 0.0);
        let t_now = est.utime as f64 * 1e-6;

        // Touchdowns and lift-offs.
        for (pi, pair) in PAIRS.iter().enumerate() {
            let now = pair.iter().any(|&i| stance[i]);
            let before = pair.iter().any(|&i| self.prev_stance[i]);
            if now && !before {
                let hip = self.pair_hip_world(&p, &r, pair);
                let hip_v = v + w.cross(&(hip - p));
                let foot_m = pair.iter().map(|&i| feet[i]).sum::<Vector3<f64>>() / 2.0;
                self.touchdown[pi] = Some(TouchdownState { hip_m: hip, hip_v_mps: hip_v, foot_m });
                self.touchdown_t[pi] = t_now;
                if pi == 0 {
                    self.front_touchdown_t = t_now;
                }
            }
        }
        for i in 0..4 {
            if self.prev_stance[i] && !stance[i] || self.swing_start[i].is_none() {
                self.swing_start[i] = Some(feet[i]);
                self.swing_end[i] = None;
                self.swing_ramp[i] = None;
            }
        }
        self.prev_stance = stance;

        // The body target.
        // The path's heading is the commanded yaw, not the trunk's: the trunk yaws a little
        // each stride, and a frame that swung with it would shake every target with it.
        let turn = Turn { heading: Rotation3::from_axis_angle(&Vector3::z_axis(), yaw_des), yaw_rate_radps: yaw_rate };
        let target = if !bounding {
            self.standing_target(cmd, &feet, &stance, yaw_des, yaw_rate, &r, &w)
        } else {
            self.bounding_target(template, &phases, &p, &r, &w, &com, &v_com, &v_cmd_world, &turn, yaw_des, t_now)
        };

        // Forces.
        if let Some(t) = &target {
            let started_us = self.clock.now_us();
            let (a_lin, a_ang) = self.body_pd(t, &com, &v_com, &rot, &w);
            let inertia_world = r * self.model.inertia_kgm2 * r.transpose();
            let m = self.model.mass_kg;
            let force = m * (a_lin + Vector3::new(0.0, 0.0, self.gravity));
            let torque = inertia_world * a_ang;
            let req = ForceRequest {
                stance,
                r_foot_m: feet.map(|f| f - com),
                wrench: [force.x, force.y, force.z, torque.x, torque.y, torque.z],
                f_prev: self.f_prev,
                torques: self.joint_torques(&stance, est, &r),
            };
            let mut weights = self.weights();
            if t.pitch_free {
                // Free pitch: whatever pitch torque the forces make is accepted; asking for
                // zero would trade away the vertical force that carries the robot.
                weights.s[4] = 0.0;
            }
            let sol = self.solver.solve(&Qp::build(&req, &weights));
            plan.qp_iterations = sol.iterations as i32;
            let f = match sol.outcome {
                QpOutcome::Solved => {
                    let net: Vector3<f64> = sol.f.iter().sum();
                    if (net - force).norm() > self.cfg.infeasible_force_fraction * m * self.gravity {
                        self.stats.qp_infeasible += 1;
                        plan.qp_status = LegPlan::QP_INFEASIBLE;
                    } else {
                        plan.qp_status = LegPlan::QP_OK;
                    }
                    sol.f
                }
                QpOutcome::Infeasible | QpOutcome::Failed => {
                    if sol.outcome == QpOutcome::Infeasible {
                        self.stats.qp_infeasible += 1;
                        plan.qp_status = LegPlan::QP_INFEASIBLE;
                    } else {
                        self.stats.qp_failed += 1;
                        plan.qp_status = LegPlan::QP_FAILED;
                    }
                    self.gravity_compensation(&stance)
                }
                QpOutcome::NoStance => [Vector3::zeros(); 4],
            };
            plan.qp_solve_us = (self.clock.now_us() - started_us) as f32;
            self.f_prev = f;
            for i in 0..4 {
                put(&mut plan.f_world_n[i], &f[i]);
            }
            self.hip_targets(&mut plan, t, &stance);
        } else {
            self.f_prev = [Vector3::zeros(); 4];
        }

        // Swing legs.
        let speed = v_com.xy().norm();
        for (i, leg) in Leg::ALL.into_iter().enumerate() {
            plan.stance[i] = phases[i].stance;
            plan.phase[i] = phases[i].phase as f32;
            plan.phase_rate_hz[i] = phases[i].rate_hz as f32;
            if phases[i].stance {
                continue;
            }
            let start = self.swing_start[i].unwrap_or(feet[i]);
            let held = self.swing_end[i].filter(|_| scheduled[i].stance && self.cfg.late_touchdown_holds_foothold);
            let mut end = match held {
                // Late: the foothold stays where the swing aimed on schedule. Recomputed, it
                // would move on with the hip (the Raibert step's (1 - phase) term is spent),
                // and the foot would land moving at the trunk's speed.
                Some(end) => end,
                None => {
                    let mut at = self.foothold(leg, phases[i].phase, &p, &r, &turn, &v_com, &v_cmd_world, speed);
                    at.z -= swing::touchdown_depth_m(&self.cfg, template, speed);
                    at
                }
            };
            if scheduled[i].stance {
                // Landing late: reach on down below where the ground was expected.
                let late_s = scheduled[i].phase * self.gait.stance_s(gait::pair_of(i));
                end.z -= (late_s * self.cfg.late_touchdown_reach_mps).min(self.cfg.late_touchdown_reach_max_m);
            } else {
                self.swing_end[i] = Some(end);
            }
            put(&mut plan.swing_start_world_m[i], &start);
            put(&mut plan.swing_end_world_m[i], &end);
            plan.swing_height_m[i] = swing_height_m as f32;
            let ramp = match self.swing_ramp[i] {
                Some(r) => r,
                None => {
                    let hip_v = v + w.cross(&(r * self.model.hips_body_m[i]));
                    let t_s = 1.0 / phases[i].rate_hz.max(1e-3);
                    let chosen = self.choose_ramp(leg, &p, &r, &hip_v, &start, &end, swing_height_m, t_s);
                    *self.swing_ramp[i].insert(chosen)
                }
            };
            plan.swing_ramp[i] = ramp as f32;
        }
        plan
    }

    /// The speed profile of a swing starting now: the cycloid's ramp (`swing_ramp`), or
    /// with `swing_within_joint_limits` the smoothest that keeps the predicted joint rates
    /// within the URDF's velocity limits (times `swing_joint_speed_margin`).
    #[allow(clippy::too_many_arguments)]
    fn choose_ramp(
        &mut self,
        leg: Leg,
        p: &Vector3<f64>,
        r: &Rotation3<f64>,
        hip_v: &Vector3<f64>,
        start: &Vector3<f64>,
        end: &Vector3<f64>,
        height_m: f64,
        duration_s: f64,
    ) -> f64 {
        if !self.cfg.swing_within_joint_limits {
            return self.cfg.swing_ramp;
        }
        let limit = self.robot.leg_velocity_limit_radps(leg);
        let swing = crate::joint_speed::Swing {
            robot: &self.robot,
            leg,
            p_base_m: *p,
            r_base: *r,
            v_hip_mps: *hip_v,
            start_m: *start,
            end_m: *end,
            height_m,
            duration_s,
        };
        let (ramp, peak) = swing.ramp_within(self.cfg.swing_ramp, limit * self.cfg.swing_joint_speed_margin);
        if peak > limit * self.cfg.swing_joint_speed_margin {
            self.stats.swings_past_joint_limits += 1;
        }
        ramp
    }

    fn pair_hip_world(&self, p: &Vector3<f64>, r: &Rotation3<f64>, pair: &[usize; 2]) -> Vector3<f64> {
        p + r * ((self.model.hips_body_m[pair[0]] + self.model.hips_body_m[pair[1]]) / 2.0)
    }

    fn standing_target(
        &self,
        cmd: &UserCommand,
        feet: &[Vector3<f64>; 4],
        stance: &[bool; 4],
        yaw_des: f64,
        yaw_rate_radps: f64,
        r: &Rotation3<f64>,
        w: &Vector3<f64>,
    ) -> Option<BodyTarget> {
        if cmd.mode == UserCommand::MODE_DAMPING || !stance.iter().all(|&s| s) {
            return None;
        }
        let centre: Vector3<f64> = feet.iter().sum::<Vector3<f64>>() / 4.0;
        // USER_COMMAND.body_height_m is the hips' height above the ground, as wbc stands them.
        let hip_height_m =
            if cmd.body_height_m > 0.0 { f64::from(cmd.body_height_m) } else { self.model.stand_hip_height_m };
        let ground_z = centre.z - self.model.foot_radius_m.iter().sum::<f64>() / 4.0;
        let hips_z_body = self.model.hips_body_m.iter().map(|h| h.z).sum::<f64>() / 4.0;
        let c = &self.cfg;
        Some(BodyTarget {
            pitch_free: false,
            // The trunk level with its hips `hip_height_m` above the ground under the feet, the
            // CoM over the support centre.
            p_com: Vector3::new(centre.x, centre.y, ground_z + hip_height_m - hips_z_body + self.model.com_body_m.z),
            v_com: Vector3::zeros(),
            rot: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_des),
            w_world_radps: Vector3::new(0.0, 0.0, yaw_rate_radps),
            attach: Attachment::Turning { r: *r, w_world: *w },
            kp_pos: c.kp_pos_stand,
            kd_pos: c.kd_pos_stand,
            kp_rot: c.kp_rot_stand,
            kd_rot: c.kd_rot_stand,
            a_ff_world_mps2: Vector3::zeros(),
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn bounding_target(
        &self,
        template: Template,
        phases: &[LegPhase; 4],
        p: &Vector3<f64>,
        r: &Rotation3<f64>,
        w: &Vector3<f64>,
        com: &Vector3<f64>,
        v_com: &Vector3<f64>,
        v_cmd: &Vector3<f64>,
        turn: &Turn,
        yaw_des: f64,
        t_now: f64,
    ) -> Option<BodyTarget> {
        let pi = (0..2).find(|&k| PAIRS[k].iter().any(|&i| phases[i].stance))?;
        let pair = &PAIRS[pi];
        let leg_phase = pair.iter().map(|&i| phases[i]).find(|l| l.stance).expect("a stance leg");
        let t_s = leg_phase.phase * self.gait.stance_s(pi);
        let hip_now = self.pair_hip_world(p, r, pair);
        // The templates run along the heading: forward (x) and left (y) of the commanded
        // yaw, so a robot that turns is driven along its path, not along world x.
        let to_heading = turn.heading.inverse();
        let (hip_h, v_com_h, v_cmd_h, com_h) =
            (to_heading * hip_now, to_heading * v_com, to_heading * v_cmd, to_heading * com);
        let td = match &self.touchdown[pi] {
            Some(td) => td.along_heading(&to_heading),
            None => Touchdown { hip_x_m: hip_h.x, hip_vx_mps: v_com_h.x, foot_x_m: hip_h.x },
        };
        let c = &self.cfg;
        let since_touchdown_s =
            if self.touchdown[pi].is_some() { (t_now - self.touchdown_t[pi]).max(0.0) } else { t_s };
        let when = StanceTime { since_touchdown_s, scheduled_s: t_s, stance_s: self.gait.stance_s(pi) };
        let href = templates::hip_reference(c, template, &td, when, v_cmd_h.x, v_com_h.x, hip_h.x, self.gravity);
        let z_des_m = href.z_m + self.hip_rise.rise_m(c, template, pi, v_com_h.x);
        let lateral_m = (v_cmd_h.y * t_s).clamp(-c.lateral_clamp_m, c.lateral_clamp_m);
        let hip_des_h = Vector3::new(href.x_m, hip_h.y + lateral_m, z_des_m);
        let hip_vdes_h = Vector3::new(href.vx_mps, v_cmd_h.y, href.vz_mps);
        let (hip_des, hip_vdes) = (turn.heading * hip_des_h, turn.heading * hip_vdes_h);
        let (rot, pitch_free) = match (template, c.pitch_reference) {
            (Template::Com, _) => (UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_des), false),
            (_, PitchReference::Free) => (UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_des), true),
            (_, PitchReference::Cosine) => {
                let shape = templates::PitchShape {
                    mean_scale: c.pitch_mean_scale,
                    amplitude_scale: c.pitch_amplitude_scale,
                    phase_shift_rad: c.pitch_phase_shift_rad,
                };
                let theta =
                    templates::cosine_pitch(v_com_h.x, t_now - self.front_touchdown_t, self.gait.period_now_s(), shape);
                (UnitQuaternion::from_euler_angles(0.0, theta, yaw_des), false)
            }
        };
        let hip_to_com_body =
            self.model.com_body_m - (self.model.hips_body_m[pair[0]] + self.model.hips_body_m[pair[1]]) / 2.0;
        let com_driving = template == Template::Com;
        let attach = if com_driving && c.com_rigid_translation {
            Attachment::Translating { rot_des: rot }
        } else {
            Attachment::Turning { r: *r, w_world: *w }
        };
        let (p_com, v_des) = attach.carry(&hip_des, &hip_vdes, &hip_to_com_body);
        // The clamps, too, are forward and sideways of the heading.
        let (mut p_com_h, mut v_des_h) = (to_heading * p_com, to_heading * v_des);
        p_com_h.y = p_com_h.y.clamp(com_h.y - c.lateral_com_clamp_m, com_h.y + c.lateral_com_clamp_m);
        let v_clamp = if com_driving { &c.com_velocity_clamp_mps } else { &c.velocity_clamp_mps };
        v_des_h.x = v_des_h.x.clamp(v_com_h.x - v_clamp[0], v_com_h.x + v_clamp[0]);
        v_des_h.y = v_des_h.y.clamp(v_com_h.y - v_clamp[1], v_com_h.y + v_clamp[1]);
        let (p_com, v_des) = (turn.heading * p_com_h, turn.heading * v_des_h);
        let late = leg_phase.phase > c.late_stance_phase || com_driving && c.com_stance_gains == StanceGains::Late;
        let (kp_pos, kd_pos, mut kp_rot, mut kd_rot) = if late {
            (c.kp_pos_late, c.kd_pos_late, c.kp_rot_late, c.kd_rot_late)
        } else {
            (c.kp_pos_early, c.kd_pos_early, c.kp_rot_early, c.kd_rot_early)
        };
        if pitch_free {
            kp_rot[1] = 0.0;
            kd_rot[1] = 0.0;
        }
        let flight_mps2 = if com_driving || !c.flight_feedforward {
            0.0
        } else {
            templates::flight_feedforward_mps2(self.gravity, self.gait.period_now_s(), self.gait.stance_s(pi))
        };
        // A turn's centripetal acceleration, v ω toward the inside, given rather than left
        // for the velocity error to build up; a stance gives it for the flights as well.
        let centripetal_mps2 =
            v_cmd_h.x * turn.yaw_rate_radps * templates::stance_share(self.gait.period_now_s(), self.gait.stance_s(pi));
        let a_ff_world_mps2 = turn.heading * Vector3::new(0.0, centripetal_mps2, flight_mps2);
        Some(BodyTarget {
            pitch_free,
            p_com,
            v_com: v_des,
            rot,
            w_world_radps: Vector3::new(0.0, 0.0, turn.yaw_rate_radps),
            attach,
            kp_pos,
            kd_pos,
            kp_rot,
            kd_rot,
            a_ff_world_mps2,
        })
    }

    /// Desired linear and angular accelerations, clamped (control.md).
    fn body_pd(
        &self,
        t: &BodyTarget,
        com: &Vector3<f64>,
        v_com: &Vector3<f64>,
        rot: &UnitQuaternion<f64>,
        w: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let a = mul3(&t.kp_pos, &(t.p_com - com)) + mul3(&t.kd_pos, &(t.v_com - v_com)) + t.a_ff_world_mps2;
        // Rotation error log(R_d Rᵀ), world frame; the gains act in body axes.
        let err = (t.rot * rot.inverse()).scaled_axis();
        let err_body = rot.inverse() * err;
        let w_err_body = rot.inverse() * (t.w_world_radps - w);
        let alpha_body = mul3(&t.kp_rot, &err_body) + mul3(&t.kd_rot, &w_err_body);
        (clamp3(a, &self.cfg.acc_limit_lin), clamp3(rot * alpha_body, &self.cfg.acc_limit_ang))
    }

    /// The torque rows of the QP: each stance foot's force through its leg's Jacobian, and what
    /// the joints' motors give at their measured speeds (`[planner] qp_torque_curve`), times
    /// `qp_torque_fraction` (room for wbc's joint PD and its height compensation).
    fn joint_torques(&self, stance: &[bool; 4], est: &StateEstimate, r: &Rotation3<f64>) -> [Option<FootTorques>; 4] {
        let Some(motor) = self.cfg.qp_motor else { return [None; 4] };
        std::array::from_fn(|i| {
            if !stance[i] {
                return None;
            }
            let leg = Leg::ALL[i];
            let q: [f64; 3] = std::array::from_fn(|j| f64::from(est.q[3 * i + j]));
            let jac = self.robot.foot_jacobian(leg, q);
            let (effort, velocity) = (self.robot.leg_effort_nm(leg), self.robot.leg_limits_velocity_radps(leg));
            let range_nm = std::array::from_fn(|j| {
                let dq = f64::from(est.dq[3 * i + j]);
                bound_model::motor::torque_range_nm(motor, dq, effort[j] * self.cfg.qp_torque_fraction, velocity[j])
            });
            Some(FootTorques { tau_per_f: -(jac.transpose() * r.transpose()), range_nm })
        })
    }

    fn gravity_compensation(&self, stance: &[bool; 4]) -> [Vector3<f64>; 4] {
        let n = stance.iter().filter(|&&s| s).count().max(1) as f64;
        let mut fz = self.model.mass_kg * self.gravity / n;
        if self.cfg.max_normal_force_n > 0.0 {
            fz = fz.min(self.cfg.max_normal_force_n);
        }
        stance.map(|s| if s { Vector3::new(0.0, 0.0, fz) } else { Vector3::zeros() })
    }

    /// Desired hip positions and velocities of the stance legs, carried from the CoM target as
    /// the target's attachment says.
    fn hip_targets(&self, plan: &mut LegPlan, t: &BodyTarget, stance: &[bool; 4]) {
        for i in (0..4).filter(|&i| stance[i]) {
            let (p, v) = t.attach.carry(&t.p_com, &t.v_com, &(self.model.hips_body_m[i] - self.model.com_body_m));
            put(&mut plan.p_hip_des_world_m[i], &p);
            put(&mut plan.v_hip_des_world_mps[i], &v);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn foothold(
        &self,
        leg: Leg,
        swing_phase: f64,
        p: &Vector3<f64>,
        r: &Rotation3<f64>,
        turn: &Turn,
        v: &Vector3<f64>,
        v_des: &Vector3<f64>,
        speed: f64,
    ) -> Vector3<f64> {
        let i = leg.index();
        let c = &self.cfg;
        let hip = p + r * self.model.hips_body_m[i];
        let kx = if leg.is_front() { c.raibert_kx_front } else { c.raibert_kx_rear };
        let pair = gait::pair_of(i);
        let (tsw, tst) = (self.gait.swing_s(pair), self.gait.stance_s(pair));
        // The step is planned in the heading the robot will have at touchdown: turning at the
        // commanded yaw rate for the rest of the swing, it carries its velocity and command
        // round with it.
        let turned = Rotation3::from_axis_angle(&Vector3::z_axis(), turn.yaw_rate_radps * (1.0 - swing_phase) * tsw);
        let heading = turned * turn.heading;
        let (v_h, v_des_h) = (turn.heading.inverse() * v, turn.heading.inverse() * v_des);
        let nominal = heading * (self.model.feet_body_m[i] - self.model.hips_body_m[i]);
        let step = heading
            * Vector3::new(
                swing::raibert_step(v_h.x, v_des_h.x, swing_phase, tsw, tst, kx),
                swing::raibert_step(v_h.y, v_des_h.y, swing_phase, tsw, tst, c.raibert_ky),
                0.0,
            );
        // Turning, the stance forces must also pull the body round (v ω toward the inside): the
        // foot goes that much outward, h v ω / g, for their line to pass through the hip and
        // leave no roll moment about it (as the trunk would lean into the turn).
        let centripetal_mps2 = v_h.x * turn.yaw_rate_radps;
        let step = step
            + heading
                * Vector3::new(0.0, -(hip.z - self.model.foot_radius_m[i]) * centripetal_mps2 / self.gravity, 0.0);
        let (forward, toward_centre) = swing::high_speed_offsets(c, speed, leg.is_front());
        let side = if leg.is_right() { 1.0 } else { -1.0 };
        let extra = heading * Vector3::new(forward, side * toward_centre, 0.0);
        let mut target = hip + nominal + step + extra;
        target.z = self.model.foot_radius_m[i];
        if c.touchdown_leg_length_m > 0.0 {
            // Within the leg's reach at touchdown: no farther ahead of the hip, as it will be
            // then, than a leg of touchdown_leg_length_m reaches from the hip's height now.
            let hip_td = hip + Vector3::new(v.x, v.y, 0.0) * ((1.0 - swing_phase) * tsw);
            let ahead_max = swing::reach_ahead_m(c.touchdown_leg_length_m, hip.z - target.z);
            let forward = heading * Vector3::x();
            let ahead = (target - hip_td).dot(&forward);
            if ahead > ahead_max {
                target -= forward * (ahead - ahead_max);
            }
        }
        target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pitched(pitch_rad: f64) -> Rotation3<f64> {
        Rotation3::from_euler_angles(0.0, pitch_rad, 0.0)
    }

    #[test]
    fn com_driving_moves_every_torso_point_with_the_hip_whatever_the_body_does() {
        let hip = Vector3::new(1.0, 0.0, 0.28);
        let v_hip = Vector3::new(2.0, 0.0, 0.0);
        let hip_to_com = Vector3::new(-0.18, 0.0, 0.0);
        let level = Attachment::Translating { rot_des: UnitQuaternion::identity() };
        let (p, v) = level.carry(&hip, &v_hip, &hip_to_com);
        assert!((p - Vector3::new(0.82, 0.0, 0.28)).norm() < 1e-12, "{p}");
        assert_eq!(v, v_hip);
        // Back from the CoM to the hip: the template's own target again.
        let (p_h, v_h) = level.carry(&p, &v, &-hip_to_com);
        assert!((p_h - hip).norm() < 1e-12 && v_h == v_hip, "{p_h} {v_h}");
        // Through a body pitched and pitching, the same hip gives another CoM target.
        let turning = Attachment::Turning { r: pitched(0.3), w_world: Vector3::new(0.0, 2.0, 0.0) };
        let (p_t, v_t) = turning.carry(&hip, &v_hip, &hip_to_com);
        assert!((p_t - p).norm() > 0.01 && (v_t - v).norm() > 0.1, "{p_t} {v_t}");
    }

    #[test]
    fn the_turning_attachment_is_eqs_4_and_5() {
        let hip = Vector3::new(0.0, 0.0, 0.3);
        let v_hip = Vector3::new(1.0, 0.0, 0.0);
        let hip_to_com = Vector3::new(-0.2, 0.0, 0.0);
        let turning =
            Attachment::Turning { r: pitched(std::f64::consts::FRAC_PI_2), w_world: Vector3::new(0.0, 1.0, 0.0) };
        let (p, v) = turning.carry(&hip, &v_hip, &hip_to_com);
        // Pitched nose-down 90 degrees, the body's -x points up: r_HC = (0, 0, 0.2).
        assert!((p - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-12, "{p}");
        // w x r_HC = (0, 1, 0) x (0, 0, 0.2) = (0.2, 0, 0).
        assert!((v - Vector3::new(1.2, 0.0, 0.0)).norm() < 1e-12, "{v}");
    }
}
