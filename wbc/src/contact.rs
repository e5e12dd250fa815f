//! Contact of each foot from three kinds of evidence, fused (`[wbc.contact]`).
//!
//! - **Force**: the foot's force sensor against its source's threshold
//!   (`contact_force_raw`). Unitree's raw readings drift and have no published
//!   scale, so alone they are not to be trusted.
//! - **Kinematics**: the foot's height above the flat ground, from the
//!   estimator's base (last step) and the leg's forward kinematics.
//! - **Gait phase**: what the plan expects (stance or swing, and how far into
//!   it): confident in the middle of a stance or a swing, neutral at its ends,
//!   where touchdown and lift-off really happen early or late.
//!
//! Each gives log-odds for contact, each bounded (no single sensor is
//! certain), and independent evidence adds: P = σ(Σ wᵢ Lᵢ) (naive Bayes, as in
//! Bledt et al. 2018's contact fusion, with logistic rather than Gaussian
//! models). With `model = "force"` the contact is the force threshold alone, 0
//! or 1, as before this module.

use serde::Deserialize;

/// How contact is decided.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ContactModel {
    /// The foot force sensor against its threshold: 0 or 1.
    Force,
    /// Force, foot height and gait phase together: a probability.
    Fused,
}

/// `[wbc.contact]` (defaults and their origin in config/bound.toml).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactConfig {
    pub model: ContactModel,
    /// Log-odds per threshold of force above it: L = k (F / F_threshold − 1).
    pub force_logit_per_threshold: f64,
    /// The foot's height above the ground (contact point, m) at which the kinematics are neutral.
    pub height_neutral_m: f64,
    /// Height over which the kinematics' log-odds change by one, m.
    pub height_scale_m: f64,
    /// Log-odds per unit of phase from the nearer end of a stance or swing.
    pub phase_logit_per_phase: f64,
    /// Bound on each kind of evidence's log-odds (none is ever certain).
    pub logit_max: f64,
    /// Weights of force, kinematics and phase in the sum.
    pub weights: [f64; 3],
}

/// What is known of one foot this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootEvidence {
    /// The force sensor's reading and its threshold, in the source's raw units.
    pub force_raw: f64,
    pub threshold_raw: f64,
    /// Height of the foot's contact point above the ground, m (None: not known yet).
    pub height_m: Option<f64>,
    /// The plan's stance or swing and its phase 0..1 (None: no fresh plan).
    pub expected: Option<(bool, f64)>,
}

/// Log-odds that the sensor reads a foot in contact.
pub fn force_logit(c: &ContactConfig, force_raw: f64, threshold_raw: f64) -> f64 {
    if !(threshold_raw > 0.0 && threshold_raw.is_finite() && force_raw.is_finite()) {
        return 0.0;
    }
    (c.force_logit_per_threshold * (force_raw / threshold_raw - 1.0)).clamp(-c.logit_max, c.logit_max)
}

/// Log-odds from the foot's height above the ground: positive below `height_neutral_m`.
pub fn height_logit(c: &ContactConfig, height_m: f64) -> f64 {
    if !height_m.is_finite() || c.height_scale_m <= 0.0 {
        return 0.0;
    }
    ((c.height_neutral_m - height_m) / c.height_scale_m).clamp(-c.logit_max, c.logit_max)
}

/// Log-odds from the gait: for stance, rising from 0 at both ends toward its middle; for
/// swing, the same falling.
pub fn phase_logit(c: &ContactConfig, stance: bool, phase: f64) -> f64 {
    if !phase.is_finite() {
        return 0.0;
    }
    let from_end = phase.clamp(0.0, 1.0).min(1.0 - phase.clamp(0.0, 1.0));
    let l = (c.phase_logit_per_phase * from_end).min(c.logit_max);
    if stance {
        l
    } else {
        -l
    }
}

/// The probability that the foot is in contact.
pub fn contact_probability(c: &ContactConfig, e: &FootEvidence) -> f64 {
    match c.model {
        ContactModel::Force => f64::from(u8::from(e.force_raw >= e.threshold_raw)),
        ContactModel::Fused => {
            let [wf, wh, wp] = c.weights;
            let mut l = wf * force_logit(c, e.force_raw, e.threshold_raw);
            if let Some(h) = e.height_m {
                l += wh * height_logit(c, h);
            }
            if let Some((stance, phase)) = e.expected {
                l += wp * phase_logit(c, stance, phase);
            }
            1.0 / (1.0 + (-l).exp())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> ContactConfig {
        ContactConfig {
            model: ContactModel::Fused,
            force_logit_per_threshold: 4.0,
            height_neutral_m: 0.02,
            height_scale_m: 0.01,
            phase_logit_per_phase: 10.0,
            logit_max: 4.0,
            weights: [1.0, 1.0, 1.0],
        }
    }

    fn foot(force: f64, h: f64, stance: bool, phase: f64) -> FootEvidence {
        FootEvidence { force_raw: force, threshold_raw: 10.0, height_m: Some(h), expected: Some((stance, phase)) }
    }

    #[test]
    fn agreeing_evidence_is_near_certain_either_way() {
        let c = cfg();
        assert!(contact_probability(&c, &foot(200.0, 0.0, true, 0.5)) > 0.99);
        assert!(contact_probability(&c, &foot(0.0, 0.08, false, 0.5)) < 0.01);
    }

    /// A sensor stuck high (a drifted offset) or dead does not decide alone: the foot's
    /// height and the gait outvote it in the middle of a swing or a stance.
    #[test]
    fn a_stuck_or_dead_sensor_is_outvoted() {
        let c = cfg();
        assert!(contact_probability(&c, &foot(60.0, 0.07, false, 0.5)) < 0.05);
        // A dead sensor reads "air" at full confidence; foot on the ground mid-stance: 0.88.
        assert!(contact_probability(&c, &foot(0.0, 0.0, true, 0.5)) > 0.8);
        // The force model believes the sensor.
        let force = ContactConfig { model: ContactModel::Force, ..c };
        assert_eq!(contact_probability(&force, &foot(60.0, 0.07, false, 0.5)), 1.0);
        assert_eq!(contact_probability(&force, &foot(0.0, 0.0, true, 0.5)), 0.0);
    }

    /// At the end of a swing the gait is neutral: a foot that lands early (force and height
    /// both say so) is in contact; one still above the ground with no force is not.
    #[test]
    fn touchdowns_are_seen_early_and_late() {
        let c = cfg();
        assert!(contact_probability(&c, &foot(80.0, 0.002, false, 0.95)) > 0.95);
        assert!(contact_probability(&c, &foot(0.0, 0.03, true, 0.02)) < 0.05);
    }

    #[test]
    fn missing_evidence_is_neutral_and_bad_numbers_count_for_nothing() {
        let c = cfg();
        let none = FootEvidence { force_raw: 10.0, threshold_raw: 10.0, height_m: None, expected: None };
        assert!((contact_probability(&c, &none) - 0.5).abs() < 1e-12);
        let nan = FootEvidence { force_raw: f64::NAN, height_m: Some(f64::NAN), ..none };
        assert!((contact_probability(&c, &nan) - 0.5).abs() < 1e-12);
        assert_eq!(phase_logit(&c, true, 0.0), 0.0);
        assert_eq!(phase_logit(&c, false, 1.0), 0.0);
        assert_eq!(phase_logit(&c, true, 0.5), 4.0);
    }
}
