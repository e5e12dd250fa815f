//! The hip templates moved to where the cosine pitch reference's mean puts the hips
//! (`[planner] hip_height_with_pitch`), as far as the swings stay within the joints'
//! velocity limit (`[planner] hip_rise_within_joint_limits`).
//!
//! With the authors' nose-up mean the front hips sit above the CoM, and a front template
//! at the rear's height asks for a pose the pitch reference does not allow (issue 15: the
//! front hips 2.3 cm off at 3 m/s). Raising the front template fixes that, but a higher
//! front hip stretches the front legs, and their swings then turn the joints faster: at
//! 4 m/s, where no swing profile keeps the joints within 21 rad/s already, the rise made the
//! front calves the fastest joints. So the planner gives each pair the largest share of
//! its rise for which a steady swing at the gait's speed ([`SteadySwing`]) stays within
//! the limit, and none where that swing passes it even without a rise.

use crate::config::{HipHeightWithPitch, PitchReference, PlannerConfig};
use crate::gait::Gait;
use crate::joint_speed::{largest_fraction_within, SteadySwing};
use crate::planner::PAIRS;
use crate::templates::{self, Template};
use crate::BodyModel;
use bound_model::{Leg, Robot};

/// The gate is worked out again when the gait's speed has moved this far, m/s.
const GATE_SPEED_STEP_MPS: f64 = 0.01;

/// A leg standing for each pair in the steady-swing prediction (the pairs are symmetric).
const PAIR_LEGS: [Leg; 2] = [Leg::FR, Leg::RR];

/// The pitch mean's rise of each pair's hip template, and how much of it the joints allow.
#[derive(Debug, Clone)]
pub struct HipRise {
    /// Each pair's hips ahead of the CoM, body frame, m (front, rear).
    hip_ahead_of_com_m: [f64; 2],
    /// The template and gait speed the fractions were worked out for.
    gated_for: Option<(Template, f64)>,
    /// The share of each pair's rise the joints allow, 0..1.
    fraction: [f64; 2],
}

impl HipRise {
    pub fn new(hip_ahead_of_com_m: [f64; 2]) -> HipRise {
        HipRise { hip_ahead_of_com_m, gated_for: None, fraction: [1.0; 2] }
    }

    /// For the trunk of `model`: each pair's hips (FR and FL, RR and RL) ahead of its CoM.
    pub fn for_body(model: &BodyModel) -> HipRise {
        HipRise::new(PAIRS.map(|[a, b]| (model.hips_body_m[a].x + model.hips_body_m[b].x) / 2.0 - model.com_body_m.x))
    }

    /// What the configuration makes of pair `pi` at a steady gait speed `v_mps`:
    /// (the whole rise m, the share the joints allow).
    pub fn at_steady_speed(
        &mut self,
        cfg: &PlannerConfig,
        robot: &Robot,
        template: Template,
        pi: usize,
        v_mps: f64,
    ) -> (f64, f64) {
        let mut gait = Gait::for_template(cfg, template);
        gait.follow_speed(v_mps, None);
        self.update(cfg, robot, &gait, template);
        (full_rise_m(cfg, template, pi, v_mps, self.hip_ahead_of_com_m[pi]), self.fraction[pi])
    }

    /// Pair `pi`'s template rise (front, > 0) or sinking (rear, < 0) at forward speed
    /// `v_mps`, with the share the joints allow, m.
    pub fn rise_m(&self, cfg: &PlannerConfig, template: Template, pi: usize, v_mps: f64) -> f64 {
        self.fraction[pi] * full_rise_m(cfg, template, pi, v_mps, self.hip_ahead_of_com_m[pi])
    }

    /// Works the shares out for `template` at the gait's speed, if it has moved.
    pub fn update(&mut self, cfg: &PlannerConfig, robot: &Robot, gait: &Gait, template: Template) {
        let speed = gait.speed_mps();
        let fresh = self.gated_for.is_some_and(|(t, v)| t == template && (v - speed).abs() < GATE_SPEED_STEP_MPS);
        if fresh {
            return;
        }
        self.gated_for = Some((template, speed));
        for (pi, leg) in PAIR_LEGS.into_iter().enumerate() {
            let full = full_rise_m(cfg, template, pi, speed, self.hip_ahead_of_com_m[pi]);
            self.fraction[pi] = if !cfg.hip_rise_within_joint_limits || full == 0.0 {
                1.0
            } else {
                fraction_within_limit(cfg, robot, gait, template, pi, leg, full)
            };
        }
    }
}

