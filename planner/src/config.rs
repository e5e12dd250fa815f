//! The `[planner]` section of config/bound.toml (defaults and sources are there).

use serde::Deserialize;

#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum LipVariant {
    /// Closed form of eq 2 from the touchdown state, constant height.
    Paper,
    /// The authors' code: constant `lip_height_m`, horizontal target integrating the command.
    Authors,
    /// Eq 2 through the stance foot from the touchdown hip, with the initial velocity
    /// chosen so that the hip covers `v_cmd * T_stance` over the stance: the pendulum's
    /// shape (decelerate over the foot, accelerate past it) with the command as its speed.
    Command,
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PitchReference {
    /// No pitch term in the body PD: the torso pitches freely.
    Free,
    /// The authors' cosine reference at the stride frequency.
    Cosine,
}

/// Which pairs' hip templates rise or sink by where the cosine pitch's mean puts those hips
/// relative to the CoM (`templates::pitch_mean_hip_rise_m`).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum HipHeightWithPitch {
    /// Both pairs' templates at the same height (the authors').
    Off,
    /// The front pair's template raised by the nose-up mean; the rear's as the authors'.
    Front,
    /// The front pair's raised and the rear pair's lowered.
    Both,
}

/// Which body PD gains CoM driving uses over a stance.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum StanceGains {
    /// Early gains up to `late_stance_phase`, late gains after it, as LIP and SLIP.
    Phased,
    /// The late gains over the whole stance (the authors' CoM-driving state).
    Late,
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum InertiaSource {
    Urdf,
    UnitreeGuide,
}

/// Which motor curve bounds the QP's joint torques (`[planner] qp_torque_curve`).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum TorqueCurve {
    /// No torque rows (the authors' QP).
    Off,
    /// The simulated motors' curve, `[sim] actuator`.
    Sim,
    Gazebo,
    Linear,
    None,
}

/// Which motor curve the gait is planned for (`[planner] gait_motor`).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum GaitMotor {
    /// The simulated motors' curve, `[sim] actuator`.
    Sim,
    Gazebo,
    Linear,
    None,
}

/// The `[planner]` settings that take other values when the gait's motor gives less driving
/// torque the faster it turns (`[planner.falling_torque]`; the `linear` curve).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FallingTorque {
    pub slip_z0_per_mps: f64,
    pub period_sweep_max_m: f64,
    /// The speed loop's bound for SLIP, m/s (LIP keeps `speed_trim_max_mps`).
    pub slip_speed_trim_max_mps: f64,
    pub slip_swing_height_m: f64,
}

/// The share of its effort limit a motor still drives with at half its velocity limit, below
/// which its torque is taken to fall with speed (`linear`: 0.5; `gazebo` and `none`: 1).
const FALLING_TORQUE_SHARE_AT_HALF_SPEED: f64 = 0.99;

