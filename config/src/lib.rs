//! bound's configuration.
//!
//! `config/bound.toml` is the one place every gain, rate and setting has its
//! default, with the origin of the number beside it. It is compiled in; a
//! user's `--config FILE` is laid over it key by key, so a file needs only
//! what it changes. Each part of the stack reads its own section into its
//! own type, and an unknown key is an error (a typo must not be ignored).

use serde::de::DeserializeOwned;
use std::path::Path;
use thiserror::Error;
use toml::{Table, Value};

/// The defaults: `config/bound.toml`.
pub const DEFAULTS: &str = include_str!("../bound.toml");

#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("cannot read {path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error("{source_name} is not valid TOML: {message}")]
    Syntax { source_name: String, message: String },
    #[error("in {source_name}: '{key}' is not a setting of bound (see config/bound.toml for the known keys)")]
    UnknownKey { source_name: String, key: String },
    #[error("in {source_name}: '{key}' should be {expected}, not {found}")]
    WrongType { source_name: String, key: String, expected: &'static str, found: &'static str },
    #[error("section [{section}]: {message}")]
    Section { section: String, message: String },
}

/// The merged configuration.
#[derive(Debug, Clone)]
pub struct Config {
    table: Table,
    /// The dotted keys (`planner.speed_trim_max_mps`) a layer over the defaults has set.
    set_keys: std::collections::BTreeSet<String>,
}

fn parse(text: &str, source_name: &str) -> Result<Table, ConfigError> {
    text.parse::<Table>().map_err(|e| ConfigError::Syntax { source_name: source_name.into(), message: e.to_string() })
}

/// Lays `over` onto `base`: only keys the defaults know, of the same kind. Each key it sets
/// (not a table) goes into `set`.
fn overlay(
    base: &mut Table,
    over: Table,
    prefix: &str,
    source_name: &str,
    set: &mut std::collections::BTreeSet<String>,
) -> Result<(), ConfigError> {
    for (k, v) in over {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        let Some(slot) = base.get_mut(&k) else {
            return Err(ConfigError::UnknownKey { source_name: source_name.into(), key });
        };
        match (slot, v) {
            (Value::Table(b), Value::Table(o)) => overlay(b, o, &key, source_name, set)?,
            (Value::Float(f), Value::Integer(i)) => {
                *f = i as f64;
                set.insert(key);
            }
            (slot, v) if std::mem::discriminant(slot) == std::mem::discriminant(&v) => {
                *slot = v;
                set.insert(key);
            }
            (slot, v) => {
                return Err(ConfigError::WrongType {
                    source_name: source_name.into(),
                    key,
                    expected: slot.type_str(),
                    found: v.type_str(),
                })
            }
        }
    }
    Ok(())
}

impl Config {
    /// The defaults alone.
    pub fn defaults() -> Config {
        Config {
            table: parse(DEFAULTS, "config/bound.toml").expect("the bundled defaults parse (tested)"),
            set_keys: Default::default(),
        }
    }

    /// The defaults with `text` laid over them; `source_name` labels errors.
    pub fn with_overrides(text: &str, source_name: &str) -> Result<Config, ConfigError> {
        Config::defaults().overlaid(text, source_name)
    }

    /// This configuration with `text` laid over it (a second layer: e.g. an experiment's
    /// conditions, then the user's file); `source_name` labels errors.
    pub fn overlaid(mut self, text: &str, source_name: &str) -> Result<Config, ConfigError> {
        overlay(&mut self.table, parse(text, source_name)?, "", source_name, &mut self.set_keys)?;
        Ok(self)
    }

    /// Whether a layer over the defaults (an experiment's conditions, a user's file) set
    /// `key` of `section` (`section` may be dotted: `planner.falling_torque`).
    pub fn is_set(&self, section: &str, key: &str) -> bool {
        self.set_keys.contains(&format!("{section}.{key}"))
    }

    /// The defaults, with the file laid over them when one is given.
    pub fn load(path: Option<&Path>) -> Result<Config, ConfigError> {
        match path {
            None => Ok(Config::defaults()),
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .map_err(|cause| ConfigError::Io { path: p.display().to_string(), cause })?;
                Config::with_overrides(&text, &p.display().to_string())
            }
        }
    }

    /// One key of a section: for a setting that one part of the stack reads from
    /// another's section, so each fact has one key (gravity and the control tick in
    /// `[sim]`, the damping gain in `[driver]`).
    pub fn key<T: DeserializeOwned>(&self, section: &str, key: &str) -> Result<T, ConfigError> {
        let value =
            self.table.get(section).and_then(|s| s.get(key)).cloned().ok_or_else(|| ConfigError::Section {
                section: section.into(),
                message: format!("'{key}' is missing"),
            })?;
        value.try_into().map_err(|e: toml::de::Error| ConfigError::Section {
            section: section.into(),
            message: format!("'{key}': {e}"),
        })
    }

    /// Section `name` as `T`.
    pub fn section<T: DeserializeOwned>(&self, name: &str) -> Result<T, ConfigError> {
        let value = self.table.get(name).cloned().unwrap_or(Value::Table(Table::new()));
        value
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Section { section: name.into(), message: e.to_string() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Only deserialized, to see that unknown fields are refused.
    #[allow(dead_code)]
    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    struct Probe {
        dt_s: f64,
        friction: f64,
    }

    #[derive(serde::Deserialize)]
    struct Partial {
        dt_s: f64,
    }

    #[test]
    fn defaults_parse_and_overrides_apply() {
        let d: Partial = Config::defaults().section("sim").unwrap();
        assert_eq!(d.dt_s, 0.001);
        let c = Config::with_overrides("[sim]\nfriction = 1\n", "user.toml").unwrap();
        let t = c.table["sim"]["friction"].as_float();
        assert_eq!(t, Some(1.0), "an integer is accepted for a float");
        let e = Config::with_overrides("[sim]\nfrictoin = 0.5\n", "user.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "in user.toml: 'sim.frictoin' is not a setting of bound (see config/bound.toml for the known keys)"
        );
        let e = Config::with_overrides("[sim]\ndt_s = \"fast\"\n", "user.toml").unwrap_err();
        assert!(e.to_string().contains("'sim.dt_s' should be float, not string"), "{e}");
        assert!(Config::with_overrides("[sim", "user.toml").unwrap_err().to_string().contains("not valid TOML"));
        // Layers: a later one wins, an earlier one's other keys stay.
        let two = Config::with_overrides("[sim]\nfriction = 0.6\ndt_s = 0.002\n", "a.toml")
            .and_then(|c| c.overlaid("[sim]\nfriction = 0.7\n", "b.toml"))
            .unwrap();
        assert_eq!(two.table["sim"]["friction"].as_float(), Some(0.7));
        assert!(two.is_set("sim", "friction") && !two.is_set("sim", "gravity_mps2"));
        assert!(!Config::defaults().is_set("sim", "friction"), "the defaults set nothing over themselves");
        assert_eq!(two.table["sim"]["dt_s"].as_float(), Some(0.002));
        // Deserializing a section into a narrower type with deny_unknown_fields is an error.
        assert!(Config::defaults().section::<Probe>("sim").is_err());
    }
}
