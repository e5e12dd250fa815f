//! Swings the joints can follow: the planner picks each swing's speed profile
//! ([`crate::swing::progress`]'s ramp) so that no joint is asked to turn faster
//! than the URDF's velocity limit (the A1's 21 rad/s), as far as a profile can.
//!
//! At lift-off the foot is at rest on the ground and the hip moves on at the
//! trunk's speed; the foot has to cross the stride relative to the hip within
//! the swing and land at rest again. The authors' cycloid does that with a
//! peak foot speed of twice the mean, which at 4 m/s turns the thigh and calf
//! at over 30 rad/s (issue 15). A shorter ramp holds the mean speed longer and
//! lowers the peak. The prediction here is kinematic: the joint rates
//! `J⁻¹ (v_foot − v_hip)` (body frame, the trunk's rotation left out) at a few
//! instants of the planned curve, in the pose the inverse kinematics gives.

use crate::swing::swing_curve;
use bound_model::{Leg, Robot};
use nalgebra::{Rotation3, Vector3};

/// Ramps tried, smoothest first (0.5 is the cycloid).
pub const RAMPS: [f64; 5] = [0.5, 0.4, 0.3, 0.2, 0.1];
/// Swing phases at which the joint rates are predicted (the profile's fastest stretch
/// lies between its ramps; the lift is fastest at a quarter and three quarters).
const SAMPLES: [f64; 7] = [0.1, 0.2, 0.3, 0.5, 0.7, 0.8, 0.9];

/// One planned swing, world frame.
#[derive(Debug, Clone, Copy)]
pub struct Swing<'a> {
    pub robot: &'a Robot,
    pub leg: Leg,
    /// Trunk position and orientation, and the hip's velocity, at lift-off.
    pub p_base_m: Vector3<f64>,
    pub r_base: Rotation3<f64>,
    pub v_hip_mps: Vector3<f64>,
    pub start_m: Vector3<f64>,
    pub end_m: Vector3<f64>,
    pub height_m: f64,
    pub duration_s: f64,
}

impl Swing<'_> {
    /// The fastest joint rate the swing asks for with `ramp`, rad/s (predicted).
    pub fn peak_joint_speed(&self, ramp: f64) -> f64 {
        let rt = self.r_base.transpose();
        SAMPLES
            .iter()
            .filter_map(|&s| {
                let (p, dp) = swing_curve(&self.start_m, &self.end_m, self.height_m, ramp, s);
                // The hip (and trunk) carried on at its lift-off velocity.
                let base = self.p_base_m + self.v_hip_mps * (s * self.duration_s);
                let foot_body = rt * (p - base);
                let v_rel_body = rt * (dp / self.duration_s - self.v_hip_mps);
                let q = self.robot.inverse_kinematics(self.leg, &foot_body).ok()?;
                // A singular (stretched) pose is not predicted from.
                let j = self.robot.foot_jacobian(self.leg, q);
                let dq = bound_model::foot_jacobian_inverse(&j)? * v_rel_body;
                Some(dq.amax())
            })
            .fold(0.0, f64::max)
    }

    /// The smoothest ramp, up to `max_ramp`, whose predicted peak stays within
    /// `limit_radps`; if none does, the one with the lowest peak. With the peak.
    pub fn ramp_within(&self, max_ramp: f64, limit_radps: f64) -> (f64, f64) {
        let mut best = (max_ramp, self.peak_joint_speed(max_ramp));
        if best.1 <= limit_radps {
            return best;
        }
        for ramp in RAMPS.into_iter().filter(|&r| r < max_ramp) {
            let peak = self.peak_joint_speed(ramp);
            if peak <= limit_radps {
                return (ramp, peak);
            }
            if peak < best.1 {
                best = (ramp, peak);
            }
        }
        best
    }
}

/// A steady swing of `leg` at `speed_mps` over a level trunk whose hip stands `hip_height_m`
/// above the ground: lift-off half a stance behind the hip, touchdown at the neutral foothold
/// (half a stance ahead of where the hip will be), the foot at the stand pose's width. What
/// the planner asks of a swing at that speed and height once the bound is steady.
pub struct SteadySwing<'a> {
    pub robot: &'a Robot,
    pub leg: Leg,
    pub speed_mps: f64,
    pub hip_height_m: f64,
    pub swing_s: f64,
    pub stance_s: f64,
    pub swing_height_m: f64,
}