/// Whether `model`'s driving torque falls with joint speed (within the velocity limit).
pub fn torque_falls_with_speed(model: bound_model::motor::ActuatorModel) -> bool {
    let (effort_nm, velocity_radps) = (1.0, 1.0);
    bound_model::motor::driving_limit_nm(model, 0.5 * velocity_radps, effort_nm, velocity_radps)
        < FALLING_TORQUE_SHARE_AT_HALF_SPEED * effort_nm
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    pub rate_hz: f64,
    /// Gravity, m/s²: `[sim] gravity_mps2`.
    #[serde(skip)]
    pub gravity_mps2: f64,
    pub max_speed_mps: f64,
    pub max_lateral_speed_mps: f64,
    pub max_yaw_rate_radps: f64,
    pub body_height_range_m: [f64; 2],
    /// Command shaping ([`crate::command_shaping`]): the shaped forward speed's largest
    /// acceleration, m/s², and jerk, m/s³; the shaped yaw rate's, rad/s² and rad/s³.
    pub command_accel_mps2: f64,
    pub command_jerk_mps3: f64,
    pub command_yaw_accel_radps2: f64,
    pub command_yaw_jerk_radps3: f64,
    pub period_s: f64,
    pub duty: f64,
    /// The rear pair's stance fraction (the front's: `duty`).
    pub rear_duty: f64,
    pub offsets: [f64; 4],
    pub stance_sweep_max_m: f64,
    pub rear_stance_sweep_max_m: f64,
    pub stance_min_s: f64,
    /// The longest hip travel over a stance foot the stride period allows, m: above the speed at
    /// which the pair with the longer duty would sweep farther, the period shortens, duty and
    /// offsets kept ([`crate::gait`]); 0: the period is fixed.
    pub period_sweep_max_m: f64,
    /// The shortest stride period, s.
    pub period_min_s: f64,
    /// The templates whose stride period follows the speed (`period_sweep_max_m`).
    pub period_templates: Vec<crate::templates::Template>,
    pub gait_speed_rate_mps2: f64,
    /// The forward speed loop ([`crate::speed_trim`]): integral gain, 1/s (0: off), and bound, m/s.
    pub speed_trim_gain_per_s: f64,
    pub speed_trim_max_mps: f64,
    pub early_touchdown_phase: f64,
    pub contact_threshold: f64,
    pub late_touchdown_phase: f64,
    pub late_touchdown_reach_mps: f64,
    pub late_touchdown_reach_max_m: f64,
    /// A late leg keeps the foothold its swing aimed at on schedule (else it follows the hip).
    pub late_touchdown_holds_foothold: bool,
    /// How far below the expected ground each swing ends, m (a foot lagging its curve lands on
    /// schedule); 0: on the ground. On a speed ramp ([`crate::swing::touchdown_depth_m`]).
    pub touchdown_depth_m: f64,
    /// None of `touchdown_depth_m` up to this forward speed, m/s ...
    pub touchdown_depth_from_mps: f64,
    /// ... all of it from this one, linear between.
    pub touchdown_depth_full_mps: f64,
    /// The templates whose swings end below the ground (the rest end on it).
    pub touchdown_depth_templates: Vec<crate::templates::Template>,
    pub flight_feedforward: bool,
    pub com_hip_height_m: f64,
    pub lip_k: f64,
    pub lip_variant: LipVariant,
    pub com_rigid_translation: bool,
    pub com_velocity_clamp_mps: [f64; 2],
    pub com_stance_gains: StanceGains,
    pub lip_height_m: f64,
    pub slip_amp_m: f64,
    pub slip_amp_per_mps: f64,
    pub slip_z0_m: f64,
    pub slip_z0_per_mps: f64,
    /// The motor curve the gait is planned for ("sim": `[sim] actuator`).
    pub gait_motor: GaitMotor,
    /// What replaces `slip_z0_per_mps`, `period_sweep_max_m`, `slip_swing_height_m` and SLIP's
    /// speed-loop bound when that motor's torque falls with speed ([`torque_falls_with_speed`]).
    pub falling_torque: FallingTorque,
    /// SLIP's speed-loop bound, m/s, where it is not `speed_trim_max_mps` (resolved from
    /// `falling_torque`); see [`PlannerConfig::speed_trim_max_for`].
    #[serde(skip)]
    pub slip_speed_trim_max_mps: Option<f64>,
    /// `gait_motor` resolved.
    #[serde(skip)]
    pub gait_motor_model: Option<bound_model::motor::ActuatorModel>,
    pub hip_clamp_m: f64,
    pub slip_clamp_per_mps: f64,
    pub lateral_clamp_m: f64,
    pub velocity_clamp_mps: [f64; 2],
    pub lateral_com_clamp_m: f64,
    pub pitch_reference: PitchReference,
    pub pitch_mean_scale: f64,
    pub pitch_amplitude_scale: f64,
    /// The cosine's phase moved later by this, rad of the stride (0: the authors').
    pub pitch_phase_shift_rad: f64,
    pub hip_height_with_pitch: HipHeightWithPitch,
    /// The share of the pitch mean's rise the named pairs' templates take (1: all of it).
    pub hip_rise_share: f64,
    /// The templates whose hips rise with the pitch mean (LIP and SLIP; never CoM driving).
    pub hip_rise_templates: Vec<crate::templates::Template>,
    /// Each pair's rise only as far as a steady swing stays within the joints' velocity limit
    /// ([`crate::hip_rise`]).
    pub hip_rise_within_joint_limits: bool,
    pub late_stance_phase: f64,
    pub kp_pos_early: [f64; 3],
    pub kd_pos_early: [f64; 3],
    pub kp_rot_early: [f64; 3],
    pub kd_rot_early: [f64; 3],
    pub kp_pos_late: [f64; 3],
    pub kd_pos_late: [f64; 3],
    pub kp_rot_late: [f64; 3],
    pub kd_rot_late: [f64; 3],
    pub kp_pos_stand: [f64; 3],
    pub kd_pos_stand: [f64; 3],
    pub kp_rot_stand: [f64; 3],
    pub kd_rot_stand: [f64; 3],
    pub acc_limit_lin: [f64; 3],
    pub acc_limit_ang: [f64; 3],
    pub s_weights: [f64; 6],
    pub w_weights: [f64; 3],
    pub u_weight: f64,
    pub alpha: f64,
    pub beta: f64,
    pub mu: f64,
    pub min_normal_force_n: f64,
    pub max_normal_force_n: f64,
    pub inertia: InertiaSource,
    pub infeasible_force_fraction: f64,
    pub qp_torque_curve: TorqueCurve,
    pub qp_torque_fraction: f64,
    /// `qp_torque_curve` resolved ("sim": `[sim] actuator`); `None`: no torque rows.
    #[serde(skip)]
    pub qp_motor: Option<bound_model::motor::ActuatorModel>,
    pub swing_height_m: f64,
    /// SLIP's swing apex, m (LIP and CoM driving: `swing_height_m`).
    pub slip_swing_height_m: f64,
    pub swing_ramp: f64,
    pub swing_within_joint_limits: bool,
    pub swing_joint_speed_margin: f64,
    /// The templates whose speed the stance joints' rates may hold down ([`crate::speed_governor`]).
    pub speed_governor_templates: Vec<crate::templates::Template>,
    /// Its levels, as fractions of the URDF's velocity limit: the ceiling falls over
    /// `speed_governor_limit` (held `speed_governor_sustain_s`) and rises after a stride under
    /// `speed_governor_release`.
    pub speed_governor_limit: f64,
    pub speed_governor_release: f64,
    pub speed_governor_sustain_s: f64,
    /// How fast the ceiling falls and rises, m/s².
    pub speed_governor_fall_mps2: f64,
    pub speed_governor_rise_mps2: f64,
    /// The share of the speed the ceiling drops at once when the joints pass the limit.
    pub speed_governor_backoff: f64,
    pub raibert_kx_front: f64,
    pub raibert_kx_rear: f64,
    pub raibert_ky: f64,
    pub foothold_extend_from_mps: f64,
    pub foothold_extend_per_mps: f64,
    pub foothold_extend_max_m: f64,
    pub touchdown_leg_length_m: f64,
    pub feet_spread_from_mps: f64,
    pub feet_spread_full_mps: f64,
    pub front_inward_max_m: f64,
    pub rear_outward_max_m: f64,
    /// The rear footholds this far behind the Raibert foothold at speed (on the lateral moves'
    /// ramp, [`crate::swing::high_speed_offsets`]), m.
    pub rear_foothold_back_m: f64,
}

