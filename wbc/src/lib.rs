//! bound's whole-body controller, 1 kHz: [`Wbc::step`] is the pure step
//! function `(a1_state_t, leg_plan_t, user_command_t) -> (a1_command_t,
//! state_estimate_t)`.
//!
//! Modes, driven by `USER_COMMAND`: damping; get up ([`get_up`]: once the
//! robot is at rest and not on its side, fold legs that are not under the
//! hips, then a smooth joint interpolation to the stand pose, then hold);
//! bound (track the planner: stance legs push with `-Jᵀ f` plus the eq 7
//! compensation, swing legs follow the plan's swing curve (the authors' cycloid by default) with the eq 8 foot PD;
//! a stance leg whose foot left the ground before its lift-off is damped, not driven: [`stance_load`]).
//! Safety before everything: a non-finite or absurd state means damping; a
//! plan older than `plan_stale_ms` is never tracked (the robot stands); a
//! new state source or a jump in ticks (a live swap) resets the estimator and
//! damps for `swap_damping_s`, then the robot stands up and follows the user
//! command again. Plans stale for `planner_lost_ms` while bounding (a lost
//! planner) make it stand, and no state for `source_lost_ms` makes it damp;
//! after either, and after a start, it bounds only when the operator asks
//! anew (a stand command, then bound).

mod config;
pub mod contact;
pub mod estimator;
pub mod get_up;
pub mod process;
pub mod stance_load;

pub use config::WbcConfig;

use bound_model::{Leg, Robot, NUM_JOINTS};
use bound_planner::swing::swing_curve;
use bound_types::bound::{A1Command, A1State, LegPlan, StateEstimate, UserCommand};
use estimator::{leg_q, orientation, Estimator};
use nalgebra::{Matrix3, Vector3};

/// What the controller is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum Mode {
    Damping,
    /// Folding the legs from `from` to `[wbc.get_up] fold_q_rad` since `start_utime`,
    /// for `duration_s`, before standing up ([`get_up`]).
    Folding {
        from: [f64; NUM_JOINTS],
        start_utime: i64,
        duration_s: f64,
    },
    /// Interpolating from `from` to the stand pose since `start_utime`.
    StandingUp {
        from: [f64; NUM_JOINTS],
        start_utime: i64,
    },
    Standing,
    Bounding {
        start_utime: i64,
    },
}

impl Mode {
    /// Its name, as the heartbeat shows it.
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Damping => "Damping",
            Mode::Folding { .. } => "Folding",
            Mode::StandingUp { .. } => "StandingUp",
            Mode::Standing => "Standing",
            Mode::Bounding { .. } => "Bounding",
        }
    }
}

/// Counters of the controller.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WbcStats {
    pub steps: u64,
    pub bad_states: u64,
    pub stale_plans: u64,
    pub source_changes: u64,
    /// States missing between two consecutive ones (lost on the bus).
    pub missed_states: u64,
    /// USER_COMMANDs rejected (non-finite, unknown, out of range); the last valid one stayed.
    pub rejected_commands: u64,
    /// Times the plans stayed stale past `planner_lost_ms` while bounding (the robot stood).
    pub planner_losses: u64,
    /// Times no state came for `source_lost_ms` (wbc damped).
    pub source_losses: u64,
    /// Times the operator's streamed commands stopped for their `deadman_ms` (wbc stood or damped).
    pub operator_losses: u64,
    /// Stance-leg ticks spent unloaded: the foot off the ground before its lift-off
    /// (`[wbc] unloaded_stance_ms`).
    pub unloaded_stance_ticks: u64,
}

/// A tick this much later than the previous one (or not after it) is a new
/// source, not lost or skipped states, s. (A restarted source counts from 0
/// again and a swapped one changes `source`; a machine that stalls for tens
/// of ms must not reset the estimator in the middle of a stride.)
const NEW_SOURCE_GAP_S: f64 = 0.5;