/// The largest share of pair `pi`'s rise `full_m` for which a steady swing of `leg` at the
/// gait's speed stays within the leg's velocity limit (times `swing_joint_speed_margin`).
fn fraction_within_limit(
    cfg: &PlannerConfig,
    robot: &Robot,
    gait: &Gait,
    template: Template,
    pi: usize,
    leg: Leg,
    full_m: f64,
) -> f64 {
    let speed = gait.speed_mps();
    let limit = robot.leg_velocity_limit_radps(leg) * cfg.swing_joint_speed_margin;
    let base_height = templates::liftoff_hip_height_m(cfg, template, speed, gait.stance_s(pi));
    let swing = |k: f64| SteadySwing {
        robot,
        leg,
        speed_mps: speed,
        hip_height_m: base_height + k * full_m,
        swing_s: gait.swing_s(pi),
        stance_s: gait.stance_s(pi),
        swing_height_m: cfg.swing_height_for(template),
    };
    largest_fraction_within(limit, |k| swing(k).lowest_peak_joint_speed(cfg.swing_ramp))
}

/// The whole rise of pair `pi` (hips `x_ahead_m` ahead of the CoM) that the configuration
/// asks for, m: 0 for pairs and templates it leaves alone (CoM driving always), and without
/// the cosine pitch.
fn full_rise_m(cfg: &PlannerConfig, template: Template, pi: usize, v_mps: f64, x_ahead_m: f64) -> f64 {
    let raised = match cfg.hip_height_with_pitch {
        HipHeightWithPitch::Off => false,
        HipHeightWithPitch::Front => pi == 0,
        HipHeightWithPitch::Both => true,
    };
    if !raised || !cfg.hip_rise_templates.contains(&template) || cfg.pitch_reference != PitchReference::Cosine {
        return 0.0;
    }
    cfg.hip_rise_share * templates::pitch_mean_hip_rise_m(v_mps, cfg.pitch_mean_scale, x_ahead_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_rises_fully_at_3_mps_and_not_at_4() {
        // At the stride of a flat motor curve (the paper conditions' Gazebo), with the authors'
        // swing apex (0.08 m).
        let gazebo = PlannerConfig::defaults_for_motor(bound_model::motor::ActuatorModel::Gazebo);
        let cfg = PlannerConfig { slip_swing_height_m: 0.08, ..gazebo.clone() };
        assert_eq!(cfg.hip_height_with_pitch, HipHeightWithPitch::Front, "the default");
        let robot = Robot::a1();
        let mut rise = HipRise::for_body(&BodyModel::from_robot(&robot, &cfg));
        let mut at = |v: f64| [0, 1].map(|pi| rise.at_steady_speed(&cfg, &robot, Template::Slip, pi, v));
        let mut last = 1.0;
        for k in 0..=30 {
            let v = 2.5 + 0.05 * k as f64;
            let [(whole, front), (rear_whole, rear)] = at(v);
            eprintln!("{v:.2} m/s: front share {front:.3} of {:.2} cm", whole * 100.0);
            assert!(whole > 0.015 && whole < 0.025, "{v:.2} m/s: the mean lifts the front hips {whole} m");
            assert_eq!((rear_whole, rear), (0.0, 1.0), "no rear rise asked, nothing to gate");
            assert!(front <= last + 1e-9, "{v:.2} m/s: {front} after {last}");
            last = front;
        }
        assert_eq!(at(3.0)[0].1, 1.0);
        assert_eq!(at(4.0)[0].1, 0.0);
        // SLIP's lower apex for that curve (0.06 m): a swing that stays within the limit with
        // all of the rise at 4 m/s.
        assert_eq!(gazebo.slip_swing_height_m, 0.06);
        let mut low = HipRise::for_body(&BodyModel::from_robot(&robot, &gazebo));
        assert_eq!(low.at_steady_speed(&gazebo, &robot, Template::Slip, 0, 4.0).1, 1.0);
        // CoM driving never rises; LIP is left out by default.
        assert_eq!(at_template(&cfg, &robot, Template::Com, 3.0), 0.0);
        assert_eq!(at_template(&cfg, &robot, Template::Lip, 3.0), 0.0);
    }

    #[test]
    fn without_the_gate_the_whole_rise_is_taken_at_any_speed() {
        let cfg = PlannerConfig { hip_rise_within_joint_limits: false, ..PlannerConfig::defaults() };
        let robot = Robot::a1();
        let mut rise = HipRise::for_body(&BodyModel::from_robot(&robot, &cfg));
        assert_eq!(rise.at_steady_speed(&cfg, &robot, Template::Slip, 0, 4.0).1, 1.0);
    }

    /// The front pair's rise in metres for `template` at `v`.
    fn at_template(cfg: &PlannerConfig, robot: &Robot, template: Template, v: f64) -> f64 {
        let mut rise = HipRise::for_body(&BodyModel::from_robot(robot, cfg));
        let (whole, share) = rise.at_steady_speed(cfg, robot, template, 0, v);
        whole * share
    }
}
