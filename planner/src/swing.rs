//! Swing legs: Raibert footholds and cycloid trajectories (control.md).

use crate::config::PlannerConfig;
use crate::templates::Template;
use nalgebra::Vector3;
use std::f64::consts::{PI, TAU};

/// Progress along the swing, 0 to 1, and its derivative, at swing phase `s`:
/// the speed rises over the first `ramp` of the swing, holds, and falls over
/// the last `ramp`, each ramp a raised cosine (so the acceleration is
/// continuous and zero at lift-off and touchdown). `ramp = 0.5` is the
/// cycloid, 2πs - sin 2πs over 2π, whose peak speed is twice the mean;
/// smaller ramps lower the peak to 1/(1 - ramp) of the mean (ramp 0.25: 1.33),
/// for the same start, end and time. The authors' swing is the cycloid
/// (control.md); a foot that moves at the speed it needs for longer turns the
/// joints slower (issue 15: at 4 m/s the cycloid's peak needs 32 rad/s, an A1 gives 21).
pub fn progress(s: f64, ramp: f64) -> (f64, f64) {
    let s = s.clamp(0.0, 1.0);
    let a = ramp.clamp(MIN_RAMP, 0.5);
    // Peak speed (of progress per unit phase): the profile's area is 1.
    let peak = 1.0 / (1.0 - a);
    // Progress over one ramp of length a that rises as a raised cosine: a peak / 2.
    let ramp_up = |t: f64| peak * (t - a / PI * (PI * t / a).sin()) / 2.0;
    let speed_up = |t: f64| peak * (1.0 - (PI * t / a).cos()) / 2.0;
    if s < a {
        (ramp_up(s), speed_up(s))
    } else if s <= 1.0 - a {
        (ramp_up(a) + peak * (s - a), peak)
    } else {
        let left = 1.0 - s;
        (1.0 - ramp_up(left), speed_up(left))
    }
}

/// Ramps shorter than this are taken as this (a step in speed would need unbounded force).
const MIN_RAMP: f64 = 0.05;

/// Foot position and its derivative with respect to the swing phase `s`
/// (multiply by the phase rate for a velocity) from `start` to `end`, with
/// apex `height_m`: along the line by [`progress`] with `ramp`, and
/// z = start_z + Dz u + h (1 - cos 2πs)/2 on top.
pub fn swing_curve(
    start: &Vector3<f64>,
    end: &Vector3<f64>,
    height_m: f64,
    ramp: f64,
    s: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let s = s.clamp(0.0, 1.0);
    let d = end - start;
    let (u, du) = progress(s, ramp);
    let lift = height_m * (1.0 - (TAU * s).cos()) / 2.0;
    let dlift = height_m * TAU * (TAU * s).sin() / 2.0;
    (start + d * u + Vector3::new(0.0, 0.0, lift), d * du + Vector3::new(0.0, 0.0, dlift))
}

/// The authors' cycloid: [`swing_curve`] with ramps of half the swing.
pub fn cycloid(start: &Vector3<f64>, end: &Vector3<f64>, height_m: f64, s: f64) -> (Vector3<f64>, Vector3<f64>) {
    swing_curve(start, end, height_m, CYCLOID_RAMP, s)
}

/// The ramp fraction at which [`progress`] is the cycloid.
pub const CYCLOID_RAMP: f64 = 0.5;

/// The Raibert foothold offset from the hip along one axis, unitree_guide form:
/// v (1 - phase) T_sw + v T_st / 2 + k (v - v_des).
pub fn raibert_step(v: f64, v_des: f64, swing_phase: f64, t_swing: f64, t_stance: f64, k: f64) -> f64 {
    v * (1.0 - swing_phase) * t_swing + v * t_stance / 2.0 + k * (v - v_des)
}

/// How far ahead of a hip `height_m` above a foot's centre a leg of `leg_length_m`
/// (hip to foot centre) reaches, m: √(L² − h²), 0 when it cannot reach down at all.
pub fn reach_ahead_m(leg_length_m: f64, height_m: f64) -> f64 {
    (leg_length_m.powi(2) - height_m.powi(2)).max(0.0).sqrt()
}

/// The authors' high-speed foothold offsets: (forward extension, lateral
/// move toward the body centre line; negative moves outward) for a front or rear foot.
/// The rear feet also move back by `rear_foothold_back_m` (ours), on the same speed ramp as
/// the lateral moves.
pub fn high_speed_offsets(cfg: &PlannerConfig, v_mps: f64, front: bool) -> (f64, f64) {
    let extend =
        ((v_mps - cfg.foothold_extend_from_mps) * cfg.foothold_extend_per_mps).clamp(0.0, cfg.foothold_extend_max_m);
    let span = (cfg.feet_spread_full_mps - cfg.feet_spread_from_mps).max(1e-9);
    let share = ((v_mps - cfg.feet_spread_from_mps) / span).clamp(0.0, 1.0);
    if front {
        (extend, share * cfg.front_inward_max_m)
    } else {
        (extend - share * cfg.rear_foothold_back_m, -share * cfg.rear_outward_max_m)
    }
}