/// A state of the same source this little older than the last one answered
/// (or of its tick) is a duplicate or a late datagram, not a restart, s. Above
/// it (a restarted or reset source counts from 0 again) it is a new source.
const REPEAT_WINDOW_S: f64 = 0.02;

/// The simulator's `A1_STATE.source`.
const SIM_SOURCE: &str = "sim";

pub struct Wbc {
    cfg: WbcConfig,
    robot: Robot,
    estimator: Estimator,
    mode: Mode,
    stand_q: [f64; NUM_JOINTS],
    /// The standing hip height held now, m: 0 for the stand pose itself, else moving
    /// toward the operator's `body_height_m` at `stand_height_rate_mps`.
    stand_height_m: f64,
    /// The stand pose's own hip height (the model's), m.
    stand_pose_height_m: f64,
    effort_nm: [f64; NUM_JOINTS],
    last_source: Option<String>,
    last_tick: Option<i64>,
    /// After a new source or a tick jump: damping until this utime (of the new source).
    damp_until_utime: Option<i64>,
    /// While bounding: since when (state utime) the plans have been stale.
    stale_since_utime: Option<i64>,
    /// After the planner or the source was lost: bound only once the operator asks anew.
    bound_latched: bool,
    stance_ticks: [u32; 4],
    /// Each stance foot's load since its touchdown ([`stance_load`]).
    stance_load: [stance_load::LoadWatch; 4],
    /// Since when the robot has been at rest (a get-up waits for it).
    rest: get_up::RestWatch,
    /// Why a get-up the operator asks for waits, while it does.
    get_up_hold: Option<get_up::Hold>,
    /// The operator's command, checked (bound_planner::command_gate).
    gate: bound_planner::CommandGate,
    pub stats: WbcStats,
}

/// Joint rates for a foot at `foot_body` (body frame) moving at
/// `v_rel_body` = Rᵀ(ṗ_foot − ṗ_base) while the trunk turns at `w_body`:
/// d/dt(Rᵀ(p_foot − p)) = v_rel − ω_b × f = J dq. Zero near a singular leg.
fn joint_rates(
    jac: &Matrix3<f64>,
    v_rel_body: &Vector3<f64>,
    w_body: &Vector3<f64>,
    foot_body: &Vector3<f64>,
) -> Vector3<f64> {
    let f_dot = v_rel_body - w_body.cross(foot_body);
    bound_model::foot_jacobian_inverse(jac).map_or(Vector3::zeros(), |inv| inv * f_dot)
}

/// Seconds from `start_utime` to the state's time.
fn elapsed_s(s: &A1State, start_utime: i64) -> f64 {
    (s.utime - start_utime) as f64 * 1e-6
}

/// The pose a share `a` (clamped to 0..1) of the way from `from` to `to`, on a smoothstep
/// (zero joint speed at both ends).
fn smooth_between(from: &[f64; NUM_JOINTS], to: &[f64; NUM_JOINTS], a: f64) -> [f64; NUM_JOINTS] {
    let a = if a.is_finite() { a.clamp(0.0, 1.0) } else { 1.0 };
    let smooth = a * a * (3.0 - 2.0 * a);
    std::array::from_fn(|i| from[i] + smooth * (to[i] - from[i]))
}

fn v3(a: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(a[0].into(), a[1].into(), a[2].into())
}

impl Wbc {
    pub fn new(cfg: WbcConfig, robot: Robot) -> Wbc {
        let effort_nm = std::array::from_fn(|i| robot.leg_effort_nm(Leg::ALL[i / 3])[i % 3]);
        let stand_pose_height_m = robot.stand_hip_height_m();
        Wbc {
            estimator: Estimator::new(cfg.clone()),
            gate: bound_planner::CommandGate::new(cfg.command_limits),
            cfg,
            robot,
            mode: Mode::Damping,
            stand_q: bound_model::stand_q_all(),
            stand_height_m: 0.0,
            stand_pose_height_m,
            effort_nm,
            last_source: None,
            last_tick: None,
            damp_until_utime: None,
            stale_since_utime: None,
            // A controller (re)started under an old bound request does not bound until asked anew.
            bound_latched: true,
            stance_ticks: [0; 4],
            stance_load: Default::default(),
            rest: get_up::RestWatch::default(),
            get_up_hold: None,
            stats: WbcStats::default(),
        }
    }

