//! What a stance leg's planned ground force asks of its thigh and calf motors, against
//! what the motors give at the joints' speeds.
//!
//! The torque that holds a ground force f on a foot is τ = −Jᵀ Rᵀ f (wbc's
//! feed-forward). Split by the force's world components, the thigh's share is
//! about h f_x + x f_z: the forward force times the hip's height, and the vertical
//! force times the foot's lead ahead of the hip. A vertical force on a foot ahead
//! of the hip drives the thigh the way the stance sweeps it, so it costs driving
//! torque, which a motor gives less of the faster it turns (`bound_model::motor`).
//! The calf (knee) holds the vertical force over the knee's lead on the foot: a
//! crouched leg's knee bends under its load, and its motor brakes at up to the full
//! effort. In the A1 conditions the rear thighs run out of driving torque and the rear
//! calves out of effort (README).

use crate::evaluation::Series;
use bound_model::motor::{driving_limit_nm, ActuatorModel};
use bound_model::{Leg, Robot};
use bound_types::bound::A1State;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The stance joints reported, by index within a leg (hip, thigh, calf).
pub const THIGH: usize = 1;
pub const CALF: usize = 2;
/// The reported joints, in the order of [`StanceSample`]'s arrays.
pub const JOINTS: [usize; 2] = [THIGH, CALF];

/// One stance leg's thigh and calf at one A1_STATE ([`JOINTS`] order): the torque the
/// plan's force asks of each, by the force's world components (forward x, lateral y,
/// vertical z), and the torque each motor gave, signed along the joint's velocity
/// (positive drives), N·m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceSample {
    pub t_s: f64,
    pub rear: bool,
    pub by_axis_nm: [[f32; 3]; 2],
    pub given_nm: [f32; 2],
    pub dq_radps: [f32; 2],
}

/// `leg`'s stance sample in state `a` (time `t_s`) under the planned ground force
/// `f_world_n`.
pub fn stance_sample(robot: &Robot, a: &A1State, leg: Leg, f_world_n: &[f32; 3], t_s: f64) -> StanceSample {
    let i = leg.index();
    let q = [0, 1, 2].map(|k| f64::from(a.q[3 * i + k]));
    let rot = UnitQuaternion::from_quaternion(Quaternion::new(a.quat[0], a.quat[1], a.quat[2], a.quat[3]).cast());
    let jt = robot.foot_jacobian(leg, q).transpose();
    let r_t = rot.inverse();
    // Each world component of the force through the leg: its torque on all three joints.
    let tau_by_axis: [Vector3<f64>; 3] = [0, 1, 2].map(|k| {
        let mut f = Vector3::zeros();
        f[k] = f64::from(f_world_n[k]);
        -(jt * (r_t * f))
    });
    let dq_radps = JOINTS.map(|j| a.dq[3 * i + j]);
    let sign = dq_radps.map(f32::signum);
    let by_axis_nm = [0, 1].map(|n| tau_by_axis.map(|tau| tau[JOINTS[n]] as f32 * sign[n]));
    let given_nm = [0, 1].map(|n| a.tau_est[3 * i + JOINTS[n]] * sign[n]);
    StanceSample { t_s, rear: !leg.is_front(), by_axis_nm, given_nm, dq_radps }
}

/// A pair's stance thighs or calves over a window, means, N·m (signed along the joint's
/// velocity: positive drives).
#[derive(Debug, Clone, PartialEq)]
pub struct StanceTorque {
    pub samples: usize,
    /// What the plan's forward, lateral and vertical force ask, and their sum.
    pub by_axis_nm: [f64; 3],
    pub asked_nm: f64,
    /// What the motor gave (A1_STATE's tau_est).
    pub given_nm: f64,
    /// The most the motor could drive with at the joint's speed.
    pub available_nm: f64,
    /// The share of samples driving at [`AT_CURVE`] of the available torque or more.
    pub at_curve_share: f64,
    /// The share of samples braking at [`AT_CURVE`] of the full effort or more (a joint
    /// giving way under its load).
    pub at_effort_share: f64,
    /// The share of samples in which the motor drove (gave torque along the joint's velocity).
    pub driving_share: f64,
    pub mean_speed_radps: f64,
}

/// A sample drives "at the curve" (or brakes "at the effort") from this fraction of the
/// available torque (or of the effort) on.
pub const AT_CURVE: f64 = 0.95;

