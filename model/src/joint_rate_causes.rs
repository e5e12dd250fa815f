//! What turns a leg's joints: its joint rates split by the motion that asks for them.
//!
//! A foot's velocity in the world is the trunk's, plus the trunk's turning
//! carrying the foot round, plus the leg's own motion:
//! `v_foot = v_base + ω × (R p_foot) + R J q̇` (all world frame but `p_foot`
//! and `J`, body frame). So
//!
//! `q̇ = J⁻¹ (Rᵀ v_foot − Rᵀ v_base − ω_b × p_foot)`,
//!
//! a sum of one term per cause: the trunk moving forward (along its
//! heading), sideways and up, the trunk turning, and the foot moving in the
//! world (slipping or rolling in stance, the swing itself in swing). A stance
//! foot at rest leaves only the trunk's terms: at 4 m/s the forward term alone
//! turns an A1's rear thigh at about 17 rad/s (issue 15).

use crate::{foot_jacobian_inverse, Leg, Robot};
use nalgebra::{Rotation3, Vector3};

/// One leg's joint rates (hip, thigh, calf; rad/s) by cause. Their sum is the
/// joint rate the motion asks for ([`JointRateCauses::total`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointRateCauses {
    /// The trunk's velocity along its heading (the horizontal projection of its x axis).
    pub forward: Vector3<f64>,
    /// The trunk's horizontal velocity across its heading.
    pub lateral: Vector3<f64>,
    /// The trunk's vertical velocity.
    pub vertical: Vector3<f64>,
    /// The trunk's angular velocity (pitch, roll and yaw together).
    pub rotation: Vector3<f64>,
    /// The foot's own velocity in the world.
    pub foot: Vector3<f64>,
}

impl JointRateCauses {
    /// The joint rates all the causes together ask for, rad/s.
    pub fn total(&self) -> Vector3<f64> {
        self.forward + self.lateral + self.vertical + self.rotation + self.foot
    }

