//! Stance hip references: CoM driving, LIP (eq 2) and SLIP (eq 3).

use crate::config::{LipVariant, PlannerConfig};

/// Which template drives the stance hips (the `user_command_t.TEMPLATE_*` values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Template {
    Com,
    Lip,
    Slip,
}

impl Template {
    pub fn from_id(id: i8) -> Option<Template> {
        match id {
            0 => Some(Template::Com),
            1 => Some(Template::Lip),
            2 => Some(Template::Slip),
            _ => None,
        }
    }

    pub fn id(self) -> i8 {
        match self {
            Template::Com => 0,
            Template::Lip => 1,
            Template::Slip => 2,
        }
    }

    /// The template named `name` ("com", "lip", "slip": [`Template::name`]).
    pub fn from_name(name: &str) -> Option<Template> {
        [Template::Com, Template::Lip, Template::Slip].into_iter().find(|t| t.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self {
            Template::Com => "com",
            Template::Lip => "lip",
            Template::Slip => "slip",
        }
    }
}

/// The stance pair's state at touchdown, world frame (x forward).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touchdown {
    /// Hip centre x and its velocity at touchdown.
    pub hip_x_m: f64,
    pub hip_vx_mps: f64,
    /// Stance feet's mean x.
    pub foot_x_m: f64,
}

/// A hip reference along x (forward) and z (height).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HipRef {
    pub x_m: f64,
    pub vx_mps: f64,
    pub z_m: f64,
    pub vz_mps: f64,
}

/// LIP, eq 2, closed form: x(t) = x_F + (x0 - x_F) cosh(w t) + (v0 / w) sinh(w t), w = sqrt(k g / z).
pub fn lip(td: &Touchdown, t_s: f64, k: f64, g: f64, z_m: f64) -> HipRef {
    let w = (k * g / z_m).sqrt();
    let (ch, sh) = ((w * t_s).cosh(), (w * t_s).sinh());
    let dx = td.hip_x_m - td.foot_x_m;
    HipRef {
        x_m: td.foot_x_m + dx * ch + td.hip_vx_mps / w * sh,
        vx_mps: dx * w * sh + td.hip_vx_mps * ch,
        z_m,
        vz_mps: 0.0,
    }
}

/// The touchdown hip velocity for which eq 2's closed form covers `v_cmd * stance_s` in
/// `stance_s`: x(T) - x0 = (x0 - x_F)(cosh wT - 1) + (v0 / w) sinh wT = v_cmd T.
pub fn lip_velocity_for_command(td: &Touchdown, v_cmd_mps: f64, stance_s: f64, k: f64, g: f64, z_m: f64) -> f64 {
    let w = (k * g / z_m).sqrt();
    let dx = td.hip_x_m - td.foot_x_m;
    w * (v_cmd_mps * stance_s - dx * ((w * stance_s).cosh() - 1.0)) / (w * stance_s).sinh()
}

/// SLIP hip height, eq 3: z(t_s) = -(a0 + a1 v) sin(pi t_s / T_st) + (z0 + z1 v), with its rate;
/// `stance_s` is the stance's length T_st (the paper's T duty).
pub fn slip_height(cfg: &PlannerConfig, v_mps: f64, t_s: f64, stance_s: f64) -> (f64, f64) {
    let amp = cfg.slip_amp_m + cfg.slip_amp_per_mps * v_mps;
    let w = std::f64::consts::PI / stance_s;
    (-amp * (w * t_s).sin() + cfg.slip_z0_m + cfg.slip_z0_per_mps * v_mps, -amp * w * (w * t_s).cos())
}

/// The hip's height in `template`'s reference at lift-off, m (LIP and CoM driving hold
/// theirs; SLIP's returns to its eq 3 offset at the stance's end).
pub fn liftoff_hip_height_m(cfg: &PlannerConfig, template: Template, v_mps: f64, stance_s: f64) -> f64 {
    match template {
        Template::Com => cfg.com_hip_height_m,
        Template::Lip => cfg.lip_height_m,
        Template::Slip => slip_height(cfg, v_mps, stance_s, stance_s).0,
    }
}