impl PlannerConfig {
    pub fn from_config(c: &bound_config::Config) -> Result<PlannerConfig, bound_config::ConfigError> {
        let mut p: PlannerConfig = c.section("planner")?;
        p.gravity_mps2 = c.key("sim", "gravity_mps2")?;
        let bad = |m: &str| bound_config::ConfigError::Section { section: "planner".into(), message: m.into() };
        if !(p.period_s > 0.0 && p.duty > 0.0 && p.duty < 1.0 && p.rear_duty > 0.0 && p.rear_duty < 1.0) {
            return Err(bad("period_s must be > 0, and duty and rear_duty in (0, 1)"));
        }
        use bound_model::motor::ActuatorModel;
        p.qp_motor = match p.qp_torque_curve {
            TorqueCurve::Off => None,
            TorqueCurve::Sim => Some(c.key::<ActuatorModel>("sim", "actuator")?),
            TorqueCurve::Gazebo => Some(ActuatorModel::Gazebo),
            TorqueCurve::Linear => Some(ActuatorModel::Linear),
            TorqueCurve::None => Some(ActuatorModel::None),
        };
        p.apply_gait_motor(c)?;
        if !(p.qp_torque_fraction > 0.0 && p.qp_torque_fraction <= 1.0) {
            return Err(bad("qp_torque_fraction must be in (0, 1]"));
        }
        if !(p.stance_sweep_max_m >= 0.0
            && p.rear_stance_sweep_max_m >= 0.0
            && p.stance_min_s > 0.0
            && p.gait_speed_rate_mps2 > 0.0)
        {
            return Err(bad("stance_sweep_max_m and rear_stance_sweep_max_m must be >= 0 (0: off), stance_min_s and gait_speed_rate_mps2 > 0"));
        }
        if !(p.period_sweep_max_m >= 0.0 && p.period_min_s > 0.0 && p.period_min_s <= p.period_s) {
            return Err(bad("period_sweep_max_m must be >= 0 (0: a fixed period), and period_min_s in (0, period_s]"));
        }
        if p.hip_rise_templates.contains(&crate::templates::Template::Com) {
            return Err(bad(
                "hip_rise_templates takes \"lip\" and \"slip\"; CoM driving keeps the authors' constant height",
            ));
        }
        if !(0.0..=1.0).contains(&p.hip_rise_share) {
            return Err(bad("hip_rise_share must be in [0, 1] (1: the whole rise)"));
        }
        if !p.pitch_phase_shift_rad.is_finite() {
            return Err(bad("pitch_phase_shift_rad must be a finite number of radians (0: the authors' phase)"));
        }
        if !(0.0..=0.05).contains(&p.touchdown_depth_m) {
            return Err(bad("touchdown_depth_m must be in [0, 0.05] m (0: swings end on the expected ground)"));
        }
        if !(p.touchdown_depth_from_mps >= 0.0 && p.touchdown_depth_from_mps <= p.touchdown_depth_full_mps) {
            return Err(bad(
                "touchdown_depth_from_mps and touchdown_depth_full_mps must satisfy 0 <= from <= full (m/s)",
            ));
        }
        if !p.rear_foothold_back_m.is_finite() {
            return Err(bad("rear_foothold_back_m must be a finite number of metres"));
        }
        if !(p.speed_trim_gain_per_s >= 0.0 && p.speed_trim_max_mps >= 0.0) {
            return Err(bad("speed_trim_gain_per_s and speed_trim_max_mps must be >= 0 (gain 0: no speed loop)"));
        }
        if !(p.falling_torque.slip_speed_trim_max_mps >= 0.0 && p.falling_torque.slip_z0_per_mps.is_finite()) {
            return Err(bad(
                "[planner.falling_torque] slip_speed_trim_max_mps must be >= 0 and slip_z0_per_mps a finite number",
            ));
        }
        let shaping =
            [p.command_accel_mps2, p.command_jerk_mps3, p.command_yaw_accel_radps2, p.command_yaw_jerk_radps3];
        if !shaping.iter().all(|x| x.is_finite() && *x > 0.0) {
            return Err(bad("command_accel_mps2, command_jerk_mps3, command_yaw_accel_radps2 and command_yaw_jerk_radps3 must be finite and > 0"));
        }
        if p.mu <= 0.0 || p.rate_hz <= 0.0 {
            return Err(bad("mu and rate_hz must be > 0"));
        }
        if !(p.max_speed_mps.is_finite() && p.max_speed_mps > 0.0) {
            return Err(bad("max_speed_mps must be a finite number > 0"));
        }
        if p.speed_governor_templates.contains(&crate::templates::Template::Com) {
            return Err(bad(
                "speed_governor_templates takes \"lip\" and \"slip\"; CoM driving is the authors' baseline",
            ));
        }
        if !(p.speed_governor_release > 0.0
            && p.speed_governor_release <= p.speed_governor_limit
            && p.speed_governor_limit <= 1.5)
        {
            return Err(bad(
                "speed_governor_release and speed_governor_limit must satisfy 0 < release <= limit <= 1.5 (fractions of the URDF's velocity limit)",
            ));
        }
        if !(p.speed_governor_sustain_s >= 0.0 && p.speed_governor_fall_mps2 > 0.0 && p.speed_governor_rise_mps2 > 0.0)
        {
            return Err(bad(
                "speed_governor_sustain_s must be >= 0 and speed_governor_fall_mps2 and speed_governor_rise_mps2 > 0",
            ));
        }
        if !(0.0..0.5).contains(&p.speed_governor_backoff) {
            return Err(bad("speed_governor_backoff must be in [0, 0.5) (a share of the speed; 0: none)"));
        }
        if !(p.swing_joint_speed_margin > 0.0 && p.swing_joint_speed_margin <= 1.5) {
            return Err(bad("swing_joint_speed_margin must be in (0, 1.5]"));
        }
        if !(p.swing_height_m > 0.0 && p.slip_swing_height_m > 0.0) {
            return Err(bad("swing_height_m and slip_swing_height_m must be > 0"));
        }
        if !(0.05..=0.5).contains(&p.swing_ramp) {
            return Err(bad("swing_ramp must be in [0.05, 0.5] (0.5: the cycloid)"));
        }
        if p.max_normal_force_n > 0.0 && p.max_normal_force_n < p.min_normal_force_n {
            return Err(bad("max_normal_force_n is below min_normal_force_n"));
        }
        Ok(p)
    }