    /// The causes' names, in the order of [`JointRateCauses::in_order`].
    pub const NAMES: [&'static str; 5] = ["forward", "lateral", "vertical", "rotation", "foot"];

    /// The causes in the order of [`JointRateCauses::NAMES`].
    pub fn in_order(&self) -> [Vector3<f64>; 5] {
        [self.forward, self.lateral, self.vertical, self.rotation, self.foot]
    }
}

/// The trunk's and the foot's motion, world frame, at one instant.
#[derive(Debug, Clone, Copy)]
pub struct LegMotion {
    /// The trunk's orientation (body to world).
    pub r_base: Rotation3<f64>,
    pub v_base_world_mps: Vector3<f64>,
    pub omega_world_radps: Vector3<f64>,
    /// The velocity of the foot point of [`Robot::foot_position`], m/s.
    pub v_foot_world_mps: Vector3<f64>,
}

impl Robot {
    /// `leg`'s joint rates at joint angles `q_rad`, split by cause; `None` where the leg is
    /// stretched straight (its Jacobian singular).
    pub fn joint_rate_causes(&self, leg: Leg, q_rad: [f64; 3], m: &LegMotion) -> Option<JointRateCauses> {
        let inverse = foot_jacobian_inverse(&self.foot_jacobian(leg, q_rad))?;
        let rt = m.r_base.inverse();
        let foot_body = self.foot_position(leg, q_rad);
        let heading = heading_axis(&m.r_base);
        let across = Vector3::z().cross(&heading);
        let v = m.v_base_world_mps;
        let along = |axis: &Vector3<f64>| inverse * (rt * -(axis * v.dot(axis)));
        Some(JointRateCauses {
            forward: along(&heading),
            lateral: along(&across),
            vertical: along(&Vector3::z()),
            rotation: inverse * -(rt * m.omega_world_radps).cross(&foot_body),
            foot: inverse * (rt * m.v_foot_world_mps),
        })
    }
}

/// The horizontal unit vector along the trunk's x axis (world x if the trunk points
/// straight up or down).
fn heading_axis(r_base: &Rotation3<f64>) -> Vector3<f64> {
    let x = r_base * Vector3::x();
    Vector3::new(x.x, x.y, 0.0).try_normalize(1e-9).unwrap_or_else(Vector3::x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::STAND_Q_RAD;
    use proptest::prelude::*;

    fn motion(rpy: (f64, f64, f64), v: [f64; 3], w: [f64; 3], v_foot: [f64; 3]) -> LegMotion {
        LegMotion {
            r_base: Rotation3::from_euler_angles(rpy.0, rpy.1, rpy.2),
            v_base_world_mps: Vector3::from(v),
            omega_world_radps: Vector3::from(w),
            v_foot_world_mps: Vector3::from(v_foot),
        }
    }

    proptest! {
        /// The causes add up to the joint rates that made the foot's world velocity.
        #[test]
        fn the_causes_sum_to_the_joint_rates(
            dq in prop::array::uniform3(-20.0f64..20.0),
            v in prop::array::uniform3(-4.0f64..4.0),
            w in prop::array::uniform3(-6.0f64..6.0),
            rpy in (-0.4f64..0.4, -0.4f64..0.4, -3.0f64..3.0),
            dthigh in -0.3f64..0.3,
            leg in 0usize..4,
        ) {
            let a1 = Robot::a1();
            let leg = Leg::ALL[leg];
            let q = [STAND_Q_RAD[0], STAND_Q_RAD[1] + dthigh, STAND_Q_RAD[2]];
            let m0 = motion(rpy, v, w, [0.0; 3]);
            let (r, p) = (m0.r_base, a1.foot_position(leg, q));
            let v_foot = m0.v_base_world_mps + m0.omega_world_radps.cross(&(r * p))
                + r * (a1.foot_jacobian(leg, q) * Vector3::from(dq));
            let m = LegMotion { v_foot_world_mps: v_foot, ..m0 };
            let causes = a1.joint_rate_causes(leg, q, &m).unwrap();
            prop_assert!((causes.total() - Vector3::from(dq)).norm() < 1e-6, "{:?}", causes);
        }
    }

    #[test]
    fn a_level_trunk_running_over_a_still_foot_turns_the_thigh_by_its_forward_speed_over_its_height() {
        let a1 = Robot::a1();
        let causes = a1
            .joint_rate_causes(Leg::RR, STAND_Q_RAD, &motion((0.0, 0.0, 0.0), [4.0, 0.0, 0.0], [0.0; 3], [0.0; 3]))
            .unwrap();
        assert_eq!(causes.lateral, Vector3::zeros());
        assert_eq!(causes.vertical, Vector3::zeros());
        assert_eq!(causes.rotation, Vector3::zeros());
        assert_eq!(causes.foot, Vector3::zeros());
        // The foot moves back relative to the hip: the thigh turns back (+). The standing
        // foot is under the hip, where a two-link leg's thigh turns as a rigid leg's would,
        // at v / (hip height), to within the calf's small offset.
        let height_m = -a1.foot_position(Leg::RR, STAND_Q_RAD).z;
        let rigid = 4.0 / height_m;
        assert!((causes.forward.y - rigid).abs() < 0.05 * rigid, "{} vs {rigid}", causes.forward);
    }

    #[test]
    fn the_forward_term_follows_the_heading_not_the_world_x_axis() {
        let a1 = Robot::a1();
        let yaw = std::f64::consts::FRAC_PI_2;
        let m = motion((0.0, 0.0, yaw), [0.0, 3.0, 0.0], [0.0; 3], [0.0; 3]);
        let causes = a1.joint_rate_causes(Leg::FL, STAND_Q_RAD, &m).unwrap();
        assert!(causes.lateral.norm() < 1e-9, "world y is this trunk's forward: {}", causes.lateral);
        assert!(causes.forward.y > 1.0);
    }

    #[test]
    fn a_trunk_pitching_nose_up_over_a_still_foot_turns_its_thigh_back_as_the_sweep_does() {
        // ω_y < 0 is nose up: the body turns back over a still foot, so relative to the body
        // the foot swings back about the trunk's centre, the way a stance sweeps it
        // (thigh +): at a rear touchdown the pitch adds to the forward term (README).
        let a1 = Robot::a1();
        let m = motion((0.0, 0.0, 0.0), [0.0; 3], [0.0, -3.0, 0.0], [0.0; 3]);
        let causes = a1.joint_rate_causes(Leg::RR, STAND_Q_RAD, &m).unwrap();
        // About the hip alone it would be exactly 3 on the thigh. The turn is about the
        // trunk's centre, 0.18 m ahead of a rear hip: nose up, the tail drops onto the foot,
        // the leg shortens, the knee bends (calf −) and the thigh turns back further (> 3).
        // A front hip rises instead: its leg lengthens and its thigh turns less than 3.
        assert!(causes.rotation.y > 3.5 && causes.rotation.z < 0.0, "{}", causes.rotation);
        let front = a1.joint_rate_causes(Leg::FR, STAND_Q_RAD, &m).unwrap();
        assert!(front.rotation.y > 0.0 && front.rotation.y < 3.0 && front.rotation.z > 0.0, "{}", front.rotation);
    }
}