/// The vertical acceleration beside the body PD that carries the trunk through the flights,
/// m/s²: in a bound each pair's stance must give the impulse of half a stride's weight,
/// m g T / 2, in T_st, so its mean force is m g T / (2 T_st), not m g. Without it the PD
/// makes up the difference from a height error, (T / (2 T_st) - 1) g / kp_z: 3.5 cm at the
/// authors' gait and kp_z 70, more when the stance shortens with speed (gait.rs).
pub fn flight_feedforward_mps2(g_mps2: f64, period_s: f64, stance_s: f64) -> f64 {
    g_mps2 * (stance_share(period_s, stance_s) - 1.0).max(0.0)
}

/// How much more than the stride's mean a pair's stance must push in a bound, where each
/// pair stands `stance_s` of a `period_s` stride: T / (2 T_st) (1 with no flights).
pub fn stance_share(period_s: f64, stance_s: f64) -> f64 {
    (period_s / (2.0 * stance_s)).max(1.0)
}

/// Where a stance pair is in time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceTime {
    /// Since the pair's actual touchdown (contact), s: drives the horizontal reference,
    /// which starts from the touchdown state. A pair landing late must not find its
    /// target already `v late` ahead of it.
    pub since_touchdown_s: f64,
    /// Into the scheduled stance, s: eq 3's t_s, the SLIP height profile over the stance.
    pub scheduled_s: f64,
    /// The scheduled stance's length, s (`period_s * duty`, or shorter at speed: gait.rs).
    pub stance_s: f64,
}

/// The hip reference of `template` at `t` into stance.
///
/// Horizontal: LIP (paper variant) follows eq 2; the others start from the
/// touchdown hip and integrate the commanded speed, clamped (authors) to a
/// band around the measured hip. `hip_x_now` is the measured hip x.
#[allow(clippy::too_many_arguments)]
pub fn hip_reference(
    cfg: &PlannerConfig,
    template: Template,
    td: &Touchdown,
    t: StanceTime,
    v_cmd_mps: f64,
    v_com_mps: f64,
    hip_x_now_m: f64,
    g: f64,
) -> HipRef {
    let integrate = |clamp: f64| {
        let x = (td.hip_x_m + v_cmd_mps * t.since_touchdown_s).clamp(hip_x_now_m - clamp, hip_x_now_m + clamp);
        (x, v_cmd_mps)
    };
    match template {
        Template::Com => {
            let (x, vx) = integrate(cfg.hip_clamp_m);
            HipRef { x_m: x, vx_mps: vx, z_m: cfg.com_hip_height_m, vz_mps: 0.0 }
        }
        Template::Lip => match cfg.lip_variant {
            LipVariant::Paper => lip(td, t.since_touchdown_s, cfg.lip_k, g, cfg.lip_height_m),
            LipVariant::Command => {
                let v0 = lip_velocity_for_command(td, v_cmd_mps, t.stance_s, cfg.lip_k, g, cfg.lip_height_m);
                let r = lip(&Touchdown { hip_vx_mps: v0, ..*td }, t.since_touchdown_s, cfg.lip_k, g, cfg.lip_height_m);
                let clamp = cfg.hip_clamp_m;
                HipRef { x_m: r.x_m.clamp(hip_x_now_m - clamp, hip_x_now_m + clamp), ..r }
            }
            LipVariant::Authors => {
                let (x, vx) = integrate(cfg.hip_clamp_m);
                HipRef { x_m: x, vx_mps: vx, z_m: cfg.lip_height_m, vz_mps: 0.0 }
            }
        },
        Template::Slip => {
            let (x, vx) = integrate(cfg.hip_clamp_m + cfg.slip_clamp_per_mps * v_com_mps.abs());
            let (z, vz) = slip_height(cfg, v_com_mps, t.scheduled_s, t.stance_s);
            HipRef { x_m: x, vx_mps: vx, z_m: z, vz_mps: vz }
        }
    }
}

/// The authors' cosine pitch reference (control.md), rad, `t_s` since the last front touchdown,
/// its mean (nose-up, -0.05 v below 2 m/s, -0.1 - 0.01 (v - 2) above) scaled by `mean_scale`
/// (1: the authors'; 0: the same cosine about level), its amplitude (0.05 + 0.015 v below
/// 2 m/s, 0.08 + 0.03 (v - 2) above) by `shape.amplitude_scale` (1: the authors'; 0: no
/// oscillation), its phase moved later by `shape.phase_shift_rad` (0: the authors').
pub fn cosine_pitch(v_mps: f64, t_s: f64, period_s: f64, shape: PitchShape) -> f64 {
    let w = std::f64::consts::TAU / period_s;
    let (mean, amplitude, lag) = cosine_pitch_terms(v_mps);
    shape.mean_scale * mean + shape.amplitude_scale * amplitude * (w * t_s - lag - shape.phase_shift_rad).cos()
}

