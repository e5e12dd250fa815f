//! The `[wbc]` section of config/bound.toml (defaults and sources are there).

use serde::Deserialize;

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WbcConfig {
    pub plan_stale_ms: f64,
    pub planner_lost_ms: f64,
    pub source_lost_ms: f64,
    pub absurd_q_rad: f64,
    pub absurd_dq_radps: f64,
    /// The A1's damping gain, N m s/rad: `[driver] damping_kd`.
    #[serde(skip)]
    pub damping_kd: f64,
    /// Gravity, m/s²: `[sim] gravity_mps2`.
    #[serde(skip)]
    pub gravity_mps2: f64,
    /// The control tick, s: `[sim] dt_s`.
    #[serde(skip)]
    pub tick_s: f64,
    /// The ranges a USER_COMMAND must fall in: `[planner]`'s.
    #[serde(skip)]
    pub command_limits: bound_planner::CommandLimits,
    pub stand_up_s: f64,
    pub stand_kp: f64,
    pub stand_kd: f64,
    pub stand_height_rate_mps: f64,
    pub stance_kp: f64,
    pub stance_kd: f64,
    pub stance_joint_rates: bool,
    /// A stance foot that carried load and then reads below its contact threshold for this
    /// long, ms, is unloaded: no stance force, its joints damped (0: off).
    pub unloaded_stance_ms: f64,
    /// From this stance phase on (earlier, a bounce after touchdown is left to the stance).
    pub unloaded_stance_phase: f64,
    /// The joint damping of an unloaded stance leg, N m s/rad.
    pub unloaded_stance_kd: f64,
    pub swing_kp: [f64; 3],
    pub swing_kd: f64,
    pub swing_joint_rates: bool,
    pub swing_foot_kp: f64,
    pub swing_foot_kd: f64,
    pub compensation_phase: f64,
    /// Eq 7's rear gain, N/m, for LIP (and CoM driving with `com_compensation`).
    pub compensation_rear_kp: f64,
    /// The same for SLIP, N/m (the authors': the one gain for every template).
    pub compensation_rear_kp_slip: f64,
    pub compensation_rear_kd: f64,
    pub compensation_front_kp_slip: f64,
    pub compensation_front_kp_lip: f64,
    pub compensation_front_kd: f64,
    pub compensation_delay_s: f64,
    pub force_ramp: f64,
    pub com_compensation: bool,
    pub com_force_ramp: bool,
    pub process_noise_p: f64,
    pub process_noise_v: f64,
    pub process_noise_foot: f64,
    pub swing_noise_scale: f64,
    pub measure_noise_foot_m: f64,
    pub measure_noise_foot_mps: f64,
    pub measure_noise_height_m: f64,
    pub slip_gate_mps: f64,
    pub slip_frees_foot: bool,
    /// The filter moves each foot's centre as its sphere rolls (true), or holds it still.
    pub feet_roll: bool,
    /// Contact threshold per state source, in the source's raw foot-force units.
    pub contact_force_raw: std::collections::BTreeMap<String, f64>,
    /// How contact is decided from force, kinematics and the plan's phase: `[wbc.contact]`.
    pub contact: crate::contact::ContactConfig,
    /// What getting up from damping waits for, and the fold before it: `[wbc.get_up]`.
    pub get_up: crate::get_up::GetUpConfig,
    pub swap_damping_s: f64,
    /// State sources (`A1_STATE.source`) on which a lost operator link stands the robot;
    /// on any other it damps.
    pub deadman_stand_sources: Vec<String>,
}

