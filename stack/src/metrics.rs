//! What a run measured, from the truth and the estimate of each tick, and the
//! one definition of a fall.

use bound_types::bound::{SimTruth, StateEstimate};
use nalgebra::UnitQuaternion;

/// A trunk lower than this above the ground under it has fallen, m.
pub const FALLEN_HEIGHT_M: f64 = 0.15;
/// A trunk rolled or pitched more than this has fallen, rad.
pub const FALLEN_TILT_RAD: f64 = 1.0;

/// Why a truth counts as fallen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fall {
    TooLow { z_m: f64 },
    Tilted { roll_rad: f64, pitch_rad: f64 },
}

impl Fall {
    /// Whether the trunk of `truth` has fallen (see the thresholds above).
    pub fn of(truth: &SimTruth) -> Option<Fall> {
        Fall::of_pose(truth.p_world_m[2] - truth.ground_z_m, &crate::motion::truth_rotation(truth))
    }

    /// Whether a trunk `z_m` above the ground in orientation `rotation` (body to world) has
    /// fallen: the same thresholds for the truth and for an estimate.
    pub fn of_pose(z_m: f64, rotation: &UnitQuaternion<f64>) -> Option<Fall> {
        let (roll, pitch, _) = rotation.euler_angles();
        if z_m < FALLEN_HEIGHT_M {
            Some(Fall::TooLow { z_m })
        } else if roll.abs() > FALLEN_TILT_RAD || pitch.abs() > FALLEN_TILT_RAD {
            Some(Fall::Tilted { roll_rad: roll, pitch_rad: pitch })
        } else {
            None
        }
    }
}

/// What a run measured (see each accessor).
#[derive(Debug, Default, Clone)]
pub struct Metrics {
    /// Averages count from this time on, s.
    pub half_s: f64,
    /// Speed along the trunk's heading, m/s.
    speeds: Vec<f64>,
    yaw_rates: Vec<f64>,
    pitches: Vec<f64>,
    est_err: Vec<f64>,
    peak_fz: f64,
    pub fell_at: Option<f64>,
    /// Closest approach of any joint to its URDF limit while bounding, rad, and the joint.
    pub limit_margin: Option<(f64, usize)>,
    pub sim_s: f64,
}

fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        f64::NAN
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

impl Metrics {
    /// Metrics that start counting averages at `half_s`.
    pub fn from(half_s: f64) -> Metrics {
        Metrics { half_s, ..Default::default() }
    }

    /// Takes tick `t_s`'s truth and estimate; returns false once the robot has fallen.
    pub fn observe(&mut self, t_s: f64, truth: &SimTruth, est: &StateEstimate) -> bool {
        self.sim_s = t_s;
        if Fall::of(truth).is_some() {
            self.fell_at = Some(t_s);
            return false;
        }
        if t_s >= self.half_s {
            let (_, pitch, yaw) = crate::motion::truth_rotation(truth).euler_angles();
            let v = truth.v_world_mps;
            self.speeds.push(v[0] * yaw.cos() + v[1] * yaw.sin());
            self.yaw_rates.push(truth.omega_world_radps[2]);
            self.pitches.push(pitch);
            self.est_err.push(f64::from(est.v_world_mps[0]) - truth.v_world_mps[0]);
            self.peak_fz = truth.f_foot_world_n.iter().map(|f| f64::from(f[2])).fold(self.peak_fz, f64::max);
        }
        true
    }

    /// Takes the joint angles of a bounding tick against the URDF limits.
    pub fn joint_margins(&mut self, limits: &[(f64, f64)], q: &[f32; 12]) {
        for (i, (lo, hi)) in limits.iter().enumerate() {
            let margin = (f64::from(q[i]) - lo).min(hi - f64::from(q[i]));
            if self.limit_margin.is_none_or(|(m, _)| margin < m) {
                self.limit_margin = Some((margin, i));
            }
        }
    }

    /// Mean forward speed (along the trunk's heading) from `half_s` on, m/s (NaN before).
    pub fn mean_speed_mps(&self) -> f64 {
        mean(&self.speeds)
    }

    /// Mean yaw rate from `half_s` on, rad/s (NaN before).
    pub fn mean_yaw_rate_radps(&self) -> f64 {
        mean(&self.yaw_rates)
    }

    /// Half the peak-to-peak pitch from `half_s` on, rad.
    pub fn pitch_amplitude_rad(&self) -> f64 {
        if self.pitches.is_empty() {
            return f64::NAN;
        }
        let hi = self.pitches.iter().cloned().fold(f64::MIN, f64::max);
        let lo = self.pitches.iter().cloned().fold(f64::MAX, f64::min);
        (hi - lo) / 2.0
    }

    /// Largest vertical foot force from `half_s` on, N.
    pub fn peak_fz_n(&self) -> f64 {
        self.peak_fz
    }

    /// RMS and mean of the estimator's forward-velocity error from `half_s` on, m/s.
    pub fn estimator_vx_rmse_mps(&self) -> f64 {
        mean(&self.est_err.iter().map(|e| e * e).collect::<Vec<_>>()).sqrt()
    }

    pub fn estimator_vx_bias_mps(&self) -> f64 {
        mean(&self.est_err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fall_is_too_low_or_too_tilted() {
        let mut t = SimTruth { quat: [1.0, 0.0, 0.0, 0.0], p_world_m: [0.0, 0.0, 0.3], ..Default::default() };
        assert_eq!(Fall::of(&t), None);
        t.p_world_m[2] = 0.14;
        assert!(matches!(Fall::of(&t), Some(Fall::TooLow { .. })));
        t.ground_z_m = 0.05;
        t.p_world_m[2] = 0.18;
        assert!(matches!(Fall::of(&t), Some(Fall::TooLow { .. })), "0.13 m above a 5 cm step");
        t.p_world_m[2] = 0.3;
        let half = (FALLEN_TILT_RAD + 0.1) / 2.0;
        t.quat = [half.cos(), 0.0, half.sin(), 0.0];
        assert!(matches!(Fall::of(&t), Some(Fall::Tilted { .. })));
        let mut m = Metrics::from(0.0);
        assert!(!m.observe(1.5, &t, &StateEstimate::default()));
        assert_eq!(m.fell_at, Some(1.5));
    }
}
