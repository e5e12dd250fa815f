//! What a run measured, read from its log: the time series of a run
//! ([`Series`]) and the paper's figures of merit ([`Figures`]: the top tracked
//! speed, pitch, hip tracking, peak forces, joint speeds, the cost of
//! transport, the speed each stance adds). `bound experiment`, `bound report`
//! and the tests read runs through here.

use crate::joint_speed_causes::signed_causes;
use crate::motion::{MotionChoice, MotionReader, MotionSample, MotionSource};
use bound_bus::log::LogReader;
use bound_model::{LegMotion, Robot};
use bound_types::bound::{A1State, LegPlan, UserCommand};
use bound_types::channels;
use lcm_codec::Message;
use nalgebra::{UnitQuaternion, Vector3};
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum EvaluationError {
    #[error("cannot read {path}: {cause}")]
    Log { path: String, cause: std::io::Error },
    #[error("{path} has {} to read the robot's motion from{}", no_motion(*.wanted), unmatched_note(*.unmatched))]
    NoMotion { path: String, wanted: MotionChoice, unmatched: usize },
}

fn no_motion(wanted: MotionChoice) -> &'static str {
    match wanted {
        Some(MotionSource::Truth) => {
            "no SIM_TRUTH messages (a simulated run's; a robot's log has only STATE_ESTIMATE: leave out --motion truth)"
        }
        Some(MotionSource::Estimate) => "no STATE_ESTIMATE messages with their A1_STATE (record wbc's channels too)",
        None => "neither SIM_TRUTH nor STATE_ESTIMATE messages (with their A1_STATE)",
    }
}

fn unmatched_note(unmatched: usize) -> String {
    if unmatched == 0 {
        String::new()
    } else {
        format!(" ({unmatched} STATE_ESTIMATEs had no A1_STATE of their tick before them)")
    }
}

/// A speed is tracked when the stride-averaged speed is within this fraction of the command.
pub const TRACKING_TOLERANCE: f64 = 0.1;
/// ... for at least this long, s.
pub const TRACKED_FOR_S: f64 = 2.0;
/// Commands below this are not "tracking" (standing still tracks 0 trivially), m/s.
pub const MIN_TRACKED_MPS: f64 = 0.1;
/// Bins of forward speed for the figures against speed, m/s, and the samples a bin needs.
pub const SPEED_BIN_MPS: f64 = 0.25;
pub const MIN_BIN_SAMPLES: usize = 200;
/// The share of each speed bin's fastest samples split by cause (the top 1 %).
pub const FAST_TAIL_QUANTILE: f64 = 0.99;
/// Window for peak forces, pitch and hip figures at a speed, s.
pub const FIGURE_WINDOW_S: f64 = 1.0;
/// Peak forces are also given over this trailing mean, s: a touchdown in Bullet can put a
/// one-step impulse of a few kN into the 1 ms samples, which decides a raw peak.
pub const FORCE_SMOOTHING_S: f64 = 0.01;
/// A leg pair is in stance while its vertical ground force is above this, N.
pub const STANCE_FORCE_N: f64 = 10.0;
/// Contact shorter than this is a touchdown bounce (measured 5-16 ms), not a stance, s. A
/// scheduled stance is 104 ms, but at 3-4 m/s the front feet touch for only 45-52 ms.
pub const MIN_STANCE_S: f64 = 0.03;
/// Gaps in contact up to this long belong to the stance around them, s: at 4 m/s the feet
/// bounce off for 4-10 ms within a stance; a pair's swing lasts 156 ms.
pub const MAX_CONTACT_GAP_S: f64 = 0.015;

/// The time series of a run.
#[derive(Default)]
pub struct Series {
    pub t_cmd: Vec<(f64, f64)>,
    pub speed: Vec<(f64, f64)>,
    pub pitch: Vec<(f64, f64)>,
    pub hip_front: Vec<(f64, f64)>,
    pub hip_rear: Vec<(f64, f64)>,
    pub hip_ref_front: Vec<(f64, f64)>,
    pub hip_ref_rear: Vec<(f64, f64)>,
    /// Beside each `hip_ref_*` sample: the stance phase the plan's template ran on (of the
    /// pair's first leg, FR or RR) and its rate, 1/s.
    pub hip_ref_phase_front: Vec<(f64, f64)>,
    pub hip_ref_phase_rear: Vec<(f64, f64)>,
    pub grf_front: Vec<(f64, f64)>,
    pub grf_rear: Vec<(f64, f64)>,
    /// Mechanical joint power Σ|τ·dq| from A1_STATE, W.
    pub power: Vec<(f64, f64)>,
    /// Trunk height above the ground below it (from [`Series::motion_source`], as every motion
    /// series here), m.
    pub height: Vec<(f64, f64)>,
    /// The ground's height below the trunk (SIM_TRUTH's terrain; 0 from an estimate), m.
    pub ground: Vec<(f64, f64)>,
    /// The fastest joint's |dq| (A1_STATE), rad/s.
    pub joint_speed: Vec<(f64, f64)>,
    /// Beside each `joint_speed` sample: which joint (A1_STATE order), and whether its leg
    /// was in stance in the plan in force.
    pub fastest_joint: Vec<(usize, bool)>,
    /// Beside each `joint_speed` sample: the time since the fastest joint's foot last
    /// touched down (its contact turning on), s; infinite before its first.
    pub fastest_since_touchdown_s: Vec<f64>,
    /// Beside each `joint_speed` sample: what turned the fastest joint, by cause (in the
    /// order of [`bound_model::JointRateCauses::NAMES`]), each signed along that joint's
    /// velocity, rad/s: from A1_STATE's joint angles and the same tick's motion
    /// ([`crate::joint_speed_causes`]). `None` before two motion samples, or for a straight leg.
    pub fastest_causes: Vec<Option<[f32; 5]>>,
    /// Each stance leg's thigh and calf at each A1_STATE: what the plan's force asked of them
    /// and what their motors gave ([`crate::stance_torque`]).
    pub stance_joints: Vec<crate::stance_torque::StanceSample>,
    /// The fastest joint's |dq| among the legs in swing, and among those in stance, rad/s.
    pub joint_speed_swing: Vec<(f64, f64)>,
    pub joint_speed_stance: Vec<(f64, f64)>,
    /// Every joint sample that drove (τ·dq > 0): (time s, |dq| rad/s, |τ| N m), for the
    /// torque against the motor's curve; dq is the state's before, the speed the torque was
    /// clamped at (a step's impact can turn a joint by several rad/s).
    pub driving: Vec<(f64, f32, f32)>,
    /// Each foot's touchdown (its contact turning on), front and rear pair: (time s,
    /// the foot's horizontal speed over the ground in the step before, m/s).
    pub touchdown_foot_speed: [Vec<(f64, f64)>; 2],
    /// The stride period in force (LEG_PLAN.period_s while bounding), s.
    pub period: Vec<(f64, f64)>,
    /// The first motion sample that counts as fallen ([`crate::Fall::of_pose`]), s.
    pub fell_at_s: Option<f64>,
    /// Where the trunk's and the feet's motion came from: the simulator's truth, or wbc's
    /// estimate (a robot's log) with the ground forces of the motors' torques.
    pub motion_source: MotionSource,
}