impl WbcConfig {
    pub fn from_config(c: &bound_config::Config) -> Result<WbcConfig, bound_config::ConfigError> {
        let mut w: WbcConfig = c.section("wbc")?;
        w.damping_kd = c.key("driver", "damping_kd")?;
        w.gravity_mps2 = c.key("sim", "gravity_mps2")?;
        w.tick_s = c.key("sim", "dt_s")?;
        w.command_limits = bound_planner::CommandLimits::from_config(&bound_planner::PlannerConfig::from_config(c)?);
        if w.contact_force_raw.values().any(|t| !t.is_finite()) {
            return Err(bound_config::ConfigError::Section {
                section: "wbc".into(),
                message: "contact_force_raw thresholds must be finite".into(),
            });
        }
        let k = &w.contact;
        if !(k.logit_max > 0.0 && k.height_scale_m > 0.0 && k.force_logit_per_threshold >= 0.0)
            || k.weights.iter().any(|x| !(x.is_finite() && *x >= 0.0))
        {
            return Err(bound_config::ConfigError::Section {
                section: "wbc.contact".into(),
                message: "logit_max and height_scale_m must be > 0; force_logit_per_threshold and the weights >= 0"
                    .into(),
            });
        }
        w.get_up
            .check()
            .map_err(|message| bound_config::ConfigError::Section { section: "wbc.get_up".into(), message })?;
        if !(w.stand_up_s > 0.0 && w.plan_stale_ms > 0.0 && w.source_lost_ms > 0.0) {
            return Err(bound_config::ConfigError::Section {
                section: "wbc".into(),
                message: "stand_up_s, plan_stale_ms and source_lost_ms must be > 0".into(),
            });
        }
        if !(w.unloaded_stance_ms >= 0.0
            && (0.0..=1.0).contains(&w.unloaded_stance_phase)
            && w.unloaded_stance_kd >= 0.0)
        {
            return Err(bound_config::ConfigError::Section {
                section: "wbc".into(),
                message: "unloaded_stance_ms and unloaded_stance_kd must be >= 0 (0 ms: off) and unloaded_stance_phase in [0, 1]"
                    .into(),
            });
        }
        let gains = [
            ("compensation_rear_kp", w.compensation_rear_kp),
            ("compensation_rear_kp_slip", w.compensation_rear_kp_slip),
            ("compensation_rear_kd", w.compensation_rear_kd),
            ("compensation_front_kp_slip", w.compensation_front_kp_slip),
            ("compensation_front_kp_lip", w.compensation_front_kp_lip),
            ("compensation_front_kd", w.compensation_front_kd),
        ];
        if let Some((key, g)) = gains.iter().find(|(_, g)| !(g.is_finite() && *g >= 0.0)) {
            return Err(bound_config::ConfigError::Section {
                section: "wbc".into(),
                message: format!("{key} = {g}: eq 7's gains must be finite and >= 0 (0: no eq-7 term)"),
            });
        }
        if !(w.planner_lost_ms >= w.plan_stale_ms) {
            return Err(bound_config::ConfigError::Section {
                section: "wbc".into(),
                message: "planner_lost_ms must be at least plan_stale_ms".into(),
            });
        }
        Ok(w)
    }

    pub fn defaults() -> WbcConfig {
        WbcConfig::from_config(&bound_config::Config::defaults()).expect("the bundled [wbc] section is valid (tested)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(overlay: &str) -> Result<WbcConfig, bound_config::ConfigError> {
        WbcConfig::from_config(&bound_config::Config::defaults().overlaid(overlay, "test").unwrap())
    }

    #[test]
    fn the_unloaded_stance_keys_are_checked() {
        assert_eq!(WbcConfig::defaults().unloaded_stance_ms, 0.0, "off by default (README, issue 15, setting 13)");
        assert!(with("[wbc]\nunloaded_stance_ms = 3.0\nunloaded_stance_kd = 3.0\n").is_ok());
        for bad in ["unloaded_stance_ms = -1.0", "unloaded_stance_phase = 1.5", "unloaded_stance_kd = nan"] {
            let err = with(&format!("[wbc]\n{bad}\n")).unwrap_err().to_string();
            assert!(err.contains("unloaded_stance"), "{bad}: {err}");
        }
    }

    #[test]
    fn the_compensation_gains_are_checked() {
        let zero = with("[wbc]\ncompensation_rear_kp_slip = 0.0\n").unwrap();
        assert_eq!(zero.compensation_rear_kp_slip, 0.0);
        for bad in ["compensation_rear_kp_slip = -1.0", "compensation_rear_kp = nan", "compensation_front_kd = inf"] {
            let err = with(&format!("[wbc]\n{bad}\n")).unwrap_err().to_string();
            let key = bad.split(' ').next().unwrap();
            assert!(err.contains(&format!("{key} = ")), "{bad}: {err}");
        }
    }
}