/// The front (`rear` false) or rear pair's stance `joint` ([`THIGH`] or [`CALF`]) in `w`
/// under `model`.
pub fn stance_torque(
    s: &Series,
    w: (f64, f64),
    rear: bool,
    joint: usize,
    model: ActuatorModel,
    robot: &Robot,
) -> Option<StanceTorque> {
    let n_joint = JOINTS.iter().position(|&j| j == joint)?;
    let leg = if rear { Leg::RR } else { Leg::FR };
    let (effort_nm, velocity_radps) = (robot.leg_effort_nm(leg)[joint], robot.leg_limits_velocity_radps(leg)[joint]);
    let available = |dq: f32| driving_limit_nm(model, f64::from(dq), effort_nm, velocity_radps);
    let picked: Vec<&StanceSample> =
        s.stance_joints.iter().filter(|p| p.rear == rear && p.t_s >= w.0 && p.t_s <= w.1).collect();
    let n = picked.len();
    let share = |f: &dyn Fn(&StanceSample) -> bool| picked.iter().filter(|p| f(p)).count() as f64 / n as f64;
    let mean = |f: &dyn Fn(&StanceSample) -> f64| picked.iter().map(|p| f(p)).sum::<f64>() / n as f64;
    let given = |p: &StanceSample| f64::from(p.given_nm[n_joint]);
    let dq = |p: &StanceSample| p.dq_radps[n_joint];
    let by_axis_nm = [0, 1, 2].map(|k| mean(&|p| f64::from(p.by_axis_nm[n_joint][k])));
    (n > 0).then(|| StanceTorque {
        samples: n,
        by_axis_nm,
        asked_nm: by_axis_nm.iter().sum(),
        given_nm: mean(&given),
        available_nm: mean(&|p| available(dq(p))),
        at_curve_share: share(&|p| given(p) >= AT_CURVE * available(dq(p))),
        at_effort_share: share(&|p| -given(p) >= AT_CURVE * effort_nm),
        driving_share: share(&|p| given(p) > 0.0),
        mean_speed_radps: mean(&|p| f64::from(dq(p).abs())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use bound_model::STAND_Q_RAD;

    fn standing(dq_thigh: f32, dq_calf: f32) -> A1State {
        let mut a = A1State { quat: [1.0, 0.0, 0.0, 0.0], ..Default::default() };
        for leg in 0..4 {
            for k in 0..3 {
                a.q[3 * leg + k] = STAND_Q_RAD[k] as f32;
            }
            a.dq[3 * leg + THIGH] = dq_thigh;
            a.dq[3 * leg + CALF] = dq_calf;
        }
        a
    }

    #[test]
    fn a_forward_force_drives_a_thigh_sweeping_back_and_the_split_sums_to_the_torque() {
        let a1 = Robot::a1();
        let f = [60.0, 5.0, 150.0];
        let s = stance_sample(&a1, &standing(10.0, 4.0), Leg::RR, &f, 1.0);
        // The foot under the hip, 0.32 m down: the forward force drives the thigh by about h f_x.
        let h = -a1.foot_position(Leg::RR, STAND_Q_RAD).z;
        assert!((f64::from(s.by_axis_nm[0][0]) - h * 60.0).abs() < 0.1 * h * 60.0, "{s:?}");
        let tau = -(a1.foot_jacobian(Leg::RR, STAND_Q_RAD).transpose() * Vector3::new(60.0, 5.0, 150.0));
        for (n, &joint) in JOINTS.iter().enumerate() {
            let sum: f32 = s.by_axis_nm[n].iter().sum();
            assert!((f64::from(sum) - tau[joint]).abs() < 1e-3, "joint {joint}: {sum} vs {}", tau[joint]);
        }
        // Turning the other way, the same force brakes.
        let back = stance_sample(&a1, &standing(-10.0, -4.0), Leg::RR, &f, 1.0);
        assert_eq!(back.by_axis_nm, s.by_axis_nm.map(|j| j.map(|x| -x)));
    }

    #[test]
    fn the_weight_on_a_crouched_leg_bends_its_knee() {
        // Standing, the ground's upward force on the foot asks the calf for a torque that
        // straightens the knee against the load; a knee giving way (bending, dq < 0 for the
        // A1's backward knee) meets it as braking.
        let a1 = Robot::a1();
        let s = stance_sample(&a1, &standing(0.0, -3.0), Leg::FR, &[0.0, 0.0, 100.0], 1.0);
        assert!(s.by_axis_nm[1][2] < -5.0, "{s:?}");
    }

    fn sample(t_s: f64, rear: bool, given: [f32; 2], dq: [f32; 2]) -> StanceSample {
        StanceSample { t_s, rear, by_axis_nm: [[10.0, 0.0, 12.0], [0.0, 0.0, -20.0]], given_nm: given, dq_radps: dq }
    }

    #[test]
    fn the_pair_means_count_the_window_and_the_samples_at_the_curve_and_at_the_effort() {
        let a1 = Robot::a1();
        let mut s = Series::default();
        // Rear thighs at 10.5 rad/s under the linear curve: 16.75 N m available. Calves braking.
        for (k, (thigh, calf)) in
            [(16.0f32, -33.0f32), (10.0, -20.0), (17.0, -32.0), (30.0, 0.0)].into_iter().enumerate()
        {
            s.stance_joints.push(sample(1.0 + 0.1 * k as f64, true, [thigh, calf], [10.5, 2.0]));
        }
        s.stance_joints.push(sample(1.1, false, [1.0, 1.0], [2.0, 2.0]));
        let m = stance_torque(&s, (1.0, 1.25), true, THIGH, ActuatorModel::Linear, &a1).unwrap();
        assert_eq!(m.samples, 3, "the fourth is outside the window, the front one another pair");
        assert_eq!((m.by_axis_nm, m.asked_nm), ([10.0, 0.0, 12.0], 22.0));
        assert!((m.available_nm - 16.75).abs() < 1e-9 && (m.given_nm - 43.0 / 3.0).abs() < 1e-6);
        // 16 and 17 are at 95 % of 16.75 or more; 10 is not.
        assert!((m.at_curve_share - 2.0 / 3.0).abs() < 1e-12, "{m:?}");
        assert_eq!((m.at_effort_share, m.driving_share), (0.0, 1.0));
        let c = stance_torque(&s, (1.0, 1.25), true, CALF, ActuatorModel::Linear, &a1).unwrap();
        assert_eq!((c.asked_nm, c.driving_share, c.at_curve_share), (-20.0, 0.0, 0.0));
        // Braking at 33 and 32 N m is at 95 % of the 33.5 N m effort or more; 20 is not.
        assert!((c.at_effort_share - 2.0 / 3.0).abs() < 1e-12, "{c:?}");
        assert_eq!(stance_torque(&s, (5.0, 6.0), true, THIGH, ActuatorModel::Linear, &a1), None);
        assert_eq!(stance_torque(&s, (1.0, 1.25), true, 0, ActuatorModel::Linear, &a1), None, "hips not reported");
    }
}