    /// Resolves `gait_motor` and, for a motor whose torque falls with speed, takes the
    /// `[planner.falling_torque]` values of the keys a layer over the defaults did not set in
    /// `[planner]`.
    fn apply_gait_motor(&mut self, c: &bound_config::Config) -> Result<(), bound_config::ConfigError> {
        use bound_model::motor::ActuatorModel;
        let model = match self.gait_motor {
            GaitMotor::Sim => c.key::<ActuatorModel>("sim", "actuator")?,
            GaitMotor::Gazebo => ActuatorModel::Gazebo,
            GaitMotor::Linear => ActuatorModel::Linear,
            GaitMotor::None => ActuatorModel::None,
        };
        self.gait_motor_model = Some(model);
        if !torque_falls_with_speed(model) {
            return Ok(());
        }
        // The table's value, unless a layer over the defaults set the [planner] key itself
        // (and not the table's): what a user writes in [planner] is what runs.
        let take = |key: &str| !c.is_set("planner", key) || c.is_set("planner.falling_torque", key);
        let f = self.falling_torque;
        if take("slip_z0_per_mps") {
            self.slip_z0_per_mps = f.slip_z0_per_mps;
        }
        if take("period_sweep_max_m") {
            self.period_sweep_max_m = f.period_sweep_max_m;
        }
        if take("slip_swing_height_m") {
            self.slip_swing_height_m = f.slip_swing_height_m;
        }
        let slip_trim_set = c.is_set("planner.falling_torque", "slip_speed_trim_max_mps");
        if slip_trim_set || !c.is_set("planner", "speed_trim_max_mps") {
            self.slip_speed_trim_max_mps = Some(f.slip_speed_trim_max_mps);
        }
        Ok(())
    }