impl Series {
    /// When the first forward command came, s (the end of standing); the start of the
    /// log without one.
    pub fn bounding_from_s(&self) -> f64 {
        let start = self.speed.first().map_or(0.0, |p| p.0);
        self.t_cmd.iter().find(|c| c.1 > 0.0).map_or(start, |c| c.0)
    }
}

/// The joints in A1_STATE order (legs FR, FL, RR, RL; hip, thigh, calf).
pub const JOINT_NAMES: [&str; 12] = [
    "FR_hip", "FR_thigh", "FR_calf", "FL_hip", "FL_thigh", "FL_calf", "RR_hip", "RR_thigh", "RR_calf", "RL_hip",
    "RL_thigh", "RL_calf",
];

/// What the fastest joint was doing at its fastest.
#[derive(Debug, Clone, PartialEq)]
pub struct FastestJoint {
    pub joint: &'static str,
    /// "stance" or "swing", by the plan in force.
    pub leg_in: &'static str,
    pub t_s: f64,
    pub speed_radps: f64,
}

fn secs(utime: i64) -> f64 {
    utime as f64 * 1e-6
}

/// Reads the series out of a log, its motion from SIM_TRUTH where the log has it, else
/// from STATE_ESTIMATE (a real robot's log; [`crate::motion`]).
pub fn read_series(log: &Path) -> Result<Series, EvaluationError> {
    read_series_from(log, None)
}

/// [`read_series`] with the motion from the source `choice` names (`None`: the truth where
/// the log has it, else the estimate).
pub fn read_series_from(log: &Path, choice: MotionChoice) -> Result<Series, EvaluationError> {
    let robot = Robot::a1();
    let hips: Vec<Vector3<f64>> = bound_model::Leg::ALL.iter().map(|&l| robot.leg(l).hip_position()).collect();
    let pair_hips = [(hips[0] + hips[1]) / 2.0, (hips[2] + hips[3]) / 2.0];
    let mut s = Series::default();
    let mut stance = [true; 4];
    // The plan in force's ground forces (world frame, N), for the stance joints' torque.
    let mut plan_f_world_n = [[0.0f32; 3]; 4];
    let mut motion = MotionReader::new(&robot);
    let mut tracks = [MotionTrack::new(MotionSource::Truth), MotionTrack::new(MotionSource::Estimate)];
    // The joint speeds of the state before: a state's tau_est acted over the step that led to
    // it, clamped by the motor at the speeds the step started from.
    let mut dq_before: Option<[f32; 12]> = None;
    let path = log.display().to_string();
    let reader = LogReader::open(log).map_err(|cause| EvaluationError::Log { path: path.clone(), cause })?;
    for ev in reader {
        let ev = ev.map_err(|cause| EvaluationError::Log {
            path: path.clone(),
            cause: std::io::Error::other(cause.to_string()),
        })?;
        match ev.channel.as_str() {
            channels::USER_COMMAND => {
                if let Ok(c) = UserCommand::decode(&ev.data) {
                    s.t_cmd.push((secs(c.utime), c.vx_mps.into()));
                }
            }
            channels::A1_STATE => {
                if let Ok(a) = A1State::decode(&ev.data) {
                    let w: f32 = a.tau_est.iter().zip(&a.dq).map(|(t, d)| (t * d).abs()).sum();
                    s.power.push((secs(a.utime), w.into()));
                    let t = secs(a.utime);
                    let (mut joint, mut fastest) = (0, 0.0f32);
                    let (mut in_swing, mut in_stance) = (0.0f32, 0.0f32);
                    for (j, d) in a.dq.iter().map(|d| d.abs()).enumerate() {
                        if d > fastest {
                            (joint, fastest) = (j, d);
                        }
                        let slot = if stance[j / 3] { &mut in_stance } else { &mut in_swing };
                        *slot = slot.max(d);
                    }
                    s.joint_speed.push((t, fastest.into()));
                    s.fastest_joint.push((joint, stance[joint / 3]));
                    for track in &mut tracks {
                        track.joint_sample(t, joint, &a);
                    }
                    if let Some(dq_then) = dq_before {
                        let driving = a.tau_est.iter().zip(&dq_then).filter(|(tau, dq)| *tau * *dq > 0.0);
                        s.driving.extend(driving.map(|(tau, dq)| (t, dq.abs(), tau.abs())));
                    }
                    dq_before = Some(a.dq);
                    for leg in bound_model::Leg::ALL.into_iter().filter(|l| stance[l.index()]) {
                        let f = &plan_f_world_n[leg.index()];
                        s.stance_joints.push(crate::stance_torque::stance_sample(&robot, &a, leg, f, t));
                    }
                    s.joint_speed_swing.push((t, in_swing.into()));
                    s.joint_speed_stance.push((t, in_stance.into()));
                    motion.state(&a);
                }
            }
            channels::SIM_TRUTH | channels::STATE_ESTIMATE => {
                // Only the source that will be read: the one asked for, or without a choice
                // the estimate until the first truth (a log with a truth is read from it).
                let truth_seen = !tracks[MotionSource::Truth as usize].motion.speed.is_empty();
                let wanted = |source: MotionSource| match choice {
                    Some(c) => c == source,
                    None => source == MotionSource::Truth || !truth_seen,
                };
                if MotionSource::of_channel(&ev.channel).is_some_and(wanted) {
                    if let Some((source, m)) = motion.sample(&ev.channel, &ev.data) {
                        tracks[source as usize].motion(&robot, &pair_hips, m);
                    }
                }
            }
            channels::LEG_PLAN => {
                let Ok(p) = LegPlan::decode(&ev.data) else { continue };
                stance = p.stance;
                plan_f_world_n = p.f_world_n;
                let x = secs(p.utime);
                if p.period_s > 0.0 {
                    s.period.push((x, p.period_s.into()));
                }
                if p.stance[0] && p.stance[1] {
                    s.hip_ref_front.push((x, f64::from(p.p_hip_des_world_m[0][2] + p.p_hip_des_world_m[1][2]) / 2.0));
                    s.hip_ref_phase_front.push((p.phase[0].into(), p.phase_rate_hz[0].into()));
                }
                if p.stance[2] && p.stance[3] {
                    s.hip_ref_rear.push((x, f64::from(p.p_hip_des_world_m[2][2] + p.p_hip_des_world_m[3][2]) / 2.0));
                    s.hip_ref_phase_rear.push((p.phase[2].into(), p.phase_rate_hz[2].into()));
                }
            }
            _ => {}
        }
    }
    let [truth, estimate] = tracks;
    let track = match choice {
        Some(MotionSource::Truth) => truth,
        Some(MotionSource::Estimate) => estimate,
        None if !truth.motion.speed.is_empty() => truth,
        None => estimate,
    };
    if track.motion.speed.is_empty() {
        return Err(EvaluationError::NoMotion { path, wanted: choice, unmatched: motion.unmatched_estimates });
    }
    Ok(track.into_series(s))
}

/// Fastest-joint samples kept waiting for their tick's motion.
const PENDING_SPLITS: usize = 32;

/// The series a log's motion gives, from one source: the fields of [`Series`] that come
/// from the trunk's and the feet's motion.
struct MotionTrack {
    source: MotionSource,
    motion: Series,
    last: Option<MotionSample>,
    touched_down_s: [f64; 4],
    /// The last A1_STATEs' fastest joints (the sample's index, the joint, the state), oldest
    /// first, waiting for the same tick's motion to split their speed by cause (over LCM an
    /// estimate can come a few states after its own).
    pending: std::collections::VecDeque<(usize, usize, A1State)>,
}

