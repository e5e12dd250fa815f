//! Numbers from the command line, checked where they enter.
//!
//! clap calls these as value parsers, so a bad value stops the command with
//! a one-line error naming the flag before anything runs. A speed is checked
//! again against the configured top command once the configuration is known
//! ([`speed_command`]).

use anyhow::{bail, Result};

fn number(text: &str) -> Result<f64, String> {
    let v: f64 = text.trim().parse().map_err(|_| format!("'{text}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{text} is not a finite number"))
    }
}

/// A finite number.
pub(crate) fn finite(text: &str) -> Result<f64, String> {
    number(text)
}

/// A finite number above zero (durations that must pass, rates, ramps).
pub(crate) fn positive(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{text} must be above 0"))
    }
}

/// A finite number of zero or more (a time that may be skipped, a speed).
pub(crate) fn non_negative(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("{text} must be 0 or more"))
    }
}

/// A count of one or more (instances, steps).
pub(crate) fn count(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        Ok(_) => Err("a count of at least 1 is needed".into()),
        Err(_) => Err(format!("'{text}' is not a whole number")),
    }
}

/// A commanded forward speed against `[planner] max_speed_mps` of `cfg`;
/// `flag` names where it was typed.
pub(crate) fn speed_command(cfg: &bound_config::Config, flag: &str, v_mps: f64) -> Result<()> {
    let planner = bound_planner::PlannerConfig::from_config(cfg)?;
    if let Err(e) = planner.check_speed_command(v_mps) {
        bail!("{flag} {v_mps}: {e}");
    }
    Ok(())
}

/// A transport fault spec (`bound_bus::faults`), kept as typed once it parses.
pub(crate) fn fault_spec(s: &str) -> Result<String, String> {
    s.parse::<bound_bus::faults::FaultSpec>().map(|_| s.to_string()).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_checked_for_what_they_mean() {
        assert_eq!(finite("-1.5"), Ok(-1.5));
        assert_eq!(finite("nan"), Err("nan is not a finite number".into()));
        assert_eq!(finite("inf"), Err("inf is not a finite number".into()));
        assert_eq!(finite("fast"), Err("'fast' is not a number".into()));
        assert_eq!(positive("0.25"), Ok(0.25));
        assert_eq!(positive("0"), Err("0 must be above 0".into()));
        assert_eq!(positive("-1"), Err("-1 must be above 0".into()));
        assert_eq!(non_negative("0"), Ok(0.0));
        assert_eq!(non_negative("-0.1"), Err("-0.1 must be 0 or more".into()));
        assert!(non_negative("NaN").is_err());
        assert_eq!(count("3"), Ok(3));
        assert!(count("0").is_err() && count("-2").is_err() && count("1.5").is_err());
    }

    #[test]
    fn a_speed_beyond_the_configured_top_names_the_setting() {
        let cfg = bound_config::Config::defaults();
        assert!(speed_command(&cfg, "--speed", 4.0).is_ok());
        assert!(speed_command(&cfg, "--speed", 0.0).is_ok());
        let e = speed_command(&cfg, "--speed", 50.0).unwrap_err().to_string();
        assert_eq!(e, "--speed 50: bound's top command is 6.0 m/s ([planner] max_speed_mps)");
        let lower = bound_config::Config::with_overrides("[planner]\nmax_speed_mps = 3.5\n", "user.toml").unwrap();
        let e = speed_command(&lower, "--top", 4.0).unwrap_err().to_string();
        assert_eq!(e, "--top 4: bound's top command is 3.5 m/s ([planner] max_speed_mps)");
        let e = speed_command(&cfg, "--speed", -1.0).unwrap_err().to_string();
        assert!(e.contains("from 0 to 6.0 m/s"), "{e}");
    }
}