    /// The swing's apex above the lift-off/foothold line for `template`, m.
    pub fn swing_height_for(&self, template: crate::templates::Template) -> f64 {
        match template {
            crate::templates::Template::Slip => self.slip_swing_height_m,
            _ => self.swing_height_m,
        }
    }

    /// The speed loop's bound for `template`, m/s.
    pub fn speed_trim_max_for(&self, template: crate::templates::Template) -> f64 {
        match (template, self.slip_speed_trim_max_mps) {
            (crate::templates::Template::Slip, Some(max)) => max,
            _ => self.speed_trim_max_mps,
        }
    }

    /// Whether `v_mps` is a forward speed bound takes as a command; the error says
    /// the range and where it is set.
    pub fn check_speed_command(&self, v_mps: f64) -> Result<(), SpeedOutOfRange> {
        if v_mps.is_finite() && (0.0..=self.max_speed_mps).contains(&v_mps) {
            Ok(())
        } else {
            Err(SpeedOutOfRange { v_mps, max_mps: self.max_speed_mps })
        }
    }

    /// How fast the shaped forward speed may change.
    pub fn speed_shaping(&self) -> crate::command_shaping::ShapeLimits {
        crate::command_shaping::ShapeLimits {
            accel_per_s: self.command_accel_mps2,
            jerk_per_s2: self.command_jerk_mps3,
        }
    }

    /// How fast the shaped yaw rate may change.
    pub fn yaw_shaping(&self) -> crate::command_shaping::ShapeLimits {
        crate::command_shaping::ShapeLimits {
            accel_per_s: self.command_yaw_accel_radps2,
            jerk_per_s2: self.command_yaw_jerk_radps3,
        }
    }

    pub fn defaults() -> PlannerConfig {
        PlannerConfig::from_config(&bound_config::Config::defaults())
            .expect("the bundled [planner] section is valid (tested)")
    }