    pub fn a1_default() -> Wbc {
        Wbc::new(WbcConfig::defaults(), Robot::a1())
    }

    pub fn config(&self) -> &WbcConfig {
        &self.cfg
    }

    pub fn mode(&self) -> &Mode {
        &self.mode
    }

    fn sane(&self, s: &A1State) -> bool {
        let finite = s.q.iter().chain(&s.dq).chain(&s.quat).chain(&s.gyro).chain(&s.accel).all(|x| x.is_finite());
        finite
            && s.q.iter().all(|q| f64::from(q.abs()) < self.cfg.absurd_q_rad)
            && s.dq.iter().all(|d| f64::from(d.abs()) < self.cfg.absurd_dq_radps)
    }

    fn damping(&self, s: &A1State) -> A1Command {
        let mut c = A1Command { utime: s.utime, tick: s.tick, mode: A1Command::MODE_DAMPING, ..Default::default() };
        c.kd = [self.cfg.damping_kd as f32; NUM_JOINTS];
        c
    }

    fn hold(&self, s: &A1State, q_des: &[f64; NUM_JOINTS]) -> A1Command {
        let mut c = A1Command { utime: s.utime, tick: s.tick, mode: A1Command::MODE_SERVO, ..Default::default() };
        for i in 0..NUM_JOINTS {
            c.q_des[i] = q_des[i] as f32;
            c.kp[i] = self.cfg.stand_kp as f32;
            c.kd[i] = self.cfg.stand_kd as f32;
        }
        c
    }

    /// Contact per foot (0..1, [`contact`]): the foot force sensors against the threshold
    /// of the state's source (a source with none of its own: the sim's), with
    /// `[wbc.contact] model = "fused"` also the feet's heights and a fresh plan's phase
    /// (advanced to this state's time). The phase never decides alone: the planner needs
    /// to see a swing foot that lands early.
    fn contacts(&self, s: &A1State, plan: Option<&LegPlan>) -> [f64; 4] {
        let threshold = self.force_threshold_raw(s);
        // The kinematics and the plan count only in the fusion.
        let fused = self.cfg.contact.model == contact::ContactModel::Fused;
        let heights = if fused { self.estimator.foot_heights_m(&self.robot, s) } else { None };
        // A fresh plan, and its age in µs.
        let fresh = plan
            .map(|p| (p, s.utime - p.utime))
            .filter(|&(_, age_us)| fused && (0.0..=self.cfg.plan_stale_ms).contains(&(age_us as f64 * 1e-3)));
        std::array::from_fn(|i| {
            let expected = fresh.map(|(p, age_us)| {
                (p.stance[i], f64::from(p.phase[i]) + f64::from(p.phase_rate_hz[i]) * (age_us as f64 * 1e-6))
            });
            let evidence = contact::FootEvidence {
                force_raw: f64::from(s.foot_force[i]),
                threshold_raw: threshold,
                height_m: heights.map(|h| h[i]),
                expected,
            };
            contact::contact_probability(&self.cfg.contact, &evidence)
        })
    }

    /// The contact threshold of the state's source, raw foot-force units (a source with none
    /// of its own: the sim's; with neither, no force counts as contact).
    fn force_threshold_raw(&self, s: &A1State) -> f64 {
        self.cfg
            .contact_force_raw
            .get(&s.source)
            .or_else(|| self.cfg.contact_force_raw.get(SIM_SOURCE))
            .copied()
            .unwrap_or(f64::INFINITY)
    }

