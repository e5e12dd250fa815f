//! What turns the joints past their limit: a run's fastest-joint samples split by the
//! motion that asked for them ([`bound_model::JointRateCauses`]), averaged over the
//! samples of a window that passed the URDF's velocity limit.
//!
//! The split is kinematic: the joint angles (A1_STATE) and the trunk's and feet's
//! motion in the world (SIM_TRUTH) give each cause's joint rate, and the causes sum to
//! the joint rate that motion implies. Against the measured rate the rest is the
//! sim's contact and joint compliance between the two messages; it is reported as
//! `measured` beside the causes' `sum`.

use crate::evaluation::{by_speed, quantile, Series};
use bound_model::{JointRateCauses, Leg, LegMotion, Robot};
use bound_types::bound::A1State;

/// The mean of each cause over a set of fastest-joint samples, rad/s, signed along the
/// joint's velocity (a positive cause pushed the joint faster).
#[derive(Debug, Clone, PartialEq)]
pub struct MeanCauses {
    /// Samples that had a split (both messages, a bent leg).
    pub samples: usize,
    /// The mean of |dq| measured at those samples, rad/s.
    pub measured_radps: f64,
    /// (name, mean rad/s) in the order of [`JointRateCauses::NAMES`].
    pub by_cause_radps: [(&'static str, f64); 5],
}

impl MeanCauses {
    /// What the causes add up to, rad/s.
    pub fn sum_radps(&self) -> f64 {
        self.by_cause_radps.iter().map(|c| c.1).sum()
    }
}

/// The causes of joint `joint` (A1_STATE order) in state `a`, each signed along the
/// joint's measured velocity, rad/s; `None` for a straight leg.
pub fn signed_causes(robot: &Robot, a: &A1State, joint: usize, motion: &LegMotion) -> Option<[f32; 5]> {
    let (leg, axis) = (joint / 3, joint % 3);
    let q = [0, 1, 2].map(|k| f64::from(a.q[3 * leg + k]));
    let causes = robot.joint_rate_causes(Leg::ALL[leg], q, motion)?;
    let sign = f64::from(a.dq[joint].signum());
    Some(causes.in_order().map(|c| (c[axis] * sign) as f32))
}

/// The mean split of the samples in `w` whose fastest joint turned faster than
/// `limit_radps`; `None` if none did (or none of those had a split).
pub fn over_limit_causes(s: &Series, w: (f64, f64), limit_radps: f64) -> Option<MeanCauses> {
    let within = |t: f64, speed: f64| t >= w.0 && t <= w.1 && speed > limit_radps;
    mean_of(split_samples(s).filter(|&(t, speed, _)| within(t, speed)).map(|(_, speed, c)| (speed, c)))
}

/// The fast tail's split at each forward speed: the samples from `from_s` on binned by the
/// speed in force (`speed`, time order), bins `bin_mps` wide; in each bin with at least
/// `min_samples` split samples, the mean over those at or above the bin's `q` quantile of
/// joint speed. `(bin centre m/s, mean)` in speed order. What makes a gait's fastest
/// moments fast, as it runs faster (fig8 of `bound experiment`).
pub fn fast_tail_causes_by_speed(
    s: &Series,
    speed: &[(f64, f64)],
    from_s: f64,
    bin_mps: f64,
    q: f64,
    min_samples: usize,
) -> Vec<(f64, MeanCauses)> {
    let samples = split_samples(s).map(|(t, joint_speed, causes)| (t, (joint_speed, causes)));
    by_speed(samples, speed, from_s, bin_mps)
        .into_iter()
        .filter(|(_, samples)| samples.len() >= min_samples)
        .filter_map(|(v, samples)| {
            let threshold = quantile(samples.iter().map(|p| p.0).collect(), q);
            Some((v, mean_of(samples.into_iter().filter(|p| p.0 >= threshold))?))
        })
        .collect()
}

/// (time s, fastest joint's |dq| rad/s, its split) for each sample that has a split.
fn split_samples(s: &Series) -> impl Iterator<Item = (f64, f64, [f32; 5])> + '_ {
    s.joint_speed.iter().zip(&s.fastest_causes).filter_map(|(&(t, speed), c)| c.map(|c| (t, speed, c)))
}

/// The mean of (|dq|, split) samples; `None` for none.
fn mean_of(samples: impl Iterator<Item = (f64, [f32; 5])>) -> Option<MeanCauses> {
    let (mut n, mut measured, mut sums) = (0usize, 0.0, [0.0f64; 5]);
    for (speed, causes) in samples {
        n += 1;
        measured += speed;
        for (sum, c) in sums.iter_mut().zip(causes) {
            *sum += f64::from(c);
        }
    }
    (n > 0).then(|| MeanCauses {
        samples: n,
        measured_radps: measured / n as f64,
        by_cause_radps: std::array::from_fn(|k| (JointRateCauses::NAMES[k], sums[k] / n as f64)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};

    #[test]
    fn the_mean_takes_the_windows_samples_over_the_limit_only() {
        let mut s = Series::default();
        // (time s, speed rad/s, causes): over the limit in the window twice; one over it
        // outside the window, one under it inside, one over it without a split.
        let samples = [
            (0.5, 30.0, Some([20.0, 0.0, 1.0, 9.0, 0.0])),
            (1.0, 22.0, Some([16.0, 0.0, 2.0, 3.0, 1.0])),
            (1.1, 10.0, Some([9.0, 0.0, 0.0, 1.0, 0.0])),
            (1.2, 24.0, Some([18.0, 1.0, 0.0, 5.0, -1.0])),
            (1.3, 23.0, None),
        ];
        for (t, v, c) in samples {
            s.joint_speed.push((t, v));
            s.fastest_causes.push(c);
        }
        let m = over_limit_causes(&s, (1.0, 2.0), 21.0).unwrap();
        assert_eq!(m.samples, 2);
        assert_eq!(m.measured_radps, 23.0);
        assert_eq!(
            m.by_cause_radps,
            [("forward", 17.0), ("lateral", 0.5), ("vertical", 1.0), ("rotation", 4.0), ("foot", 0.0)]
        );
        assert_eq!(m.sum_radps(), 22.5);
        assert_eq!(over_limit_causes(&s, (1.0, 2.0), 25.0), None, "nothing over 25 rad/s there");
    }

    #[test]
    fn each_speed_bin_averages_its_fastest_samples() {
        // Speed 1 m/s for t < 1 s, then 3 m/s; the joint at 5-14 rad/s, forward term = |dq|.
        let mut s = Series::default();
        for k in 0..20 {
            let t = 0.1 * k as f64;
            let v = if t < 1.0 { 5.0 + k as f64 } else { k as f64 - 5.0 };
            s.joint_speed.push((t, v));
            s.fastest_causes.push(Some([v as f32, 0.0, 0.0, 0.0, 0.0]));
        }
        let speed = [(0.0, 1.0), (1.0, 3.0)];
        let bins = fast_tail_causes_by_speed(&s, &speed, 0.0, 0.5, 0.8, 5);
        // Each bin has 10 samples at 5-14 rad/s; its 0.8 quantile (nearest rank, the 8th) is
        // 12, so the tail is 12, 13 and 14 in both.
        assert_eq!(bins.len(), 2);
        assert_eq!((bins[0].0, bins[1].0), (1.25, 3.25));
        for (_, m) in &bins {
            assert_eq!((m.samples, m.measured_radps, m.by_cause_radps[0].1), (3, 13.0, 13.0));
        }
        assert!(fast_tail_causes_by_speed(&s, &speed, 0.0, 0.5, 0.8, 11).is_empty(), "bins too thin");
    }

    #[test]
    fn a_sample_is_signed_along_its_joints_velocity() {
        // A level trunk running forward over a still rear foot turns the thigh back (+): a
        // thigh measured turning back is pushed by the forward term, one turning forward is not.
        let a1 = Robot::a1();
        let motion = LegMotion {
            r_base: Rotation3::identity(),
            v_base_world_mps: Vector3::new(4.0, 0.0, 0.0),
            omega_world_radps: Vector3::zeros(),
            v_foot_world_mps: Vector3::zeros(),
        };
        let mut a = A1State::default();
        for leg in 0..4 {
            for k in 0..3 {
                a.q[3 * leg + k] = bound_model::STAND_Q_RAD[k] as f32;
            }
        }
        let rr_thigh = 3 * Leg::RR.index() + 1;
        a.dq[rr_thigh] = 12.0;
        let back = signed_causes(&a1, &a, rr_thigh, &motion).unwrap();
        a.dq[rr_thigh] = -12.0;
        let forward = signed_causes(&a1, &a, rr_thigh, &motion).unwrap();
        assert!(back[0] > 10.0 && forward[0] < -10.0 && back[0] == -forward[0], "{back:?} {forward:?}");
        assert_eq!(&back[1..], &[0.0; 4]);
    }
}