/// How the cosine pitch reference departs from the authors' (all three 1, 1, 0 for theirs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PitchShape {
    pub mean_scale: f64,
    pub amplitude_scale: f64,
    /// Rad of the stride, later.
    pub phase_shift_rad: f64,
}

/// The authors' cosine pitch reference's mean and amplitude, rad, and its lag behind the
/// front touchdown, rad of the stride, at `v_mps`.
fn cosine_pitch_terms(v_mps: f64) -> (f64, f64, f64) {
    if v_mps < 2.0 {
        (-0.05 * v_mps, 0.05 + 0.015 * v_mps, std::f64::consts::PI / (15.0 - 6.5 * v_mps))
    } else {
        let e = v_mps - 2.0;
        (-0.1 - 0.01 * e, 0.08 + 0.03 * e, std::f64::consts::PI / (2.0 - 0.1 * e))
    }
}

/// How far a hip `x_body_m` ahead of the CoM (body frame) sits above it when the trunk holds
/// the cosine pitch reference's mean, m: -x sin θ (θ > 0 nose down). With the authors' nose-up
/// mean, front hips sit higher than the CoM and rear hips lower; a hip template that asks
/// both pairs for the same height asks for a pose the pitch reference does not allow.
pub fn pitch_mean_hip_rise_m(v_mps: f64, mean_scale: f64, x_body_m: f64) -> f64 {
    -x_body_m * (mean_scale * cosine_pitch_terms(v_mps).0).sin()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The authors' reference times `mean_scale` and `amplitude_scale`, at their phase.
    fn scaled(mean_scale: f64, amplitude_scale: f64) -> PitchShape {
        PitchShape { mean_scale, amplitude_scale, phase_shift_rad: 0.0 }
    }

    /// The closed form against a fine RK4 integration of eq 2.
    #[test]
    fn lip_closed_form_solves_eq_2() {
        let (k, g, z) = (1.0, 9.81, 0.28);
        let td = Touchdown { hip_x_m: -0.04, hip_vx_mps: 1.2, foot_x_m: 0.01 };
        let accel = |x: f64| k * g / z * (x - td.foot_x_m);
        let (mut x, mut v) = (td.hip_x_m, td.hip_vx_mps);
        let h: f64 = 1e-5;
        let steps = (0.104 / h).round() as usize;
        for i in 0..=steps {
            let t = i as f64 * h;
            if i % 1000 == 0 {
                let r = lip(&td, t, k, g, z);
                assert!((r.x_m - x).abs() < 1e-9 && (r.vx_mps - v).abs() < 1e-8, "t {t}: {r:?} vs {x} {v}");
            }
            let (k1x, k1v) = (v, accel(x));
            let (k2x, k2v) = (v + 0.5 * h * k1v, accel(x + 0.5 * h * k1x));
            let (k3x, k3v) = (v + 0.5 * h * k2v, accel(x + 0.5 * h * k2x));
            let (k4x, k4v) = (v + h * k3v, accel(x + h * k3x));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
    }

    /// The command variant is eq 2 (same closed form) and averages the commanded speed.
    #[test]
    fn lip_command_variant_covers_the_commanded_distance_over_a_stance() {
        let cfg = PlannerConfig { lip_variant: LipVariant::Command, hip_clamp_m: 1.0, ..PlannerConfig::defaults() };
        let stance_s = cfg.period_s * cfg.duty;
        for (foot_ahead_m, v_cmd) in [(0.05, 1.0), (0.1, 3.0), (-0.02, 0.5)] {
            let td = Touchdown { hip_x_m: 0.0, hip_vx_mps: 0.3, foot_x_m: foot_ahead_m };
            let at_t = |t_s: f64| {
                let when = StanceTime { since_touchdown_s: t_s, scheduled_s: t_s, stance_s: cfg.period_s * cfg.duty };
                hip_reference(&cfg, Template::Lip, &td, when, v_cmd, v_cmd, 0.0, 9.81)
            };
            let end = at_t(stance_s);
            assert!((end.x_m - v_cmd * stance_s).abs() < 1e-9, "covers {} of {}", end.x_m, v_cmd * stance_s);
            // Eq 2 holds along the way: x'' = (k g / z)(x - x_F), checked by finite differences.
            let (h, t) = (1e-4, 0.05);
            let acc = (at_t(t + h).x_m - 2.0 * at_t(t).x_m + at_t(t - h).x_m) / (h * h);
            let w2 = cfg.lip_k * 9.81 / cfg.lip_height_m;
            assert!((acc - w2 * (at_t(t).x_m - foot_ahead_m)).abs() < 1e-3 * w2, "x'' {acc}");
        }
    }

    #[test]
    fn the_cosine_pitch_means_the_authors_offset_times_its_scale() {
        let mean = |v: f64, scale: f64| {
            let n = 1000;
            (0..n).map(|k| cosine_pitch(v, 0.26 * k as f64 / n as f64, 0.26, scaled(scale, 1.0))).sum::<f64>()
                / n as f64
        };
        for (v, authors) in [(1.0, -0.05), (3.0, -0.11), (4.0, -0.12)] {
            assert!((mean(v, 1.0) - authors).abs() < 1e-9, "{v}: {}", mean(v, 1.0));
            assert!(mean(v, 0.0).abs() < 1e-9, "about level: {}", mean(v, 0.0));
            assert!((mean(v, 0.5) - authors / 2.0).abs() < 1e-9);
        }
        // The oscillation itself is the authors' whatever the scale.
        let swing = |scale: f64| {
            cosine_pitch(3.0, 0.05, 0.26, scaled(scale, 1.0)) - cosine_pitch(3.0, 0.0, 0.26, scaled(scale, 1.0))
        };
        assert!((swing(1.0) - swing(0.0)).abs() < 1e-12);
        // The amplitude's scale: 0 leaves the mean alone, 0.5 halves the deviation from it.
        for t in [0.0, 0.05, 0.1, 0.2] {
            let mean_4 = -0.12;
            assert!((cosine_pitch(4.0, t, 0.26, scaled(1.0, 0.0)) - mean_4).abs() < 1e-12);
            let full = cosine_pitch(4.0, t, 0.26, scaled(1.0, 1.0)) - mean_4;
            assert!((cosine_pitch(4.0, t, 0.26, scaled(1.0, 0.5)) - mean_4 - full / 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn a_phase_shift_moves_the_cosine_later_by_that_much_of_the_stride() {
        let authors = scaled(1.0, 1.0);
        let quarter = PitchShape { phase_shift_rad: std::f64::consts::FRAC_PI_2, ..authors };
        for t in [0.0, 0.03, 0.1, 0.2] {
            // A quarter stride later: the shifted reference at t + T/4 is the authors' at t.
            let later = cosine_pitch(4.0, t + 0.065, 0.26, quarter);
            assert!((later - cosine_pitch(4.0, t, 0.26, authors)).abs() < 1e-12, "t {t}");
            // Half a stride of shift mirrors the oscillation about the mean.
            let half = PitchShape { phase_shift_rad: std::f64::consts::PI, ..authors };
            let mean_4 = -0.12;
            let mirrored = cosine_pitch(4.0, t, 0.26, half) - mean_4;
            assert!((mirrored + (cosine_pitch(4.0, t, 0.26, authors) - mean_4)).abs() < 1e-12, "t {t}");
        }
    }

    #[test]
    fn the_pitch_means_hip_rise_is_front_up_rear_down_by_the_mean() {
        // 3 m/s: the authors' mean is -0.11 rad (nose up).
        let front = pitch_mean_hip_rise_m(3.0, 1.0, 0.18);
        assert!((front - 0.18 * 0.11f64.sin()).abs() < 1e-12, "{front}");
        assert!((pitch_mean_hip_rise_m(3.0, 1.0, -0.18) + front).abs() < 1e-12);
        assert_eq!(pitch_mean_hip_rise_m(3.0, 0.0, 0.18), 0.0);
    }

    #[test]
    fn the_flight_feedforward_balances_half_a_strides_weight_over_the_stance() {
        // Authors' gait: 0.104 s stance per 0.13 s half stride: a quarter of g more.
        assert!((flight_feedforward_mps2(9.81, 0.26, 0.104) - 0.25 * 9.81).abs() < 1e-12);
        // Impulse over the stance equals the weight over half the stride, whatever the stance.
        for stance_s in [0.06, 0.075, 0.104, 0.13] {
            let impulse = (9.81 + flight_feedforward_mps2(9.81, 0.26, stance_s)) * stance_s;
            assert!((impulse - 9.81 * 0.13).abs() < 1e-12, "{stance_s}");
        }
        // A stance as long as half the stride (no flight) needs none, nor does a longer one.
        assert_eq!(flight_feedforward_mps2(9.81, 0.26, 0.13), 0.0);
        assert_eq!(flight_feedforward_mps2(9.81, 0.26, 0.2), 0.0);
    }

    #[test]
    fn slip_height_is_eq_3() {
        // The authors' offset, -0.01 m per m/s (for a motor whose torque falls with speed the
        // offset is flat: config/bound.toml [planner.falling_torque]).
        let cfg = PlannerConfig::defaults_for_motor(bound_model::motor::ActuatorModel::Gazebo);
        for v in [0.0, 1.0, 2.5, 4.0] {
            for i in 0..=10 {
                let t = 0.104 * i as f64 / 10.0;
                let (z, vz) = slip_height(&cfg, v, t, STANCE_S);
                let eq3 = -(0.01 + 0.0025 * v) * (std::f64::consts::PI / (0.26 * 0.4) * t).sin() + (0.3 - 0.01 * v);
                assert!((z - eq3).abs() < 1e-12);
                let h = 1e-6;
                let fd =
                    (slip_height(&cfg, v, t + h, STANCE_S).0 - slip_height(&cfg, v, t - h, STANCE_S).0) / (2.0 * h);
                assert!((vz - fd).abs() < 1e-6);
            }
            // The hip dips at mid-stance and returns at lift-off.
            let z = |t: f64, st: f64| slip_height(&cfg, v, t, st).0;
            assert!(z(0.052, STANCE_S) < z(0.0, STANCE_S));
            assert!((z(0.104, STANCE_S) - z(0.0, STANCE_S)).abs() < 1e-12);
            // A shorter stance (gait.rs, at speed) runs the same dip in its own time.
            assert!((z(0.035, 0.07) - z(0.052, STANCE_S)).abs() < 1e-12);
            assert!((z(0.07, 0.07) - z(0.0, STANCE_S)).abs() < 1e-12);
        }
    }

    /// The authors' stance, 0.104 s.
    const STANCE_S: f64 = 0.26 * 0.4;

    fn at(t_s: f64) -> StanceTime {
        StanceTime { since_touchdown_s: t_s, scheduled_s: t_s, stance_s: STANCE_S }
    }

    #[test]
    fn the_horizontal_reference_counts_from_the_actual_touchdown() {
        let cfg = PlannerConfig::defaults();
        let td = Touchdown { hip_x_m: 1.0, hip_vx_mps: 1.0, foot_x_m: 1.0 };
        // Landed 30 ms late: 30 ms into the scheduled stance, 0 since contact.
        let late = StanceTime { since_touchdown_s: 0.0, scheduled_s: 0.03, stance_s: STANCE_S };
        let r = hip_reference(&cfg, Template::Slip, &td, late, 2.0, 2.0, 1.0, 9.81);
        assert_eq!(r.x_m, 1.0, "the target starts at the touchdown hip");
        assert_eq!(r.z_m, slip_height(&cfg, 2.0, 0.03, STANCE_S).0, "the height profile keeps the schedule");
    }

    #[test]
    fn com_driving_moves_straight_at_the_commanded_speed_within_the_clamp() {
        let cfg = PlannerConfig::defaults();
        let td = Touchdown { hip_x_m: 1.0, hip_vx_mps: 0.5, foot_x_m: 1.0 };
        let r = hip_reference(&cfg, Template::Com, &td, at(0.05), 1.0, 0.9, 1.04, 9.81);
        assert_eq!((r.x_m, r.vx_mps, r.z_m, r.vz_mps), (1.05, 1.0, 0.28, 0.0));
        let clamped = hip_reference(&cfg, Template::Com, &td, at(0.1), 1.0, 0.9, 1.0, 9.81);
        assert!((clamped.x_m - 1.05).abs() < 1e-12, "clamped to measured + 0.05");
    }
}