    /// Whether `s` repeats a state already answered: the same source, at the
    /// last tick or up to [`REPEAT_WINDOW_S`] before it (a duplicated or
    /// overtaken datagram). Such a state must not be answered or stepped on:
    /// to [`Wbc::step`] a tick that goes back is a new source.
    pub fn is_repeat(&self, s: &A1State) -> bool {
        let window = (REPEAT_WINDOW_S / self.cfg.tick_s).round() as i64;
        let same_source = self.last_source.as_deref() == Some(s.source.as_str());
        same_source && bound_bus::stamped::is_repeat(self.last_tick, s.tick, window)
    }

    /// No state came for `source_lost_ms` (the process loop's clock): damp from
    /// here, and bound again only when the operator asks anew (stand, then bound).
    pub fn source_lost(&mut self) {
        self.stats.source_losses += 1;
        self.mode = Mode::Damping;
        self.bound_latched = true;
    }

    /// The operator's streamed commands stopped for their `deadman_ms`
    /// ([`bound_planner::Deadman`], the process loop's clock): what to do instead
    /// for a state from `source`, stand (`deadman_stand_sources`) or damp. Bounding
    /// waits, as after a lost planner, until the operator asks anew.
    pub fn operator_lost(&mut self, source: &str) -> bound_planner::Fallback {
        self.stats.operator_losses += 1;
        self.bound_latched = true;
        if self.cfg.deadman_stand_sources.iter().any(|s| s == source) {
            bound_planner::Fallback::Stand
        } else {
            bound_planner::Fallback::Damping
        }
    }

    /// Whether bounding waits for the operator to ask anew (after a lost planner or source).
    pub fn bound_latched(&self) -> bool {
        self.bound_latched
    }

    /// One control step.
    pub fn step(&mut self, s: &A1State, plan: Option<&LegPlan>, cmd: &UserCommand) -> (A1Command, StateEstimate) {
        self.stats.steps += 1;
        let cmd = &self.gate.pass(cmd).clone();
        self.stats.rejected_commands = self.gate.rejected;
        // A few lost states are not a new source; going back or far ahead is.
        let max_gap = (NEW_SOURCE_GAP_S / self.cfg.tick_s).round() as i64;
        let jumped = self.last_tick.is_some_and(|t| s.tick <= t || s.tick > t + max_gap);
        self.stats.missed_states += self.last_tick.map_or(0, |t| (s.tick - t - 1).clamp(0, max_gap) as u64);
        let switched = self.last_source.as_deref().is_some_and(|src| src != s.source);
        if jumped || switched {
            self.stats.source_changes += 1;
            self.estimator.reset();
            self.rest.reset();
            self.mode = Mode::Damping;
            self.damp_until_utime = Some(s.utime + (self.cfg.swap_damping_s * 1e6) as i64);
        }
        self.last_tick = Some(s.tick);
        if self.last_source.as_deref() != Some(s.source.as_str()) {
            self.last_source = Some(s.source.clone());
        }
        if !self.sane(s) {
            self.stats.bad_states += 1;
            self.mode = Mode::Damping;
            return (self.damping(s), StateEstimate { utime: s.utime, tick: s.tick, ..Default::default() });
        }
        let contact = self.contacts(s, plan);
        let est = self.estimator.update(&self.robot, s, &contact);
        self.rest.observe(&self.cfg.get_up, s);
        self.transition(s, cmd);
        let command = match &self.mode {
            Mode::Damping => self.damping(s),
            Mode::Folding { from, start_utime, duration_s } => {
                let q = smooth_between(from, &self.cfg.get_up.fold_q_all(), elapsed_s(s, *start_utime) / duration_s);
                self.hold(s, &q)
            }
            Mode::StandingUp { from, start_utime } => {
                let q = smooth_between(from, &self.stand_q, elapsed_s(s, *start_utime) / self.cfg.stand_up_s);
                self.hold(s, &q)
            }
            Mode::Standing => {
                self.follow_height(cmd);
                self.hold(s, &self.stand_pose())
            }
            Mode::Bounding { start_utime } => {
                let fresh = plan.filter(|p| (s.utime - p.utime) as f64 * 1e-3 <= self.cfg.plan_stale_ms);
                match fresh {
                    Some(p) => {
                        self.stale_since_utime = None;
                        self.track(s, &est, p, (s.utime - start_utime) as f64 * 1e-6)
                    }
                    None => {
                        self.stats.stale_plans += 1;
                        let since = *self.stale_since_utime.get_or_insert(s.utime);
                        if (s.utime - since) as f64 * 1e-3 >= self.cfg.planner_lost_ms {
                            self.stats.planner_losses += 1;
                            self.mode = Mode::Standing;
                            self.bound_latched = true;
                            self.stale_since_utime = None;
                        }
                        self.hold(s, &self.stand_q)
                    }
                }
            }
        };
        (self.clamped(command), est)
    }

