//! What a stance leg's planned ground force asks of its thigh motor, against what
//! the motor gives at the joint's speed.
//!
//! The torque that holds a ground force f on a foot is τ = −Jᵀ Rᵀ f (wbc's
//! feed-forward). Split by the force's world components, the thigh's share is
//! about h f_x + x f_z: the forward force times the hip's height, and the vertical
//! force times the foot's lead ahead of the hip. A vertical force on a foot ahead
//! of the hip drives the thigh the way the stance sweeps it, so it costs driving
//! torque, which a motor gives less of the faster it turns (`bound_model::motor`):
//! in the A1 conditions that is what runs the rear thighs out of torque (README).

use crate::evaluation::Series;
use bound_model::motor::{driving_limit_nm, ActuatorModel};
use bound_model::{Leg, Robot};
use bound_types::bound::A1State;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The thigh joint's index within a leg (hip, thigh, calf).
const THIGH: usize = 1;

/// One stance thigh at one A1_STATE: the torque the plan's force asks of it, by the
/// force's world components (forward x, lateral y, vertical z), and the torque the
/// motor gave, each signed along the joint's velocity (positive drives), N·m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThighSample {
    pub t_s: f64,
    pub rear: bool,
    pub by_axis_nm: [f32; 3],
    pub given_nm: f32,
    pub dq_radps: f32,
}

/// `leg`'s thigh sample in state `a` (time `t_s`) under the planned ground force
/// `f_world_n`.
pub fn thigh_sample(robot: &Robot, a: &A1State, leg: Leg, f_world_n: &[f32; 3], t_s: f64) -> ThighSample {
    let i = leg.index();
    let q = [0, 1, 2].map(|k| f64::from(a.q[3 * i + k]));
    let rot = UnitQuaternion::from_quaternion(Quaternion::new(a.quat[0], a.quat[1], a.quat[2], a.quat[3]).cast());
    let jt = robot.foot_jacobian(leg, q).transpose();
    let dq = a.dq[3 * i + THIGH];
    let sign = dq.signum();
    let by_axis_nm = [0, 1, 2].map(|k| {
        let mut f = Vector3::zeros();
        f[k] = f64::from(f_world_n[k]);
        (-(jt * (rot.inverse() * f))[THIGH]) as f32 * sign
    });
    ThighSample { t_s, rear: !leg.is_front(), by_axis_nm, given_nm: a.tau_est[3 * i + THIGH] * sign, dq_radps: dq }
}

/// A pair's stance thighs over a window, means, N·m (signed along the joint's
/// velocity: positive drives).
#[derive(Debug, Clone, PartialEq)]
pub struct ThighTorque {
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
    pub mean_speed_radps: f64,
}

/// A sample drives "at the curve" from this fraction of the available torque on.
pub const AT_CURVE: f64 = 0.95;

/// The front (`rear` false) or rear pair's stance thighs in `w` under `model`.
pub fn thigh_torque(s: &Series, w: (f64, f64), rear: bool, model: ActuatorModel, robot: &Robot) -> Option<ThighTorque> {
    let leg = if rear { Leg::RR } else { Leg::FR };
    let (effort_nm, velocity_radps) = (robot.leg_effort_nm(leg)[THIGH], robot.leg_limits_velocity_radps(leg)[THIGH]);
    let available = |dq: f32| driving_limit_nm(model, f64::from(dq), effort_nm, velocity_radps);
    let picked: Vec<&ThighSample> =
        s.stance_thighs.iter().filter(|p| p.rear == rear && p.t_s >= w.0 && p.t_s <= w.1).collect();
    let n = picked.len();
    let mean = |f: &dyn Fn(&ThighSample) -> f64| picked.iter().map(|p| f(p)).sum::<f64>() / n as f64;
    let by_axis_nm = [0, 1, 2].map(|k| mean(&|p| f64::from(p.by_axis_nm[k])));
    let at_curve = picked.iter().filter(|p| f64::from(p.given_nm) >= AT_CURVE * available(p.dq_radps)).count();
    (n > 0).then(|| ThighTorque {
        samples: n,
        by_axis_nm,
        asked_nm: by_axis_nm.iter().sum(),
        given_nm: mean(&|p| f64::from(p.given_nm)),
        available_nm: mean(&|p| available(p.dq_radps)),
        at_curve_share: at_curve as f64 / n as f64,
        mean_speed_radps: mean(&|p| f64::from(p.dq_radps.abs())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use bound_model::STAND_Q_RAD;

    fn standing(dq_thigh: f32) -> A1State {
        let mut a = A1State { quat: [1.0, 0.0, 0.0, 0.0], ..Default::default() };
        for leg in 0..4 {
            for k in 0..3 {
                a.q[3 * leg + k] = STAND_Q_RAD[k] as f32;
            }
            a.dq[3 * leg + THIGH] = dq_thigh;
        }
        a
    }

    #[test]
    fn a_forward_force_drives_a_thigh_sweeping_back_and_the_split_sums_to_the_torque() {
        let a1 = Robot::a1();
        let f = [60.0, 5.0, 150.0];
        let s = thigh_sample(&a1, &standing(10.0), Leg::RR, &f, 1.0);
        // The foot under the hip, 0.32 m down: the forward force drives by about h f_x.
        let h = -a1.foot_position(Leg::RR, STAND_Q_RAD).z;
        assert!((f64::from(s.by_axis_nm[0]) - h * 60.0).abs() < 0.1 * h * 60.0, "{s:?}");
        let total: f64 = {
            let q = STAND_Q_RAD;
            let tau = -(a1.foot_jacobian(Leg::RR, q).transpose() * Vector3::new(60.0, 5.0, 150.0));
            tau[THIGH]
        };
        let sum: f32 = s.by_axis_nm.iter().sum();
        assert!((f64::from(sum) - total).abs() < 1e-3, "{sum} vs {total}");
        // Turning the other way, the same force brakes.
        let back = thigh_sample(&a1, &standing(-10.0), Leg::RR, &f, 1.0);
        assert_eq!(back.by_axis_nm, s.by_axis_nm.map(|x| -x));
    }

    #[test]
    fn the_pair_means_count_the_window_and_the_samples_at_the_curve() {
        let a1 = Robot::a1();
        let mut s = Series::default();
        // Rear thighs at 10.5 rad/s under the linear curve: 16.75 N m available.
        for (k, given) in [16.0f32, 10.0, 17.0, 30.0].into_iter().enumerate() {
            s.stance_thighs.push(ThighSample {
                t_s: 1.0 + 0.1 * k as f64,
                rear: true,
                by_axis_nm: [10.0, 0.0, 12.0],
                given_nm: given,
                dq_radps: 10.5,
            });
        }
        s.stance_thighs.push(ThighSample { t_s: 1.1, rear: false, by_axis_nm: [1.0; 3], given_nm: 1.0, dq_radps: 2.0 });
        let m = thigh_torque(&s, (1.0, 1.25), true, ActuatorModel::Linear, &a1).unwrap();
        assert_eq!(m.samples, 3, "the fourth is outside the window, the front one another pair");
        assert_eq!((m.by_axis_nm, m.asked_nm), ([10.0, 0.0, 12.0], 22.0));
        assert!((m.available_nm - 16.75).abs() < 1e-9 && (m.given_nm - 43.0 / 3.0).abs() < 1e-6);
        // 16 and 17 are at 95 % of 16.75 or more; 10 is not.
        assert!((m.at_curve_share - 2.0 / 3.0).abs() < 1e-12, "{m:?}");
        assert_eq!(thigh_torque(&s, (5.0, 6.0), true, ActuatorModel::Linear, &a1), None);
    }
}
