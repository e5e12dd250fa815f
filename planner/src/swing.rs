//! Swing legs: Raibert footholds and cycloid trajectories (control.md).

use crate::config::PlannerConfig;
use nalgebra::Vector3;
use std::f64::consts::TAU;

/// Foot position and its derivative with respect to the swing phase `s`
/// (multiply by the phase rate for a velocity) on a cycloid from `start` to
/// `end` with apex `height_m`: xy = start + D (2πs - sin 2πs)/2π,
/// z = start_z + Dz s + h (1 - cos 2πs)/2.
pub fn cycloid(start: &Vector3<f64>, end: &Vector3<f64>, height_m: f64, s: f64) -> (Vector3<f64>, Vector3<f64>) {
    let s = s.clamp(0.0, 1.0);
    let d = end - start;
    let u = (TAU * s - (TAU * s).sin()) / TAU;
    let du = 1.0 - (TAU * s).cos();
    let p = Vector3::new(
        start.x + d.x * u,
        start.y + d.y * u,
        start.z + d.z * u + height_m * (1.0 - (TAU * s).cos()) / 2.0,
    );
    let v = Vector3::new(d.x * du, d.y * du, d.z * du + height_m * TAU * (TAU * s).sin() / 2.0);
    (p, v)
}

/// The Raibert foothold offset from the hip along one axis, unitree_guide form:
/// v (1 - phase) T_sw + v T_st / 2 + k (v - v_des).
pub fn raibert_step(v: f64, v_des: f64, swing_phase: f64, t_swing: f64, t_stance: f64, k: f64) -> f64 {
    v * (1.0 - swing_phase) * t_swing + v * t_stance / 2.0 + k * (v - v_des)
}

/// The authors' high-speed foothold offsets: (forward extension, lateral
/// move toward the body centre line; negative moves outward) for a front or rear foot.
pub fn high_speed_offsets(cfg: &PlannerConfig, v_mps: f64, front: bool) -> (f64, f64) {
    let forward =
        ((v_mps - cfg.foothold_extend_from_mps) * cfg.foothold_extend_per_mps).clamp(0.0, cfg.foothold_extend_max_m);
    let span = (cfg.feet_spread_full_mps - cfg.feet_spread_from_mps).max(1e-9);
    let share = ((v_mps - cfg.feet_spread_from_mps) / span).clamp(0.0, 1.0);
    let lateral = if front { share * cfg.front_inward_max_m } else { -share * cfg.rear_outward_max_m };
    (forward, lateral)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycloid_starts_ends_and_peaks_where_it_should() {
        let (a, b) = (Vector3::new(0.1, 0.2, 0.0), Vector3::new(0.3, 0.1, 0.0));
        let (p0, v0) = cycloid(&a, &b, 0.08, 0.0);
        let (p1, v1) = cycloid(&a, &b, 0.08, 1.0);
        let (pm, _) = cycloid(&a, &b, 0.08, 0.5);
        assert!((p0 - a).norm() < 1e-12 && (p1 - b).norm() < 1e-12);
        assert!(v0.norm() < 1e-12 && v1.norm() < 1e-9, "lift-off and touchdown at rest");
        assert!((pm.z - 0.08).abs() < 1e-12 && (pm.x - 0.2).abs() < 1e-12);
        for i in 1..100 {
            let s = i as f64 / 100.0;
            let h = 1e-6;
            let fd = (cycloid(&a, &b, 0.08, s + h).0 - cycloid(&a, &b, 0.08, s - h).0) / (2.0 * h);
            assert!((cycloid(&a, &b, 0.08, s).1 - fd).norm() < 1e-6);
        }
    }

    #[test]
    fn high_speed_offsets_follow_control_md() {
        let cfg = PlannerConfig::defaults();
        assert_eq!(high_speed_offsets(&cfg, 1.0, true), (0.0, 0.0));
        let (fwd, inward) = high_speed_offsets(&cfg, 3.0, true);
        assert!((fwd - 0.05).abs() < 1e-12 && (inward - 0.025).abs() < 1e-12);
        assert!((high_speed_offsets(&cfg, 6.0, false).0 - 0.1).abs() < 1e-12, "extension capped at 0.1 m");
        assert!((high_speed_offsets(&cfg, 4.0, false).1 + 0.03).abs() < 1e-12, "rear feet outward");
    }
}