impl SteadySwing<'_> {
    /// The lowest predicted peak joint rate of this swing over the ramps up to `max_ramp`, rad/s.
    pub fn lowest_peak_joint_speed(&self, max_ramp: f64) -> f64 {
        let leg = self.robot.leg(self.leg);
        let hip = leg.hip_position();
        let foot_radius = self.robot.foot_radius_m(self.leg);
        let width = leg.foot_position(bound_model::STAND_Q_RAD).y;
        let under_hip = Vector3::new(hip.x, width, foot_radius);
        let v = self.speed_mps;
        let swing = Swing {
            robot: self.robot,
            leg: self.leg,
            p_base_m: Vector3::new(0.0, 0.0, self.hip_height_m - hip.z),
            r_base: Rotation3::identity(),
            v_hip_mps: Vector3::new(v, 0.0, 0.0),
            start_m: under_hip - Vector3::new(v * self.stance_s / 2.0, 0.0, 0.0),
            end_m: under_hip + Vector3::new(v * (self.swing_s + self.stance_s / 2.0), 0.0, 0.0),
            height_m: self.swing_height_m,
            duration_s: self.swing_s,
        };
        RAMPS
            .into_iter()
            .chain(std::iter::once(max_ramp))
            .filter(|&r| r <= max_ramp)
            .map(|r| swing.peak_joint_speed(r))
            .fold(f64::INFINITY, f64::min)
    }
}

/// Bisection steps for [`largest_fraction_within`]: the fraction to 1/1024.
const FRACTION_BISECTIONS: usize = 10;