    /// The defaults with the gait planned for `motor` (`[planner] gait_motor`).
    pub fn defaults_for_motor(motor: bound_model::motor::ActuatorModel) -> PlannerConfig {
        let text = format!("[planner]\ngait_motor = \"{}\"\n", motor.name());
        let cfg = bound_config::Config::defaults().overlaid(&text, "defaults_for_motor").expect("a known curve");
        PlannerConfig::from_config(&cfg).expect("the bundled [planner] section is valid (tested)")
    }
}

/// A commanded speed outside `0..=max_speed_mps`.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{}", describe(*v_mps, *max_mps))]
pub struct SpeedOutOfRange {
    pub v_mps: f64,
    pub max_mps: f64,
}

fn describe(v_mps: f64, max_mps: f64) -> String {
    if v_mps.is_finite() && v_mps > max_mps {
        format!("bound's top command is {max_mps:.1} m/s ([planner] max_speed_mps)")
    } else {
        format!("bound takes forward speeds from 0 to {max_mps:.1} m/s ([planner] max_speed_mps)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(overlay: &str) -> Result<PlannerConfig, bound_config::ConfigError> {
        PlannerConfig::from_config(&bound_config::Config::defaults().overlaid(overlay, "test").unwrap())
    }

    #[test]
    fn a_motor_whose_torque_falls_with_speed_takes_the_falling_torque_settings() {
        use bound_model::motor::ActuatorModel;
        assert!(torque_falls_with_speed(ActuatorModel::Linear));
        assert!(!torque_falls_with_speed(ActuatorModel::Gazebo) && !torque_falls_with_speed(ActuatorModel::None));
        use crate::templates::Template::{Lip, Slip};
        let table = |p: &PlannerConfig| (p.slip_z0_per_mps, p.period_sweep_max_m, p.speed_trim_max_for(Slip));
        let falling = with("[planner.falling_torque]\nslip_z0_per_mps = 0.003\nperiod_sweep_max_m = 0.21\nslip_speed_trim_max_mps = 0.7\nslip_swing_height_m = 0.07\n");
        // The defaults plan for [sim] actuator, "linear".
        let linear = falling.unwrap();
        assert_eq!((linear.gait_motor_model, table(&linear)), (Some(ActuatorModel::Linear), (0.003, 0.21, 0.7)));
        assert_eq!(linear.speed_trim_max_for(Lip), linear.speed_trim_max_mps, "LIP keeps [planner]'s bound");
        assert_eq!((linear.swing_height_for(Slip), linear.swing_height_for(Lip)), (0.07, linear.swing_height_m));
        let flat = PlannerConfig::defaults_for_motor(ActuatorModel::Gazebo);
        assert_eq!(flat.swing_height_for(Slip), flat.slip_swing_height_m, "a flat curve's SLIP apex: [planner]'s");
        // The same table, a flat curve: the [planner] values stand.
        let gazebo = with("[sim]\nactuator = \"gazebo\"\n[planner]\nslip_z0_per_mps = -0.02\nperiod_sweep_max_m = 0.3\nspeed_trim_max_mps = 0.2\n").unwrap();
        assert_eq!(table(&gazebo), (-0.02, 0.3, 0.2));
        // gait_motor names the curve whatever the sim runs.
        let named = with("[sim]\nactuator = \"gazebo\"\n[planner]\ngait_motor = \"linear\"\n").unwrap();
        assert_eq!(named.gait_motor_model, Some(ActuatorModel::Linear));
        assert_eq!(table(&named), table(&PlannerConfig::defaults()));
        // A [planner] key a user sets runs, unless the user set the table's too.
        let user = with("[planner]\nspeed_trim_max_mps = 0.2\nslip_z0_per_mps = -0.02\n[planner.falling_torque]\nslip_z0_per_mps = 0.004\n").unwrap();
        let default_sweep = PlannerConfig::defaults().falling_torque.period_sweep_max_m;
        assert_eq!(table(&user), (0.004, default_sweep, 0.2));
        let user_slip =
            with("[planner]\nspeed_trim_max_mps = 0.2\n[planner.falling_torque]\nslip_speed_trim_max_mps = 0.6\n")
                .unwrap();
        assert_eq!((user_slip.speed_trim_max_for(Slip), user_slip.speed_trim_max_for(Lip)), (0.6, 0.2));
        let none = with("[planner]\ngait_motor = \"none\"\nslip_z0_per_mps = -0.01\n").unwrap();
        assert_eq!((none.gait_motor_model, none.slip_z0_per_mps), (Some(ActuatorModel::None), -0.01));
        // The table's values are validated like the keys they replace.
        let err = with("[planner.falling_torque]\nperiod_sweep_max_m = -0.2\n").unwrap_err().to_string();
        assert!(err.contains("period_sweep_max_m"), "{err}");
        for bad in ["slip_speed_trim_max_mps = -0.5", "slip_z0_per_mps = nan"] {
            let err = with(&format!("[planner.falling_torque]\n{bad}\n")).unwrap_err().to_string();
            assert!(err.contains("falling_torque"), "{bad}: {err}");
        }
        assert!(with("[planner]\ngait_motor = \"dc\"\n").is_err(), "an unknown curve is an error");
    }

    #[test]
    fn the_hip_rise_takes_lip_and_slip_but_not_com_driving() {
        assert_eq!(with("[planner]\nhip_rise_templates = [\"lip\", \"slip\"]\n").unwrap().hip_rise_templates.len(), 2);
        let err = with("[planner]\nhip_rise_templates = [\"com\"]\n").unwrap_err().to_string();
        assert!(err.contains("hip_rise_templates") && err.contains("CoM driving"), "{err}");
        assert!(with("[planner]\nhip_rise_templates = [\"trot\"]\n").is_err(), "an unknown template is an error");
    }

    #[test]
    fn the_period_schedule_refuses_a_negative_sweep_and_a_floor_above_the_period() {
        let ok = with("[planner]\ngait_motor = \"gazebo\"\nperiod_sweep_max_m = 0.3\nperiod_templates = [\"lip\", \"slip\", \"com\"]\n")
            .unwrap();
        assert_eq!((ok.period_sweep_max_m, ok.period_templates.len()), (0.3, 3));
        for bad in ["period_sweep_max_m = -0.1", "period_min_s = 0.3", "period_min_s = 0.0"] {
            let err = with(&format!("[planner]\ngait_motor = \"gazebo\"\n{bad}\n")).unwrap_err().to_string();
            assert!(err.contains("period_sweep_max_m") && err.contains("period_min_s"), "{bad}: {err}");
        }
    }

    #[test]
    fn the_speed_governor_and_touchdown_depth_keys_are_checked() {
        let ok = with("[planner]\nspeed_governor_templates = [\"lip\", \"slip\"]\ntouchdown_depth_m = 0.01\ntouchdown_depth_templates = [\"slip\", \"com\"]\n").unwrap();
        assert_eq!(
            (ok.speed_governor_templates.len(), ok.touchdown_depth_m, ok.touchdown_depth_templates.len()),
            (2, 0.01, 2)
        );
        let err = with("[planner]\nspeed_governor_templates = [\"com\"]\n").unwrap_err().to_string();
        assert!(err.contains("speed_governor_templates") && err.contains("CoM driving"), "{err}");
        for bad in ["speed_governor_release = 1.1", "speed_governor_limit = 2.0", "speed_governor_release = 0.0"] {
            let err = with(&format!("[planner]\n{bad}\n")).unwrap_err().to_string();
            assert!(err.contains("speed_governor_release") && err.contains("speed_governor_limit"), "{bad}: {err}");
        }
        for bad in
            ["speed_governor_sustain_s = -0.001", "speed_governor_fall_mps2 = 0.0", "speed_governor_rise_mps2 = -1.0"]
        {
            let err = with(&format!("[planner]\n{bad}\n")).unwrap_err().to_string();
            assert!(err.contains("speed_governor_sustain_s"), "{bad}: {err}");
        }
        for bad in ["-0.01", "0.06", "nan"] {
            let err = with(&format!("[planner]\ntouchdown_depth_m = {bad}\n")).unwrap_err().to_string();
            assert!(err.contains("touchdown_depth_m"), "{bad}: {err}");
        }
        for bad in
            ["touchdown_depth_from_mps = -1.0", "touchdown_depth_from_mps = 4.0", "touchdown_depth_full_mps = nan"]
        {
            let err = with(&format!("[planner]\n{bad}\n")).unwrap_err().to_string();
            assert!(err.contains("touchdown_depth_from_mps"), "{bad}: {err}");
        }
    }
}
