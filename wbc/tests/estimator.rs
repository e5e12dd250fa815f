//! The estimator's noise adapts to the contact probability (issue 15, `[wbc.contact]`): a
//! foot that is surely in contact informs the base velocity fully, one surely in the air not
//! at all, and one in between partly, monotonically.

use bound_model::{Leg, Robot};
use bound_sim::Sim;
use bound_wbc::estimator::{leg_q, Estimator};
use bound_wbc::WbcConfig;
use nalgebra::Vector3;

/// The forward velocity the estimate moves to in one step when every foot, with contact
/// probability `p`, implies the base moves forward at 0.2 m/s (the trunk level and still, the
/// filter settled at rest first; within the 0.3 m/s slip gate, past which a foot is taken
/// for sliding and left out).
fn one_step_vx(p: f64) -> f64 {
    let robot = Robot::a1();
    let mut est = Estimator::new(WbcConfig::defaults());
    let mut s = Sim::a1_default().state();
    for k in 0..200 {
        s.utime = k * 1000;
        est.update(&robot, &s, &[1.0; 4]);
    }
    // Joint rates of feet at rest under a base moving at 0.2 m/s: J dq = -v (body frame).
    for leg in Leg::ALL {
        let dq: Vector3<f64> =
            robot.foot_jacobian(leg, leg_q(&s.q, leg)).try_inverse().unwrap() * (-0.2 * Vector3::<f64>::x());
        for j in 0..3 {
            s.dq[3 * leg.index() + j] = dq[j] as f32;
        }
    }
    s.utime += 1000;
    f64::from(est.update(&robot, &s, &[p; 4]).v_world_mps[0])
}

#[test]
fn the_base_follows_the_feet_as_far_as_they_are_in_contact() {
    let v: Vec<f64> = [0.0, 0.25, 0.5, 0.75, 1.0].into_iter().map(one_step_vx).collect();
    eprintln!("one step's vx for contact 0, 0.25, 0.5, 0.75, 1: {v:?}");
    assert!(v[0].abs() < 0.01, "feet in the air say nothing: {}", v[0]);
    // One step of four feet at 0.5 m/s noise against the settled filter: measured 0.0025 m/s.
    assert!(v[4] > 1e-3, "feet in contact move the estimate: {}", v[4]);
    // The noise scales geometrically (swing_noise_scale^(1-p)): measured 8e-5 at 0.75, 3e-6 at 0.5.
    assert!(v[2] < 0.01 * v[4], "a foot half in contact counts for little: {v:?}");
    assert!(v.windows(2).all(|w| w[1] > w[0]), "the more sure the contact, the further: {v:?}");
}
