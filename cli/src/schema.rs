//! The schema the tools decode with: bound's own types plus a user's files.

use anyhow::{Context, Result};
use lcm_gen_rs::{fingerprint::fingerprint, Schema};
use std::collections::HashMap;
use std::path::PathBuf;

/// A schema with a fingerprint index, for recognising and decoding traffic.
pub struct Catalog {
    pub schema: Schema,
    by_fingerprint: HashMap<u64, String>,
}

/// What a payload turned out to be.
pub enum Decoded {
    /// A known type, decoded.
    Message { type_name: String, value: serde_json::Value },
    /// A known fingerprint whose body did not decode.
    Malformed { type_name: String, error: String },
    /// No known type has this fingerprint (or the payload is under 8 bytes).
    Unknown,
}

impl Catalog {
    pub fn load(extra: &[PathBuf]) -> Result<Catalog> {
        let schema = bound_types::schema_with(extra).context("cannot read the LCM types")?;
        let by_fingerprint = schema
            .structs
            .iter()
            .map(|s| {
                let name = s.full_name();
                (fingerprint(&schema, &name), name)
            })
            .collect();
        Ok(Catalog { schema, by_fingerprint })
    }

    /// Every type with its fingerprint, sorted by name.
    pub fn types(&self) -> Vec<(String, u64)> {
        let mut v: Vec<(String, u64)> = self.by_fingerprint.iter().map(|(fp, n)| (n.clone(), *fp)).collect();
        v.sort();
        v
    }

    pub fn decode(&self, payload: &[u8]) -> Decoded {
        let Some(type_name) = lcm_codec::fingerprint_of(payload).and_then(|fp| self.by_fingerprint.get(&fp)) else {
            return Decoded::Unknown;
        };
        match lcm_gen_rs::dynamic::decode(&self.schema, type_name, payload) {
            Ok(value) => Decoded::Message { type_name: type_name.clone(), value },
            Err(e) => Decoded::Malformed { type_name: type_name.clone(), error: e.to_string() },
        }
    }
}
