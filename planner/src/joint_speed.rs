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
}