impl MotionTrack {
    fn new(source: MotionSource) -> MotionTrack {
        MotionTrack {
            source,
            motion: Series::default(),
            last: None,
            touched_down_s: [f64::NEG_INFINITY; 4],
            pending: Default::default(),
        }
    }

    /// A1_STATE `a` at `t` s, its fastest joint `joint`: split once the same tick's motion
    /// (logged after it) gives the trunk's and the foot's velocities.
    fn joint_sample(&mut self, t: f64, joint: usize, a: &A1State) {
        let s = &mut self.motion;
        s.fastest_since_touchdown_s.push(t - self.touched_down_s[joint / 3]);
        s.fastest_causes.push(None);
        if self.pending.len() == PENDING_SPLITS {
            self.pending.pop_front();
        }
        self.pending.push_back((s.fastest_causes.len() - 1, joint, a.clone()));
    }

    fn motion(&mut self, robot: &Robot, pair_hips: &[Vector3<f64>; 2], m: MotionSample) {
        let s = &mut self.motion;
        let x = secs(m.utime);
        let (p, rot) = (m.p_world_m, m.rotation);
        let above_ground_m = p.z - m.ground_z_m;
        if s.fell_at_s.is_none() && crate::Fall::of_pose(above_ground_m, &rot).is_some() {
            s.fell_at_s = Some(x);
        }
        s.speed.push((x, m.v_world_mps.x));
        s.height.push((x, above_ground_m));
        s.ground.push((x, m.ground_z_m));
        s.pitch.push((x, rot.euler_angles().1));
        s.hip_front.push((x, (p + rot * pair_hips[0]).z));
        s.hip_rear.push((x, (p + rot * pair_hips[1]).z));
        s.grf_front.push((x, m.f_foot_world_n[0].z + m.f_foot_world_n[1].z));
        s.grf_rear.push((x, m.f_foot_world_n[2].z + m.f_foot_world_n[3].z));
        if let Some(last) = self.last.as_ref().filter(|l| x > secs(l.utime)) {
            let dt = x - secs(last.utime);
            // This tick's state, and none before it, waits no longer.
            let due = self.pending.iter().position(|p| p.2.tick == m.tick);
            if let Some((i, joint, a)) = due.and_then(|k| self.pending.drain(..=k).next_back()) {
                let leg = joint / 3;
                let motion = LegMotion {
                    r_base: rot.to_rotation_matrix(),
                    v_base_world_mps: m.v_world_mps,
                    omega_world_radps: m.omega_world_radps,
                    v_foot_world_mps: (m.p_foot_world_m[leg] - last.p_foot_world_m[leg]) / dt,
                };
                s.fastest_causes[i] = signed_causes(robot, &a, joint, &motion);
            }
            for leg in (0..4).filter(|&i| m.contact[i] && !last.contact[i]) {
                let moved = m.p_foot_world_m[leg] - last.p_foot_world_m[leg];
                s.touchdown_foot_speed[leg / 2].push((x, moved.xy().norm() / dt));
                self.touched_down_s[leg] = x;
            }
        }
        self.last = Some(m);
    }

    /// `s` with this track's motion.
    fn into_series(self, mut s: Series) -> Series {
        let m = self.motion;
        s.motion_source = self.source;
        (s.speed, s.height, s.pitch, s.hip_front, s.hip_rear) = (m.speed, m.height, m.pitch, m.hip_front, m.hip_rear);
        (s.grf_front, s.grf_rear, s.touchdown_foot_speed) = (m.grf_front, m.grf_rear, m.touchdown_foot_speed);
        (s.fastest_since_touchdown_s, s.fastest_causes, s.fell_at_s) =
            (m.fastest_since_touchdown_s, m.fastest_causes, m.fell_at_s);
        s
    }
}

/// The `q` quantile of `x` (0 for none), nearest rank.
pub fn quantile(mut x: Vec<f64>, q: f64) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    x.sort_by(f64::total_cmp);
    x[((q * x.len() as f64).ceil() as usize).clamp(1, x.len()) - 1]
}

/// The figures of one run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figures {
    pub top_speed_mps: f64,
    /// The 2 s window of the top speed, s (start, end).
    pub top_window_s: (f64, f64),
    pub fell_at_s: Option<f64>,
    pub pitch_amp_rad: f64,
    pub pitch_mean_rad: f64,
    pub hip_rmse_front_m: f64,
    pub hip_rmse_rear_m: f64,
    pub peak_fz_front_n: f64,
    pub peak_fz_rear_n: f64,
    /// The same over the FORCE_SMOOTHING_S trailing mean, N.
    pub peak_fz_front_smoothed_n: f64,
    pub peak_fz_rear_smoothed_n: f64,
    /// The command at the end of the top speed's window, m/s.
    pub top_command_mps: f64,
    /// The fastest joint in the top speed's window, rad/s (the A1's limit: 21).
    pub max_joint_speed_radps: f64,
    /// 99.9th percentile of the fastest joint's |dq| over the window, rad/s.
    pub joint_speed_p999_radps: f64,
    /// The same among the legs in swing, and among those in stance, rad/s.
    pub joint_speed_p999_swing_radps: f64,
    pub joint_speed_p999_stance_radps: f64,
    /// Which joint was fastest in the window, when, and in which phase its leg was.
    pub fastest_joint: Option<FastestJoint>,
    /// Of the window's samples, the share whose fastest joint turned faster than the URDF's
    /// velocity limit, and of those the share in the first [`IMPACT_WINDOW_S`] after that
    /// leg's touchdown (`None` with no sample over the limit).
    pub over_limit_share: f64,
    pub over_limit_at_touchdown_share: Option<f64>,
    /// What turned the fastest joint at the samples over the limit, on average (`None`
    /// with no sample over it).
    pub over_limit_causes: Option<crate::joint_speed_causes::MeanCauses>,
    /// The same split of each speed bin's fastest samples over the whole run ([`SPEED_BIN_MPS`]
    /// bins of the stride-averaged speed, [`FAST_TAIL_QUANTILE`]): (bin centre m/s, split).
    pub fast_tail_causes_by_speed: Vec<(f64, crate::joint_speed_causes::MeanCauses)>,
    /// The front and rear stance thighs over the window: what the plan's forces asked,
    /// what the motors gave and could give at their speed under the run's actuator.
    pub stance_thigh_torque: [Option<crate::stance_torque::StanceTorque>; 2],
    /// The same for the calves (knees).
    pub stance_calf_torque: [Option<crate::stance_torque::StanceTorque>; 2],
    pub cot: f64,
    /// The highest stride-averaged speed, m/s.
    pub reached_mps: f64,
    /// Mean change of forward speed over a front / rear stance in the window, m/s (the paper
    /// explains CoM driving's stall by a robot that speeds up in front stance and slows down
    /// in rear stance).
    pub stance_dv_mps: [Option<f64>; 2],
    /// Forward speed averaged over the stride before each sample, m/s.
    pub stride_speed: Vec<(f64, f64)>,
    /// The template's vertical force on each pair in its planned stance, m (g + z̈_ref) N
    /// ([`template_force_n`]), front and rear, over the whole run.
    pub grf_template_n: [Vec<(f64, f64)>; 2],
    /// RMSE of the pair's measured vertical GRF against it over the window, N, front and rear.
    pub grf_template_rmse_n: [f64; 2],
    /// Mean measured GRF over the mean template force in the window, front and rear.
    pub grf_over_template: [f64; 2],
    /// Mean horizontal speed of a foot over the ground at its touchdowns in the window,
    /// front and rear, m/s (0: the foot meets the ground at rest).
    pub touchdown_foot_speed_mps: [f64; 2],
    /// Time per stride each pair carries load (vertical force above STANCE_FORCE_N) in the
    /// window, front and rear, s (the authors' scheduled stance: 0.104).
    pub stance_loaded_s: [f64; 2],
    /// Contact onsets per foot per stride in the window, front and rear: 1 when each foot
    /// lands once and stays down through its stance; each bounce or contact chatter adds one.
    pub touchdowns_per_stride: [f64; 2],
    /// Where the motion behind the figures came from (the series').
    pub motion_source: MotionSource,
}