    fn transition(&mut self, s: &A1State, cmd: &UserCommand) {
        self.get_up_hold = None;
        if let Some(until) = self.damp_until_utime {
            if s.utime < until {
                self.mode = Mode::Damping;
                return;
            }
            self.damp_until_utime = None;
        }
        match &self.mode {
            Mode::Folding { start_utime, duration_s, .. } if elapsed_s(s, *start_utime) >= *duration_s => {
                self.mode = Mode::StandingUp { from: self.cfg.get_up.fold_q_all(), start_utime: s.utime };
            }
            Mode::StandingUp { start_utime, .. } if elapsed_s(s, *start_utime) >= self.cfg.stand_up_s => {
                self.mode = Mode::Standing;
            }
            _ => {}
        }
        let q_now: [f64; NUM_JOINTS] = std::array::from_fn(|i| s.q[i].into());
        // Only an explicit stand request clears it: a process that has heard no operator yet
        // damps on a stand-in command, which must not count as one.
        if cmd.mode == UserCommand::MODE_STAND {
            self.bound_latched = false;
        }
        self.mode = match (&self.mode, cmd.mode) {
            (Mode::Standing, UserCommand::MODE_BOUND) if self.bound_latched => Mode::Standing,
            (_, UserCommand::MODE_DAMPING) => Mode::Damping,
            (Mode::Damping, UserCommand::MODE_STAND | UserCommand::MODE_BOUND) => self.get_up(s, q_now),
            (Mode::Bounding { .. }, UserCommand::MODE_STAND) => Mode::Standing,
            (Mode::Standing, UserCommand::MODE_BOUND) => Mode::Bounding { start_utime: s.utime },
            (m, _) => m.clone(),
        };
    }

    /// From damping on a stand or bound request: what [`get_up::start`] decides (a wait
    /// stays damping, its reason kept for the heartbeat).
    fn get_up(&mut self, s: &A1State, q_now: [f64; NUM_JOINTS]) -> Mode {
        let g = &self.cfg.get_up;
        match get_up::start(g, &self.robot, &self.rest, s, &q_now) {
            get_up::Start::Wait(hold) => {
                self.get_up_hold = Some(hold);
                Mode::Damping
            }
            get_up::Start::Fold => {
                Mode::Folding { from: q_now, start_utime: s.utime, duration_s: g.fold_duration_s(&q_now) }
            }
            get_up::Start::StandUp => Mode::StandingUp { from: q_now, start_utime: s.utime },
        }
    }

    /// Why a stand or bound request waits in damping, while it does (the heartbeat's detail).
    pub fn get_up_hold(&self) -> Option<get_up::Hold> {
        self.get_up_hold
    }