/// The largest fraction k in [0, 1] with `peak(k) <= limit`, for a `peak` that grows with k:
/// 1 if the whole passes, 0 if none does (not even k = 0), else found by bisection.
pub fn largest_fraction_within(limit: f64, peak: impl Fn(f64) -> f64) -> f64 {
    if peak(1.0) <= limit {
        return 1.0;
    }
    if peak(0.0) > limit {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..FRACTION_BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if peak(mid) <= limit {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Stance phases at which an ideal stance's joint rates are computed.
const STANCE_SAMPLES: usize = 21;

/// An ideal stance: the trunk level and at a constant hip height, moving at a
/// constant forward speed over a foot that stays put, the foot's travel
/// relative to the hip centred under it. No real stance is slower than its
/// ideal at the same speed, height and sweep (pitching the trunk with the leg
/// slows the thigh joint: `pitch_rate_radps` > 0 turns the trunk nose down,
/// the way a stance leg sweeps back).
#[derive(Debug, Clone, Copy)]
pub struct IdealStance<'a> {
    pub robot: &'a Robot,
    pub leg: Leg,
    pub speed_mps: f64,
    /// The hip's height above the foot's contact point, m.
    pub hip_height_m: f64,
    /// The hip's travel over the foot, m (speed × stance time).
    pub sweep_m: f64,
    pub pitch_rate_radps: f64,
}

impl IdealStance<'_> {
    /// The fastest joint rate over the stance, rad/s; `None` where the legs
    /// cannot reach (past a joint limit, or stretched straight).
    pub fn peak_joint_speed(&self) -> Option<f64> {
        let leg = self.robot.leg(self.leg);
        let hip = leg.hip_position();
        let nominal = leg.foot_position(bound_model::STAND_Q_RAD);
        let foot_radius = self.robot.foot_radius_m(self.leg);
        let omega_body = Vector3::new(0.0, self.pitch_rate_radps, 0.0);
        let mut peak = 0.0f64;
        for k in 0..STANCE_SAMPLES {
            let s = k as f64 / (STANCE_SAMPLES - 1) as f64;
            // Foot ahead of the hip at touchdown, behind it at lift-off.
            let x = self.sweep_m * (0.5 - s);
            let foot_body = Vector3::new(hip.x + x, nominal.y, hip.z - self.hip_height_m + foot_radius);
            let q = self.robot.inverse_kinematics(self.leg, &foot_body).ok()?;
            // The foot at rest in the world: relative to the body it moves back at the
            // trunk's speed, and against the trunk's turning.
            let v_rel_body = Vector3::new(-self.speed_mps, 0.0, 0.0) - omega_body.cross(&foot_body);
            let j = self.robot.foot_jacobian(self.leg, q);
            let dq = bound_model::foot_jacobian_inverse(&j)? * v_rel_body;
            peak = peak.max(dq.amax());
        }
        Some(peak)
    }
}

/// The slowest ideal stance of `leg` at `speed_mps` over the given hip heights
/// and sweeps: (hip height m, sweep m, peak joint rate rad/s), or `None` if no
/// pair of them can be reached.
pub fn slowest_stance(
    robot: &Robot,
    leg: Leg,
    speed_mps: f64,
    heights_m: &[f64],
    sweeps_m: &[f64],
) -> Option<(f64, f64, f64)> {
    let mut best: Option<(f64, f64, f64)> = None;
    for &hip_height_m in heights_m {
        for &sweep_m in sweeps_m {
            let st = IdealStance { robot, leg, speed_mps, hip_height_m, sweep_m, pitch_rate_radps: 0.0 };
            if let Some(peak) = st.peak_joint_speed() {
                if best.is_none_or(|b| peak < b.2) {
                    best = Some((hip_height_m, sweep_m, peak));
                }
            }
        }
    }
    best
}

/// Hip heights are tried this far apart, m.
pub const STANCE_HEIGHT_STEP_M: f64 = 0.01;

/// The slowest ideal level stance of `leg` at `speed_mps` lasting `stance_s`, over hip
/// heights from `heights_m[0]` to `heights_m[1]` (every [`STANCE_HEIGHT_STEP_M`]):
/// (hip height m, peak joint rate rad/s).
pub fn slowest_level_stance(
    robot: &Robot,
    leg: Leg,
    speed_mps: f64,
    stance_s: f64,
    heights_m: [f64; 2],
) -> Option<(f64, f64)> {
    let n = ((heights_m[1] - heights_m[0]) / STANCE_HEIGHT_STEP_M).round().max(0.0) as usize;
    let heights: Vec<f64> = (0..=n).map(|k| heights_m[0] + STANCE_HEIGHT_STEP_M * k as f64).collect();
    slowest_stance(robot, leg, speed_mps, &heights, &[speed_mps.abs() * stance_s]).map(|(h, _, peak)| (h, peak))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rear swing at `v` m/s over the authors' gait (0.156 s swing, 0.104 s stance).
    fn swing_at(robot: &Robot, v: f64) -> Swing<'_> {
        let leg = Leg::RR;
        let hip = robot.leg(leg).hip_position();
        let p_base = Vector3::new(0.0, 0.0, 0.28);
        let foot_under_hip = Vector3::new(hip.x, hip.y - 0.08, 0.02);
        let (t_sw, t_st) = (0.156, 0.104);
        // Lift-off half a stance behind the hip; touchdown half a stance ahead of where the hip will be.
        let start = foot_under_hip - Vector3::new(v * t_st / 2.0, 0.0, 0.0);
        let end = foot_under_hip + Vector3::new(v * (t_sw + t_st / 2.0), 0.0, 0.0);
        Swing {
            robot,
            leg,
            p_base_m: p_base,
            r_base: Rotation3::identity(),
            v_hip_mps: Vector3::new(v, 0.0, 0.0),
            start_m: start,
            end_m: end,
            height_m: 0.08,
            duration_s: t_sw,
        }
    }

    #[test]
    fn shorter_ramps_turn_the_joints_slower_at_speed() {
        let robot = Robot::a1();
        let s = swing_at(&robot, 4.0);
        let cycloid = s.peak_joint_speed(0.5);
        let short = s.peak_joint_speed(0.2);
        eprintln!("4 m/s rear swing: cycloid {cycloid:.1} rad/s, ramp 0.2 {short:.1} rad/s");
        assert!(cycloid > 21.0, "the cycloid at 4 m/s is past the A1's limit: {cycloid:.1} rad/s");
        assert!(short < 0.8 * cycloid, "ramp 0.2: {short:.1} vs cycloid {cycloid:.1} rad/s");
        let (ramp, peak) = s.ramp_within(0.5, 21.0);
        assert!(ramp < 0.5 && (peak <= 21.0 || ramp == 0.1), "chose {ramp} for {peak:.1} rad/s");
    }

    #[test]
    fn a_slow_swing_keeps_the_cycloid() {
        let robot = Robot::a1();
        let (ramp, peak) = swing_at(&robot, 1.0).ramp_within(0.5, 21.0);
        assert_eq!(ramp, 0.5, "within the limit already ({peak:.1} rad/s)");
    }

    #[test]
    fn the_largest_fraction_within_a_limit_is_found_to_a_thousandth() {
        // peak = 10 + 20 k passes 21 up to k = 0.55.
        let k = largest_fraction_within(21.0, |k| 10.0 + 20.0 * k);
        assert!(k <= 0.55 && k > 0.55 - 1e-3, "{k}");
        assert_eq!(largest_fraction_within(40.0, |k| 10.0 + 20.0 * k), 1.0);
        assert_eq!(largest_fraction_within(9.0, |k| 10.0 + 20.0 * k), 0.0);
    }

    #[test]
    fn a_steady_swing_from_a_higher_hip_turns_faster_at_speed() {
        let robot = Robot::a1();
        let at = |v: f64, h: f64| {
            SteadySwing {
                robot: &robot,
                leg: Leg::FR,
                speed_mps: v,
                hip_height_m: h,
                swing_s: 0.156,
                stance_s: 0.104,
                swing_height_m: 0.08,
            }
            .lowest_peak_joint_speed(0.5)
        };
        let (low, high) = (at(4.0, 0.26), at(4.0, 0.29));
        eprintln!("4 m/s front swing: {low:.1} rad/s from a 0.26 m hip, {high:.1} from 0.29 m");
        assert!(low > 21.0 && high > low + 1.0, "{low:.1} {high:.1}");
        assert!(at(2.0, 0.27) < 21.0);
    }

    fn grid(from: f64, to: f64, step: f64) -> Vec<f64> {
        let n = ((to - from) / step).round() as usize;
        (0..=n).map(|k| from + step * k as f64).collect()
    }

    #[test]
    fn an_ideal_stance_turns_the_thigh_at_speed_over_height_at_mid_stance() {
        let robot = Robot::a1();
        // A vanishing sweep: the leg at mid-stance only, where the foot moves straight back
        // under the hip and the whole leg turns about the hip at v / h.
        let st = IdealStance {
            robot: &robot,
            leg: Leg::RR,
            speed_mps: 2.0,
            hip_height_m: 0.28,
            sweep_m: 1e-4,
            pitch_rate_radps: 0.0,
        };
        let peak = st.peak_joint_speed().expect("reachable");
        // The thigh turns the leg about the hip, and the knee bends as the leg's length
        // changes (not at all here): v / h at least, and not much more.
        assert!((2.0 / 0.28 * 0.99..2.0 / 0.28 * 1.3).contains(&peak), "{peak:.2} rad/s");
        // Pitching nose-down with the sweep slows it; nose-up speeds it.
        let down = IdealStance { pitch_rate_radps: 3.0, ..st }.peak_joint_speed().unwrap();
        let up = IdealStance { pitch_rate_radps: -3.0, ..st }.peak_joint_speed().unwrap();
        assert!(down < peak - 2.0 && up > peak + 2.0, "{down:.1} {peak:.1} {up:.1}");
        // A longer sweep bends and stretches the knee too: faster.
        let long = IdealStance { sweep_m: 0.3, ..st }.peak_joint_speed().unwrap();
        assert!(long > peak, "{long:.1} vs {peak:.1}");
        // Too long a sweep for the leg: unreachable.
        assert!(IdealStance { sweep_m: 0.8, ..st }.peak_joint_speed().is_none());
    }

    #[test]
    fn the_slowest_level_stance_grows_with_speed() {
        let robot = Robot::a1();
        let (heights, sweeps) = (grid(0.2, 0.36, 0.01), grid(0.05, 0.45, 0.01));
        let mut last = 0.0;
        for v in [1.0, 2.0, 3.0, 4.0] {
            let (h, s, peak) = slowest_stance(&robot, Leg::RR, v, &heights, &sweeps).expect("reachable");
            eprintln!("{v} m/s: slowest level stance {peak:.1} rad/s at hip height {h:.2} m, sweep {s:.2} m");
            assert!(peak > last, "{v} m/s: {peak:.1} after {last:.1}");
            // Never below v over the tallest reachable hip.
            assert!(peak >= v / 0.36, "{v}: {peak:.1}");
            last = peak;
        }
    }
}