/// Plan samples of a stance more than this apart are not differentiated across, s.
const TEMPLATE_GAP_S: f64 = 0.005;
/// A plan step whose stance phase moved by more than this beyond its rate's advance (a
/// late or early touchdown re-timing the template) is not differentiated across.
const TEMPLATE_PHASE_SLIP: f64 = 0.02;

/// The vertical force the hip template asks of a pair that carries the body alone,
/// m (g + z̈_ref), N, at each interior sample of `hip_ref` (time s, height m; `phase`
/// beside it: the template's stance phase and its rate, 1/s) whose neighbours are within
/// [`TEMPLATE_GAP_S`] and on the template's own clock: z̈ by the second difference on
/// uneven steps. A constant height (LIP, CoM driving) asks m g; SLIP's dip asks more at
/// mid-stance. SLIP's height moves with the *measured* speed (eq 3's v), whose jumps at a
/// touchdown make one-sample spikes of z̈: each force is the median of the five samples
/// around it (10 ms at 500 Hz), where all five lie within one stance.
pub fn template_force_n(
    hip_ref: &[(f64, f64)],
    phase: &[(f64, f64)],
    mass_kg: f64,
    gravity_mps2: f64,
) -> Vec<(f64, f64)> {
    let smooth = |k: usize, h: f64| {
        let ((p0, rate), (p1, _)) = (phase[k], phase[k + 1]);
        rate > 0.0 && (p1 - p0 - rate * h).abs() <= TEMPLATE_PHASE_SLIP
    };
    (1..hip_ref.len().min(phase.len()).saturating_sub(1))
        .filter_map(|k| {
            let ((t0, z0), (t1, z1), (t2, z2)) = (hip_ref[k - 1], hip_ref[k], hip_ref[k + 1]);
            let (h0, h1) = (t1 - t0, t2 - t1);
            let near = h0 > 0.0 && h1 > 0.0 && h0 <= TEMPLATE_GAP_S && h1 <= TEMPLATE_GAP_S;
            if !(near && smooth(k - 1, h0) && smooth(k, h1)) {
                return None;
            }
            let zdd = 2.0 * (h0 * z2 - (h0 + h1) * z1 + h1 * z0) / (h0 * h1 * (h0 + h1));
            Some((t1, mass_kg * (gravity_mps2 + zdd)))
        })
        .collect::<Vec<_>>()
        .windows(TEMPLATE_MEDIAN)
        .filter(|w| w[TEMPLATE_MEDIAN - 1].0 - w[0].0 <= TEMPLATE_GAP_S * (TEMPLATE_MEDIAN - 1) as f64)
        .map(|w| {
            let mut f: Vec<f64> = w.iter().map(|p| p.1).collect();
            f.sort_by(f64::total_cmp);
            (w[TEMPLATE_MEDIAN / 2].0, f[TEMPLATE_MEDIAN / 2])
        })
        .collect()
}

/// Samples in the median of [`template_force_n`].
const TEMPLATE_MEDIAN: usize = 5;

/// `y` averaged over the `window_s` before each sample (samples in time order).
pub fn trailing_mean(series: &[(f64, f64)], window_s: f64) -> Vec<(f64, f64)> {
    trailing_mean_by(series, |_| window_s)
}

/// `y` averaged over the `window_at(t)` s before each sample `t` (samples in time order): a
/// window that changes along the run, such as the stride period in force.
pub fn trailing_mean_by(series: &[(f64, f64)], window_at: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let (mut sum, mut start) = (0.0, 0);
    let mut out = Vec::with_capacity(series.len());
    for (i, &(t, y)) in series.iter().enumerate() {
        sum += y;
        let from = t - window_at(t);
        // A window that grew takes back the samples it now covers.
        while start > 0 && series[start - 1].0 >= from {
            start -= 1;
            sum += series[start].1;
        }
        while series[start].0 < from {
            sum -= series[start].1;
            start += 1;
        }
        out.push((t, sum / (i + 1 - start) as f64));
    }
    out
}

/// The stride-averaged forward speed: each sample's mean over the stride period in force
/// (`s.period`, from the plans), or over `period_s` where the log has none (before it
/// bounds, or a log older than LEG_PLAN.period_s).
pub fn stride_speed(s: &Series, period_s: f64) -> Vec<(f64, f64)> {
    trailing_mean_by(&s.speed, |t| stride_period_s(s, t, period_s))
}

/// The stride period in force at `t`, s: the plans' (a float on the wire, so one that rounds
/// to `period_s` is `period_s`), else `period_s`.
fn stride_period_s(s: &Series, t: f64, period_s: f64) -> f64 {
    match at(&s.period, t) {
        Some(p) if p > 0.0 && (p - period_s).abs() > f64::from(f32::EPSILON) * period_s => p,
        _ => period_s,
    }
}

/// The value of a step-wise series at `t` (the last sample at or before it).
pub fn at(series: &[(f64, f64)], t: f64) -> Option<f64> {
    let i = series.partition_point(|p| p.0 <= t);
    (i > 0).then(|| series[i - 1].1)
}

/// The `q` quantile of `series` binned by the speed in force at each sample (`speed`, in
/// time order), bins `bin_mps` wide from `from_s` on: `(bin centre, quantile)` for each bin
/// with at least `min_samples`, in speed order.
pub fn quantile_by_speed(
    series: &[(f64, f64)],
    speed: &[(f64, f64)],
    from_s: f64,
    bin_mps: f64,
    q: f64,
    min_samples: usize,
) -> Vec<(f64, f64)> {
    by_speed(series.iter().copied(), speed, from_s, bin_mps)
        .into_iter()
        .filter(|(_, ys)| ys.len() >= min_samples)
        .map(|(v, ys)| (v, quantile(ys, q)))
        .collect()
}

/// `samples` (time s, value) from `from_s` on, binned by the speed in force at each (`speed`,
/// in time order; samples at negative or no speed left out), bins `bin_mps` wide:
/// `(bin centre, values)` in speed order.
pub fn by_speed<T>(
    samples: impl Iterator<Item = (f64, T)>,
    speed: &[(f64, f64)],
    from_s: f64,
    bin_mps: f64,
) -> Vec<(f64, Vec<T>)> {
    let mut bins: std::collections::BTreeMap<i64, Vec<T>> = Default::default();
    for (t, y) in samples.filter(|p| p.0 >= from_s) {
        if let Some(v) = at(speed, t).filter(|v| *v >= 0.0) {
            bins.entry((v / bin_mps).floor() as i64).or_default().push(y);
        }
    }
    bins.into_iter().map(|(k, ys)| ((k as f64 + 0.5) * bin_mps, ys)).collect()
}