    /// Moves the standing height toward the operator's, at `stand_height_rate_mps`
    /// (0, the stand pose's own height, when the operator asks for none).
    fn follow_height(&mut self, cmd: &UserCommand) {
        let default = self.stand_pose_height_m;
        let want = if cmd.body_height_m > 0.0 { f64::from(cmd.body_height_m) } else { default };
        let now = if self.stand_height_m > 0.0 { self.stand_height_m } else { default };
        let step = self.cfg.stand_height_rate_mps * self.cfg.tick_s;
        let next = now + (want - now).clamp(-step, step);
        self.stand_height_m = if (next - default).abs() < 1e-9 { 0.0 } else { next };
    }

    /// The stand pose at the standing height held now: the feet where the stand pose
    /// puts them horizontally, the hips `stand_height_m` above the ground.
    fn stand_pose(&self) -> [f64; NUM_JOINTS] {
        if self.stand_height_m == 0.0 {
            return self.stand_q;
        }
        let mut q = self.stand_q;
        for leg in Leg::ALL {
            let i = leg.index() * 3;
            let stand = [self.stand_q[i], self.stand_q[i + 1], self.stand_q[i + 2]];
            let hip = self.robot.leg(leg).hip_position();
            let mut foot = self.robot.foot_position(leg, stand);
            foot.z = hip.z - (self.stand_height_m - self.robot.foot_radius_m(leg));
            if let Ok(leg_q) = self.robot.inverse_kinematics(leg, &foot) {
                q[i..i + 3].copy_from_slice(&leg_q);
            }
        }
        q
    }

    /// Torques within the URDF effort limits, at the last step before the robot.
    fn clamped(&self, mut c: A1Command) -> A1Command {
        for i in 0..NUM_JOINTS {
            let lim = self.effort_nm[i] as f32;
            c.tau_ff[i] = c.tau_ff[i].clamp(-lim, lim);
        }
        c
    }

