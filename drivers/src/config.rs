//! The `[driver]` section of config/bound.toml (defaults and sources are there).

use serde::Deserialize;

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DriverConfig {
    pub robot_addr: String,
    pub bind_addr: String,
    pub rate_hz: f64,
    pub watchdog_ms: f64,
    pub damping_kd: f64,
    pub torque_limit_nm: f64,
    pub position_margin_rad: f64,
    pub power_factor: u32,
    pub power_trip_count: u32,
    pub arm_key_file: String,
}

fn invalid(message: String) -> bound_config::ConfigError {
    bound_config::ConfigError::Section { section: "driver".into(), message }
}

impl DriverConfig {
    pub fn from_config(c: &bound_config::Config) -> Result<DriverConfig, bound_config::ConfigError> {
        let d: DriverConfig = c.section("driver")?;
        if !(d.rate_hz >= 1.0 && d.rate_hz <= 1000.0) {
            return Err(invalid(format!("rate_hz = {} is outside 1..1000 (the A1 takes up to 1 kHz)", d.rate_hz)));
        }
        if !(1..=10).contains(&d.power_factor) {
            return Err(invalid(format!("power_factor = {} is outside 1..10 (the SDK's range)", d.power_factor)));
        }
        if !(d.watchdog_ms > 0.0 && d.torque_limit_nm > 0.0 && d.damping_kd >= 0.0 && d.position_margin_rad >= 0.0) {
            return Err(invalid(
                "watchdog_ms and torque_limit_nm must be > 0, damping_kd and position_margin_rad >= 0".into(),
            ));
        }
        Ok(d)
    }

    pub fn defaults() -> DriverConfig {
        DriverConfig::from_config(&bound_config::Config::defaults())
            .expect("the bundled [driver] section is valid (tested)")
    }

    /// The arm key's path, `~/` meaning `$HOME/`.
    pub fn arm_key_path(&self) -> std::path::PathBuf {
        match (self.arm_key_file.strip_prefix("~/"), std::env::var_os("HOME")) {
            (Some(rest), Some(home)) => std::path::Path::new(&home).join(rest),
            _ => std::path::PathBuf::from(&self.arm_key_file),
        }
    }

    /// PowerProtect's limit, W.
    pub fn power_limit_w(&self) -> f64 {
        1000.0 * f64::from(self.power_factor) / 10.0
    }
}