pub fn in_window(series: &[(f64, f64)], w: (f64, f64)) -> impl Iterator<Item = f64> + '_ {
    in_window_pairs(series, w).map(|p| p.1)
}

/// The samples of `series` within `w` (inclusive), with their times.
pub fn in_window_pairs(series: &[(f64, f64)], w: (f64, f64)) -> impl Iterator<Item = (f64, f64)> + '_ {
    series.iter().copied().filter(move |p| p.0 >= w.0 && p.0 <= w.1)
}

pub fn mean(it: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = it.fold((0.0, 0usize), |(s, n), y| (s + y, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

/// The highest speed held within the tolerance of the command for the whole
/// of a `TRACKED_FOR_S` window: the window's mean stride-averaged speed, and
/// the window. `speed` is stride-averaged; `command` step-wise.
pub fn top_tracked(speed: &[(f64, f64)], command: &[(f64, f64)]) -> (f64, (f64, f64)) {
    let mut best = (0.0, (0.0, 0.0));
    let mut run_start: Option<usize> = None;
    for (i, &(t, v)) in speed.iter().enumerate() {
        let c = at(command, t).unwrap_or(0.0);
        let ok = c >= MIN_TRACKED_MPS && (v - c).abs() <= TRACKING_TOLERANCE * c;
        if !ok {
            run_start = None;
            continue;
        }
        let start = *run_start.get_or_insert(i);
        // The window ending here, if the tracking run is long enough.
        if t - speed[start].0 >= TRACKED_FOR_S {
            let w = (t - TRACKED_FOR_S, t);
            let m = mean(in_window(speed, w));
            if m > best.0 {
                best = (m, w);
            }
        }
    }
    best
}

/// The first moments of a stance in which a foot that lands moving is stopped by the
/// ground, s: at 4 m/s 79 % of the joint samples over 21 rad/s came within them (README).
pub const IMPACT_WINDOW_S: f64 = 0.02;

/// Of the samples in `w`, the share whose fastest joint is over `limit_radps`, and of
/// those the share within [`IMPACT_WINDOW_S`] after that joint's foot touched down.
pub fn over_limit(s: &Series, w: (f64, f64), limit_radps: f64) -> (f64, Option<f64>) {
    let (mut n, mut over, mut at_touchdown) = (0usize, 0usize, 0usize);
    let since = s.fastest_since_touchdown_s.iter().copied().chain(std::iter::repeat(f64::INFINITY));
    for (&(t, speed), since_s) in s.joint_speed.iter().zip(since) {
        if t < w.0 || t > w.1 {
            continue;
        }
        n += 1;
        if speed > limit_radps {
            over += 1;
            at_touchdown += usize::from(since_s < IMPACT_WINDOW_S);
        }
    }
    let share = if n > 0 { over as f64 / n as f64 } else { 0.0 };
    (share, (over > 0).then(|| at_touchdown as f64 / over as f64))
}

/// The fastest joint sample in `w`.
fn fastest_joint(s: &Series, w: (f64, f64)) -> Option<FastestJoint> {
    let (i, &(t, speed)) = s
        .joint_speed
        .iter()
        .enumerate()
        .filter(|(_, p)| p.0 >= w.0 && p.0 <= w.1)
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    let (joint, stance) = *s.fastest_joint.get(i)?;
    Some(FastestJoint {
        joint: JOINT_NAMES[joint],
        leg_in: if stance { "stance" } else { "swing" },
        t_s: t,
        speed_radps: speed,
    })
}

/// What [`figures`] needs of the run's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureSettings {
    /// The gait's stride period, s (`[planner] period_s`): speeds are averaged over it.
    pub period_s: f64,
    /// Gravity, m/s² (`[planner] gravity_mps2`), for the cost of transport.
    pub gravity_mps2: f64,
    /// The joints' torque-speed curve (`[sim] actuator`).
    pub actuator: bound_model::motor::ActuatorModel,
}

impl FigureSettings {
    /// The settings of the merged configuration `cfg`.
    pub fn from_config(cfg: &bound_config::Config) -> Result<FigureSettings, bound_config::ConfigError> {
        let planner = bound_planner::PlannerConfig::from_config(cfg)?;
        let actuator = bound_sim::SimConfig::from_config(cfg)?.actuator;
        Ok(FigureSettings { period_s: planner.period_s, gravity_mps2: planner.gravity_mps2, actuator })
    }
}

/// The figures of a run from its series.
pub fn figures(s: &Series, fell_at: Option<f64>, stand_s: f64, settings: &FigureSettings) -> Figures {
    let FigureSettings { period_s, gravity_mps2, actuator } = *settings;
    let speed = stride_speed(s, period_s);
    let (top, window) = top_tracked(&speed, &s.t_cmd);
    // Without a tracked window, the figures are taken over the last strides before the end.
    let end = s.speed.last().map_or(0.0, |p| p.0);
    let w = if top > 0.0 { window } else { ((end - TRACKED_FOR_S).max(stand_s), end) };
    let last = (w.1 - FIGURE_WINDOW_S, w.1);
    let pitch: Vec<f64> = in_window(&s.pitch, w).collect();
    let (lo, hi) = pitch.iter().fold((f64::MAX, f64::MIN), |(a, b), &p| (a.min(p), b.max(p)));
    let rmse = |actual: &[(f64, f64)], reference: &[(f64, f64)]| {
        let e = in_window_pairs(reference, w).filter_map(|(t, r)| at(actual, t).map(|a| (a - r).powi(2)));
        mean(e).sqrt()
    };
    let robot = Robot::a1();
    let mass_kg = robot.total_mass_kg();
    let v = mean(in_window(&s.speed, w));
    let grf_template_n = [(&s.hip_ref_front, &s.hip_ref_phase_front), (&s.hip_ref_rear, &s.hip_ref_phase_rear)]
        .map(|(r, ph)| template_force_n(r, ph, mass_kg, gravity_mps2));
    let measured = [&s.grf_front, &s.grf_rear];
    // (measured, template) at each template sample in the window, front and rear.
    let against: [Vec<(f64, f64)>; 2] = [0, 1].map(|k| {
        in_window_pairs(&grf_template_n[k], w).filter_map(|(t, f)| at(measured[k], t).map(|m| (m, f))).collect()
    });
    let grf_template_rmse_n = against.each_ref().map(|p| mean(p.iter().map(|(m, f)| (m - f).powi(2))).sqrt());
    let grf_over_template = against.each_ref().map(|p| mean(p.iter().map(|q| q.0)) / mean(p.iter().map(|q| q.1)));
    let touchdown_foot_speed_mps = s.touchdown_foot_speed.each_ref().map(|td| mean(in_window(td, w)));
    // Per stride: at the mean period the plans ran in the window.
    let periods: Vec<f64> = in_window_pairs(&s.period, w).map(|(t, _)| stride_period_s(s, t, period_s)).collect();
    let stride_s = if periods.iter().all(|p| *p == period_s) { period_s } else { mean(periods.iter().copied()) };
    let stance_loaded_s = measured.map(|fz| loaded_s(fz, w) * stride_s / (w.1 - w.0).max(stride_s));
    let touchdowns_per_stride = s.touchdown_foot_speed.each_ref().map(|td| touchdowns_per_stride(td, w, stride_s));
    let limit_radps = robot.velocity_limit_radps();
    let (over_limit_share, over_limit_at_touchdown_share) = over_limit(s, w, limit_radps);
    Figures {
        top_speed_mps: top,
        top_window_s: w,
        fell_at_s: fell_at,
        pitch_amp_rad: (hi - lo) / 2.0,
        pitch_mean_rad: mean(pitch.iter().copied()),
        hip_rmse_front_m: rmse(&s.hip_front, &s.hip_ref_front),
        hip_rmse_rear_m: rmse(&s.hip_rear, &s.hip_ref_rear),
        peak_fz_front_n: in_window(&s.grf_front, last).fold(0.0, f64::max),
        peak_fz_rear_n: in_window(&s.grf_rear, last).fold(0.0, f64::max),
        peak_fz_front_smoothed_n: in_window(&trailing_mean(&s.grf_front, FORCE_SMOOTHING_S), last).fold(0.0, f64::max),
        peak_fz_rear_smoothed_n: in_window(&trailing_mean(&s.grf_rear, FORCE_SMOOTHING_S), last).fold(0.0, f64::max),
        top_command_mps: if top > 0.0 { at(&s.t_cmd, w.1).unwrap_or(0.0) } else { 0.0 },
        max_joint_speed_radps: in_window(&s.joint_speed, w).fold(0.0, f64::max),
        joint_speed_p999_radps: quantile(in_window(&s.joint_speed, w).collect(), 0.999),
        joint_speed_p999_swing_radps: quantile(in_window(&s.joint_speed_swing, w).collect(), 0.999),
        joint_speed_p999_stance_radps: quantile(in_window(&s.joint_speed_stance, w).collect(), 0.999),
        fastest_joint: fastest_joint(s, w),
        over_limit_share,
        over_limit_at_touchdown_share,
        over_limit_causes: crate::joint_speed_causes::over_limit_causes(s, w, limit_radps),
        // Not defined for a robot that is not moving forward.
        cot: if v >= MIN_TRACKED_MPS { mean(in_window(&s.power, w)) / (mass_kg * gravity_mps2 * v) } else { f64::NAN },
        reached_mps: speed.iter().map(|p| p.1).fold(0.0, f64::max),
        stance_dv_mps: stance_dv(s, w),
        fast_tail_causes_by_speed: crate::joint_speed_causes::fast_tail_causes_by_speed(
            s,
            &speed,
            0.0,
            SPEED_BIN_MPS,
            FAST_TAIL_QUANTILE,
            MIN_BIN_SAMPLES,
        ),
        stance_thigh_torque: [false, true]
            .map(|rear| crate::stance_torque::stance_torque(s, w, rear, crate::stance_torque::THIGH, actuator, &robot)),
        stance_calf_torque: [false, true]
            .map(|rear| crate::stance_torque::stance_torque(s, w, rear, crate::stance_torque::CALF, actuator, &robot)),
        stride_speed: speed,
        grf_template_n,
        grf_template_rmse_n,
        grf_over_template,
        touchdown_foot_speed_mps,
        stance_loaded_s,
        touchdowns_per_stride,
        motion_source: s.motion_source,
    }
}

/// Feet in a pair.
const FEET_PER_PAIR: f64 = 2.0;

/// Contact onsets of a pair's feet (`touchdowns`: time s, any value) within `w`, per foot and
/// per stride of `stride_s` (0 for a window shorter than a stride).
pub fn touchdowns_per_stride(touchdowns: &[(f64, f64)], w: (f64, f64), stride_s: f64) -> f64 {
    let strides = (w.1 - w.0) / stride_s;
    if !(strides >= 1.0) {
        return 0.0;
    }
    in_window(touchdowns, w).count() as f64 / (FEET_PER_PAIR * strides)
}

/// How long the vertical force in `fz` (time s, N) is above STANCE_FORCE_N within `w`, s:
/// each sample counts until the next.
pub fn loaded_s(fz: &[(f64, f64)], w: (f64, f64)) -> f64 {
    fz.windows(2).filter(|p| p[0].0 >= w.0 && p[1].0 <= w.1 && p[0].1 > STANCE_FORCE_N).map(|p| p[1].0 - p[0].0).sum()
}

/// Forward speed gained over each stance of a pair that starts in `w`, s: (start, gain), in
/// time order. A stance is vertical force above STANCE_FORCE_N for MIN_STANCE_S or more,
/// counting gaps of up to MAX_CONTACT_GAP_S as contact.
pub fn stance_speed_gains(speed: &[(f64, f64)], fz: &[(f64, f64)], w: (f64, f64)) -> Vec<(f64, f64)> {
    let mut gains = Vec::new();
    let mut push = |t0: f64, t1: f64| {
        if t1 - t0 >= MIN_STANCE_S && t0 >= w.0 && t0 <= w.1 {
            if let (Some(v0), Some(v1)) = (at(speed, t0), at(speed, t1)) {
                gains.push((t0, v1 - v0));
            }
        }
    };
    // (first, last) sample in contact of the stance being read.
    let mut stance: Option<(f64, f64)> = None;
    for &(t, f) in fz {
        let on = f > STANCE_FORCE_N;
        stance = match stance {
            Some((t0, t_last)) if !on && t - t_last > MAX_CONTACT_GAP_S => {
                push(t0, t_last);
                None
            }
            Some((t0, _)) if on => Some((t0, t)),
            None if on => Some((t, t)),
            other => other,
        };
    }
    if let Some((t0, t_last)) = stance {
        push(t0, t_last);
    }
    gains
}

/// Mean forward speed gained over a front and over a rear stance starting in `w`, m/s.
pub fn stance_dv(s: &Series, w: (f64, f64)) -> [Option<f64>; 2] {
    [&s.grf_front, &s.grf_rear].map(|fz| {
        let g = stance_speed_gains(&s.speed, fz, w);
        (!g.is_empty()).then(|| mean(g.iter().map(|p| p.1)))
    })
}

/// The window of `FIGURE_WINDOW_S` around the first time the stride-averaged speed reaches `v`.
pub fn window_at_speed(s: &Series, f: &Figures, v: f64) -> Option<(f64, f64)> {
    let t = f.stride_speed.iter().find(|p| p.1 >= v && at(&s.t_cmd, p.0).is_some_and(|c| c >= MIN_TRACKED_MPS))?.0;
    Some((t - FIGURE_WINDOW_S / 2.0, t + FIGURE_WINDOW_S / 2.0))
}

/// The highest vertical force of either leg pair in the window `w`: raw, and over the
/// FORCE_SMOOTHING_S trailing mean.
pub fn peak_in(s: &Series, w: (f64, f64)) -> (f64, f64) {
    let raw = in_window(&s.grf_front, w).chain(in_window(&s.grf_rear, w)).fold(0.0, f64::max);
    let (front, rear) = (trailing_mean(&s.grf_front, FORCE_SMOOTHING_S), trailing_mean(&s.grf_rear, FORCE_SMOOTHING_S));
    let smoothed = in_window(&front, w).chain(in_window(&rear, w)).fold(0.0, f64::max);
    (raw, smoothed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_binned_by_the_speed_in_force() {
        // 1 kHz samples: the speed is 0.6 m/s for 1 s, then 1.2 m/s; the value is 10 then 20.
        let speed: Vec<(f64, f64)> = (0..2000).map(|i| (i as f64 * 1e-3, if i < 1000 { 0.6 } else { 1.2 })).collect();
        let y: Vec<(f64, f64)> = speed.iter().map(|&(t, v)| (t, if v < 1.0 { 10.0 } else { 20.0 })).collect();
        let by = quantile_by_speed(&y, &speed, 0.0, 0.5, 0.999, 100);
        assert_eq!(by, vec![(0.75, 10.0), (1.25, 20.0)]);
        assert!(quantile_by_speed(&y, &speed, 0.0, 0.5, 0.999, 5000).is_empty(), "too few samples: no bin");
    }

    #[test]
    fn top_tracked_speed_is_the_best_2_s_window_within_10_percent() {
        // Command ramps 0 -> 4 m/s at 0.25 m/s² from t = 0; the robot follows to 3 m/s, then stalls at 3.
        let command: Vec<(f64, f64)> =
            (0..2000).map(|k| (k as f64 * 0.01, (k as f64 * 0.01 * 0.25).min(4.0))).collect();
        let speed: Vec<(f64, f64)> = command.iter().map(|&(t, c)| (t, c.min(3.0))).collect();
        let (top, w) = top_tracked(&speed, &command);
        // Tracking ends when 3.0 is 10 % below the command (3.33 m/s at t = 13.3 s).
        assert!((w.1 - 13.33).abs() < 0.02, "{w:?}");
        assert!(top > 2.7 && top <= 3.0, "{top}");
        // A robot that never gets within 10 %: no tracked speed.
        let slow: Vec<(f64, f64)> = command.iter().map(|&(t, c)| (t, 0.5 * c)).collect();
        assert_eq!(top_tracked(&slow, &command).0, 0.0);
    }

    #[test]
    fn stance_speed_gains_count_each_stance_once_and_skip_bounces() {
        // 1 ms samples over 1 s: stances of 0.1 s at 0.1, 0.4 and 0.7 s, the last with its feet
        // off for 8 ms in the middle, and a 20 ms bounce at 0.9 s; the robot gains 0.5 m/s per
        // second while in stance and loses 0.2 m/s per second while not.
        let ms = |k: i32| f64::from(k) * 1e-3;
        let in_stance = |t: f64| {
            ([0.1, 0.4, 0.7].iter().any(|s| t >= *s && t < s + 0.1) && !(0.75..0.758).contains(&t))
                || (0.9..0.92).contains(&t)
        };
        let fz: Vec<(f64, f64)> = (0..1000).map(|k| (ms(k), if in_stance(ms(k)) { 200.0 } else { 0.0 })).collect();
        let mut v = 1.0;
        let speed: Vec<(f64, f64)> = (0..1000)
            .map(|k| {
                v += if in_stance(ms(k)) { 0.5e-3 } else { -0.2e-3 };
                (ms(k), v)
            })
            .collect();
        let g = stance_speed_gains(&speed, &fz, (0.0, 1.0));
        assert_eq!(g.len(), 3, "{g:?}");
        for ((t0, dv), expected) in g.iter().zip([0.05, 0.05, 0.05 - 8.0 * 0.7e-3]) {
            assert!((dv - expected).abs() < 1e-3, "stance at {t0}: {dv}, expected {expected}");
        }
        // Only stances that start in the window count.
        assert_eq!(stance_speed_gains(&speed, &fz, (0.3, 0.6)).len(), 1);
    }

    #[test]
    fn bounding_starts_at_the_first_forward_command() {
        let mut s = Series { speed: vec![(0.0, 0.0), (5.0, 1.0)], ..Default::default() };
        assert_eq!(s.bounding_from_s(), 0.0, "no command: the log's start");
        s.t_cmd = vec![(0.5, 0.0), (2.0, 0.3), (3.0, 1.0)];
        assert_eq!(s.bounding_from_s(), 2.0);
    }

    #[test]
    fn over_limit_counts_the_window_and_the_impacts() {
        // 10 samples in the window: 4 over 21 rad/s, 3 of them within 20 ms of a touchdown;
        // one over, before the window, does not count.
        let speeds = [5.0, 22.0, 25.0, 10.0, 21.5, 3.0, 30.0, 4.0, 2.0, 1.0];
        let since = [0.5, 0.001, 0.019, 0.3, 0.05, 0.2, 0.0, 0.1, f64::INFINITY, 0.4];
        let mut s = Series::default();
        s.joint_speed.push((0.5, 40.0));
        s.fastest_since_touchdown_s.push(0.0);
        for (k, (v, d)) in speeds.iter().zip(since).enumerate() {
            s.joint_speed.push((1.0 + 0.1 * k as f64, *v));
            s.fastest_since_touchdown_s.push(d);
        }
        let (share, at_touchdown) = over_limit(&s, (1.0, 2.0), 21.0);
        assert!((share - 0.4).abs() < 1e-12, "{share}");
        assert!((at_touchdown.unwrap() - 0.75).abs() < 1e-12, "{at_touchdown:?}");
        // Nothing over the limit: no share at touchdown to speak of.
        assert_eq!(over_limit(&s, (1.0, 2.0), 100.0), (0.0, None));
    }

    #[test]
    fn loaded_time_counts_the_samples_above_the_stance_force() {
        // 1 ms samples over 1 s, strides of 0.26 s: 60 N for the first 0.1 s of each, then
        // 5 N (below STANCE_FORCE_N) or nothing.
        let fz: Vec<(f64, f64)> =
            (0..=1000).map(|k| k as f64 * 1e-3).map(|t| (t, if t % 0.26 < 0.1 { 60.0 } else { 5.0 })).collect();
        let loaded = loaded_s(&fz, (0.0, 0.78));
        assert!((loaded - 0.3).abs() < 4e-3, "three strides of 0.1 s: {loaded}");
        assert_eq!(loaded_s(&fz, (0.5, 0.5)), 0.0);
        assert_eq!(loaded_s(&[], (0.0, 1.0)), 0.0);
    }

    #[test]
    fn touchdowns_are_counted_per_foot_and_stride() {
        // Two feet landing once per 0.26 s stride over 1.04 s (four strides): 1 each.
        let clean: Vec<(f64, f64)> =
            (0..4).flat_map(|k| [(0.26 * k as f64 + 0.01, 0.0), (0.26 * k as f64 + 0.012, 0.0)]).collect();
        assert!((touchdowns_per_stride(&clean, (0.0, 1.04), 0.26) - 1.0).abs() < 1e-12);
        // Each landing followed by two bounces: 3.
        let bouncing: Vec<(f64, f64)> =
            clean.iter().flat_map(|&(t, v)| [(t, v), (t + 0.004, v), (t + 0.008, v)]).collect();
        assert!((touchdowns_per_stride(&bouncing, (0.0, 1.04), 0.26) - 3.0).abs() < 1e-12);
        // Only the window's onsets count; a window under a stride says nothing.
        assert!((touchdowns_per_stride(&clean, (0.0, 0.52), 0.26) - 1.0).abs() < 1e-12);
        assert_eq!(touchdowns_per_stride(&clean, (0.0, 0.1), 0.26), 0.0);
        assert_eq!(touchdowns_per_stride(&[], (0.0, 1.04), 0.26), 0.0);
    }

    #[test]
    fn trailing_mean_averages_the_window_before_each_sample() {
        let s: Vec<(f64, f64)> = (0..10).map(|k| (k as f64, k as f64)).collect();
        let m = trailing_mean(&s, 2.0);
        assert_eq!(m[0].1, 0.0);
        assert_eq!(m[5].1, 4.0); // mean of 3, 4, 5
    }

    #[test]
    fn a_window_that_changes_along_the_run_averages_what_it_covers_at_each_sample() {
        let s: Vec<(f64, f64)> = (0..10).map(|k| (k as f64, k as f64)).collect();
        // 2 s up to t = 4, then 0 s, then 4 s from t = 7: the window shrinks and grows back.
        let m = trailing_mean_by(&s, |t| {
            if t <= 4.0 {
                2.0
            } else if t < 7.0 {
                0.0
            } else {
                4.0
            }
        });
        assert_eq!(m[4].1, 3.0, "2, 3, 4");
        assert_eq!(m[5].1, 5.0, "the sample alone");
        assert_eq!(m[7].1, 5.0, "3 to 7, taken back");
        assert_eq!(m[9].1, 7.0, "5 to 9");
        // A stride period from the plans sets the speed's average; rounding to the configured
        // period on the wire reads as it.
        let mut series = Series { speed: s.clone(), ..Series::default() };
        series.period = vec![(0.0, f64::from(2.0f32)), (5.0, 4.0)];
        let v = stride_speed(&series, 2.0);
        assert_eq!(v[4].1, 3.0);
        assert_eq!(v[9].1, 7.0);
        assert_eq!(stride_period_s(&series, 4.5, 2.0), 2.0);
        assert_eq!(stride_period_s(&Series::default(), 4.5, 2.0), 2.0, "no plans: the configured period");
    }
}

/// One drawn instant of a run: the trunk's pose and the joint angles, with each
/// foot's ground force and contact (a motion sample with the A1_STATE of its tick).
#[derive(Debug, Clone)]
pub struct GaitFrame {
    pub t_s: f64,
    pub p_world_m: Vector3<f64>,
    pub rotation: UnitQuaternion<f64>,
    /// Joint angles (FR, FL, RR, RL; hip, thigh, calf), rad.
    pub q: [f64; 12],
    pub f_foot_world_n: [Vector3<f64>; 4],
    pub contact: [bool; 4],
}

/// Frames every `every_s` over the last `window_s` of the log's motion from `source`
/// (a series' [`Series::motion_source`], so a run's plots and drawing agree).
pub fn read_gait(
    log: &Path,
    source: MotionSource,
    window_s: f64,
    every_s: f64,
) -> Result<Vec<GaitFrame>, EvaluationError> {
    let path = log.display().to_string();
    let bad = |cause: std::io::Error| EvaluationError::Log { path: path.clone(), cause };
    let robot = Robot::a1();
    let mut reader = MotionReader::new(&robot);
    let mut q_by_tick = std::collections::HashMap::new();
    let mut motion: Vec<MotionSample> = Vec::new();
    for ev in LogReader::open(log).map_err(bad)? {
        let ev = ev.map_err(|e| bad(std::io::Error::other(e.to_string())))?;
        if ev.channel == channels::A1_STATE {
            if let Ok(s) = A1State::decode(&ev.data) {
                q_by_tick.insert(s.tick, s.q);
                reader.state(&s);
            }
        } else if MotionSource::of_channel(&ev.channel) == Some(source) {
            if let Some((_, m)) = reader.sample(&ev.channel, &ev.data) {
                motion.push(m);
            }
        }
    }
    let no_motion = || EvaluationError::NoMotion {
        path: path.clone(),
        wanted: Some(source),
        unmatched: reader.unmatched_estimates,
    };
    let end = motion.last().ok_or_else(no_motion)?.utime;
    let mut frames: Vec<GaitFrame> = Vec::new();
    for m in motion.iter().filter(|m| secs(end - m.utime) <= window_s) {
        let (Some(q), true) =
            (q_by_tick.get(&m.tick), frames.last().is_none_or(|f| secs(m.utime) - f.t_s >= every_s - 1e-9))
        else {
            continue;
        };
        frames.push(GaitFrame {
            t_s: secs(m.utime),
            p_world_m: m.p_world_m,
            rotation: m.rotation,
            q: q.map(f64::from),
            f_foot_world_n: m.f_foot_world_n,
            contact: m.contact,
        });
    }
    Ok(frames)
}

#[cfg(test)]
mod template_force_tests {
    use super::*;

    /// (time s, value) samples.
    type Samples = Vec<(f64, f64)>;

    /// Eq 3's dip over a 0.104 s stance sampled at 500 Hz: z = z0 - a sin(pi t / T).
    fn slip_stance(t0: f64, a: f64) -> (Samples, Samples) {
        let (stance_s, dt) = (0.104, 0.002);
        let n = (stance_s / dt) as usize;
        let z =
            (0..n).map(|k| (t0 + k as f64 * dt, 0.27 - a * (std::f64::consts::PI * k as f64 * dt / stance_s).sin()));
        let phase = (0..n).map(|k| (k as f64 * dt / stance_s, 1.0 / stance_s));
        (z.collect(), phase.collect())
    }

    #[test]
    fn the_template_force_is_m_g_plus_the_dips_acceleration() {
        let (m, g, a) = (12.0, 9.81, 0.0175);
        let (z, phase) = slip_stance(1.0, a);
        let f = template_force_n(&z, &phase, m, g);
        assert!(f.len() > 40, "{} samples", f.len());
        let w = std::f64::consts::PI / 0.104;
        for &(t, force) in &f {
            let want = m * (g + a * w * w * (w * (t - 1.0)).sin());
            assert!((force - want).abs() < 0.01 * m * g, "t {t}: {force} against {want}");
        }
        // A constant height asks the weight.
        let flat: Vec<(f64, f64)> = z.iter().map(|&(t, _)| (t, 0.28)).collect();
        assert!(template_force_n(&flat, &phase, m, g).iter().all(|&(_, f)| (f - m * g).abs() < 1e-9));
    }

    #[test]
    fn spikes_gaps_and_re_timed_stances_are_left_out() {
        let (m, g) = (12.0, 9.81);
        let (mut z, mut phase) = slip_stance(1.0, 0.0175);
        let clean = template_force_n(&z, &phase, m, g);
        // A 3 mm jump in one sample (the measured speed's term at a touchdown): the median
        // keeps the force on the curve.
        z[20].1 += 0.003;
        let spiked = template_force_n(&z, &phase, m, g);
        let worst = spiked.iter().zip(&clean).map(|(a, b)| (a.1 - b.1).abs()).fold(0.0, f64::max);
        // (Unfiltered, the jump would make spikes of m 0.003 / 0.002² = 9 kN.)
        assert!(worst < 0.1 * m * g, "a one-sample spike moved the force by {worst} N");
        // Two stances with a flight between: nothing across the gap.
        let (z2, phase2) = slip_stance(1.2, 0.0175);
        let (both_z, both_p) = ([z.clone(), z2].concat(), [phase.clone(), phase2].concat());
        let both = template_force_n(&both_z, &both_p, m, g);
        assert!(both.iter().all(|&(t, _)| !(1.104..1.2).contains(&t)), "no sample in the flight");
        // A late touchdown re-timing the template mid-way: the jump is not differentiated.
        for p in phase.iter_mut().skip(30) {
            p.0 += 0.25;
        }
        let retimed = template_force_n(&z, &phase, m, g);
        assert!(retimed.len() < clean.len(), "{} of {}", retimed.len(), clean.len());
    }
}