/// How far below the expected ground a swing of `template` ends at forward speed `v_mps`, m:
/// none of `touchdown_depth_m` up to `touchdown_depth_from_mps`, all of it from
/// `touchdown_depth_full_mps`, linear between (the feet lag their swing curves more, the
/// faster they swing); none for a template outside `touchdown_depth_templates`.
pub fn touchdown_depth_m(cfg: &PlannerConfig, template: Template, v_mps: f64) -> f64 {
    if !cfg.touchdown_depth_templates.contains(&template) {
        return 0.0;
    }
    let (from, full) = (cfg.touchdown_depth_from_mps, cfg.touchdown_depth_full_mps);
    // from <= full (checked with the config); from == full is a step.
    let share = if v_mps >= full {
        1.0
    } else if v_mps <= from {
        0.0
    } else {
        (v_mps - from) / (full - from)
    };
    share * cfg.touchdown_depth_m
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
    fn a_half_ramp_is_the_cycloid_and_shorter_ramps_lower_the_peak() {
        for i in 0..=200 {
            let s = i as f64 / 200.0;
            let (u, du) = progress(s, CYCLOID_RAMP);
            let cyc = (TAU * s - (TAU * s).sin()) / TAU;
            assert!((u - cyc).abs() < 1e-12 && (du - (1.0 - (TAU * s).cos())).abs() < 1e-12, "s {s}");
        }
        for ramp in [0.1, 0.25, 0.4] {
            let (u0, d0) = progress(0.0, ramp);
            let (u1, d1) = progress(1.0, ramp);
            assert!(u0.abs() < 1e-12 && (u1 - 1.0).abs() < 1e-12 && d0.abs() < 1e-12 && d1.abs() < 1e-12);
            let peak = (0..=1000).map(|i| progress(i as f64 / 1000.0, ramp).1).fold(0.0, f64::max);
            assert!((peak - 1.0 / (1.0 - ramp)).abs() < 1e-9, "ramp {ramp}: peak {peak}");
            let mut last = 0.0;
            for i in 1..1000 {
                let s = i as f64 / 1000.0;
                let (u, du) = progress(s, ramp);
                assert!(u >= last, "progress never goes back");
                last = u;
                let h = 1e-6;
                let fd = (progress(s + h, ramp).0 - progress(s - h, ramp).0) / (2.0 * h);
                assert!((du - fd).abs() < 1e-5, "ramp {ramp} s {s}: {du} vs {fd}");
            }
        }
    }

    #[test]
    fn the_touchdown_depth_ramps_in_with_speed() {
        let cfg = PlannerConfig {
            touchdown_depth_m: 0.01,
            touchdown_depth_from_mps: 2.0,
            touchdown_depth_full_mps: 3.0,
            touchdown_depth_templates: vec![Template::Lip],
            ..PlannerConfig::defaults()
        };
        let lip = |cfg: &PlannerConfig, v: f64| touchdown_depth_m(cfg, Template::Lip, v);
        assert_eq!(lip(&cfg, 0.0), 0.0);
        assert_eq!(lip(&cfg, 2.0), 0.0, "none at the ramp's start");
        assert!((lip(&cfg, 2.5) - 0.005).abs() < 1e-12, "half way: half of it");
        assert_eq!(lip(&cfg, 3.0), 0.01);
        assert_eq!(lip(&cfg, 5.0), 0.01, "no more past the ramp");
        for other in [Template::Slip, Template::Com] {
            assert_eq!(touchdown_depth_m(&cfg, other, 4.0), 0.0, "{other:?} is not in the list");
        }
        let step = PlannerConfig { touchdown_depth_from_mps: 3.0, ..cfg };
        assert_eq!((lip(&step, 2.99), lip(&step, 3.0)), (0.0, 0.01), "a step");
    }

    #[test]
    fn high_speed_offsets_follow_control_md() {
        let cfg = PlannerConfig::defaults();
        assert_eq!(high_speed_offsets(&cfg, 1.0, true), (0.0, 0.0));
        let (fwd, inward) = high_speed_offsets(&cfg, 3.0, true);
        assert!((fwd - 0.05).abs() < 1e-12 && (inward - 0.025).abs() < 1e-12);
        assert!((high_speed_offsets(&cfg, 6.0, false).0 - 0.1).abs() < 1e-12, "extension capped at 0.1 m");
        assert!((high_speed_offsets(&cfg, 4.0, false).1 + 0.03).abs() < 1e-12, "rear feet outward");
        let back = PlannerConfig { rear_foothold_back_m: 0.06, ..PlannerConfig::defaults() };
        assert_eq!(high_speed_offsets(&back, 1.0, false), (0.0, 0.0), "not at low speed");
        assert!((high_speed_offsets(&back, 2.25, false).0 - (0.0125 - 0.03)).abs() < 1e-12, "half way: half back");
        assert!((high_speed_offsets(&back, 4.0, false).0 - (0.1 - 0.06)).abs() < 1e-12);
        assert_eq!(high_speed_offsets(&back, 4.0, true), high_speed_offsets(&cfg, 4.0, true), "front as before");
    }

    #[test]
    fn a_leg_reaches_ahead_as_far_as_its_length_allows() {
        assert!((reach_ahead_m(0.32, 0.28) - (0.32f64 * 0.32 - 0.28 * 0.28).sqrt()).abs() < 1e-15);
        assert_eq!(reach_ahead_m(0.32, 0.32), 0.0, "straight down: nothing ahead");
        assert_eq!(reach_ahead_m(0.32, 0.40), 0.0, "a hip too high reaches nowhere");
        assert!((reach_ahead_m(0.5, 0.3) - 0.4).abs() < 1e-12);
    }
}