    /// Tracking a fresh plan while bounding.
    fn track(&mut self, s: &A1State, est: &StateEstimate, plan: &LegPlan, t_bound_s: f64) -> A1Command {
        let rot = orientation(s);
        let r = rot.to_rotation_matrix();
        let rt = r.transpose();
        let p = v3(&est.p_world_m);
        let v = v3(&est.v_world_mps);
        let w = v3(&est.omega_world_radps);
        let since_plan_s = ((s.utime - plan.utime) as f64 * 1e-6).max(0.0);
        let threshold_raw = self.force_threshold_raw(s);
        let c = &self.cfg;
        let unloaded_after_ticks = (c.unloaded_stance_ms * 1e-3 / c.tick_s).round().max(1.0) as u32;
        let mut cmd = A1Command { utime: s.utime, tick: s.tick, mode: A1Command::MODE_SERVO, ..Default::default() };
        for leg in Leg::ALL {
            let i = leg.index();
            let q = leg_q(&s.q, leg);
            let jac = self.robot.foot_jacobian(leg, q);
            let foot_body = self.robot.foot_position(leg, q);
            let hip_body = self.robot.leg(leg).hip_position();
            let stance = plan.stance[i];
            let unloaded_ticks = if stance {
                if self.stance_ticks[i] == 0 {
                    self.stance_load[i].reset();
                }
                self.stance_ticks[i] += 1;
                self.stance_load[i].observe(f64::from(s.foot_force[i]), threshold_raw)
            } else {
                0
            };
            let unloaded = stance
                && c.unloaded_stance_ms > 0.0
                && f64::from(plan.phase[i]) >= c.unloaded_stance_phase
                && unloaded_ticks >= unloaded_after_ticks;
            let (tau, q_des, dq_des, kp, kd) = if unloaded {
                // Off the ground before its lift-off: no stance force, the joints damped where they are.
                self.stats.unloaded_stance_ticks += 1;
                (Vector3::zeros(), q, Vector3::zeros(), [0.0; 3], c.unloaded_stance_kd)
            } else if stance {
                let n_stance = (1.0 / (f64::from(plan.phase_rate_hz[i]).max(1e-3) * self.cfg.tick_s)).max(1.0);
                let com_driving = plan.template_id == UserCommand::TEMPLATE_COM;
                let ramp = if com_driving && !c.com_force_ramp {
                    1.0
                } else {
                    (c.force_ramp * f64::from(self.stance_ticks[i]) / n_stance).tanh()
                };
                let mut f = v3(&plan.f_world_n[i]) * ramp;
                // Eq 7: vertical PD on the hip height, late in stance, after the first seconds.
                let compensate = !com_driving || c.com_compensation;
                if compensate && f64::from(plan.phase[i]) > c.compensation_phase && t_bound_s > c.compensation_delay_s {
                    let kp_z = match (leg.is_front(), plan.template_id == UserCommand::TEMPLATE_SLIP) {
                        (true, true) => c.compensation_front_kp_slip,
                        (true, false) => c.compensation_front_kp_lip,
                        (false, true) => c.compensation_rear_kp_slip,
                        (false, false) => c.compensation_rear_kp,
                    };
                    let kd_z = if leg.is_front() { c.compensation_front_kd } else { c.compensation_rear_kd };
                    let hip = p + r * hip_body;
                    let hip_v = v + w.cross(&(r * hip_body));
                    f.z += kp_z * (f64::from(plan.p_hip_des_world_m[i][2]) - hip.z)
                        + kd_z * (f64::from(plan.v_hip_des_world_mps[i][2]) - hip_v.z);
                }
                let tau = -(jac.transpose() * (rt * f));
                // Joint targets: the foot where it is, the hip where the plan wants it.
                let target = hip_body + rt * (v3(&est.p_foot_world_m[i]) - v3(&plan.p_hip_des_world_m[i]));
                let q_des = self.robot.inverse_kinematics(leg, &target).unwrap_or(q);
                // ... and the joint rates that move the hip at the plan's velocity over the
                // fixed foot while the trunk turns as measured (the pitch is free).
                let dq_des = if c.stance_joint_rates {
                    let v_base_des = v3(&plan.v_hip_des_world_mps[i]) - w.cross(&(r * hip_body));
                    joint_rates(&jac, &(rt * -v_base_des), &(rt * w), &foot_body)
                } else {
                    Vector3::zeros()
                };
                (tau, q_des, dq_des, [c.stance_kp; 3], c.stance_kd)
            } else {
                self.stance_ticks[i] = 0;
                let rate = f64::from(plan.phase_rate_hz[i]);
                let phase = (f64::from(plan.phase[i]) + rate * since_plan_s).clamp(0.0, 1.0);
                let (pd, dpd) = swing_curve(
                    &v3(&plan.swing_start_world_m[i]),
                    &v3(&plan.swing_end_world_m[i]),
                    plan.swing_height_m[i].into(),
                    plan.swing_ramp[i].into(),
                    phase,
                );
                let vd = dpd * rate;
                let foot = p + r * foot_body;
                let foot_v = v3(&est.v_foot_world_mps[i]);
                let f = (pd - foot) * c.swing_foot_kp + (vd - foot_v) * c.swing_foot_kd;
                let tau = jac.transpose() * (rt * f);
                let target_body = rt * (pd - p);
                let q_des = self.robot.inverse_kinematics(leg, &target_body).unwrap_or(q);
                // control.md: the authors take dq_des from IK of the swing trajectory too;
                // without it the joint kd damps the swing (see swing_joint_rates in the config).
                let dq_des = if c.swing_joint_rates {
                    joint_rates(&jac, &(rt * (vd - v)), &(rt * w), &target_body)
                } else {
                    Vector3::zeros()
                };
                (tau, q_des, dq_des, c.swing_kp, c.swing_kd)
            };
            for j in 0..3 {
                let k = 3 * i + j;
                cmd.tau_ff[k] = tau[j] as f32;
                cmd.q_des[k] = q_des[j] as f32;
                cmd.dq_des[k] = dq_des[j] as f32;
                cmd.kp[k] = kp[j] as f32;
                cmd.kd[k] = kd as f32;
            }
        }
        cmd
    }
}
