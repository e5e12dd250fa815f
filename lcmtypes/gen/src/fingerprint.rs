//! Fingerprints exactly as Debian's `lcm-gen` 1.3.1 computes them.
//!
//! The base hash mixes member names, primitive type names and array
//! dimensions (mode and size token as written); the fingerprint adds the
//! fingerprints of nested struct types, cutting recursion at the types
//! already on the stack, and rotates left by one. Struct and package names
//! are not hashed.

use crate::ast::{Dim, Schema, Struct, TypeRef};

/// Initial value of every base hash, as in `lcm-gen`.
const HASH_SEED: i64 = 0x1234_5678;

/// One mixing step: `((v << 8) ^ (v >> 55)) + c`, arithmetic shift, wrapping.
fn update(v: i64, c: i8) -> i64 {
    ((v << 8) ^ (v >> 55)).wrapping_add(i64::from(c))
}

/// Mixes a string: its length (as `lcm-gen`'s signed char), then each byte.
fn update_str(v: i64, s: &str) -> i64 {
    let v = update(v, s.len() as u8 as i8);
    s.bytes().fold(v, |v, b| update(v, b as i8))
}

/// The base hash of one struct (no nested types).
pub fn base_hash(s: &Struct) -> u64 {
    let mut v = HASH_SEED;
    for m in &s.members {
        v = update_str(v, &m.name);
        if let TypeRef::Primitive(p) = m.ty {
            v = update_str(v, p.lcm_name());
        }
        v = update(v, m.dims.len() as u8 as i8);
        for d in &m.dims {
            let mode = match d {
                Dim::Const { .. } => 0,
                Dim::Var { .. } => 1,
            };
            v = update(v, mode);
            v = update_str(v, d.token());
        }
    }
    v as u64
}

/// The fingerprint of struct `full_name` (0 if the schema has no such struct).
pub fn fingerprint(schema: &Schema, full_name: &str) -> u64 {
    recursive(schema, full_name, &mut Vec::new())
}

fn recursive<'a>(schema: &'a Schema, name: &'a str, stack: &mut Vec<&'a str>) -> u64 {
    let Some(s) = schema.get(name) else { return 0 };
    if stack.contains(&name) {
        return 0;
    }
    stack.push(name);
    let mut h = base_hash(s);
    for m in &s.members {
        if let TypeRef::Struct(child) = &m.ty {
            h = h.wrapping_add(recursive(schema, child, stack));
        }
    }
    stack.pop();
    h.rotate_left(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::parse_files;
    use std::path::PathBuf;

    fn testdata() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/testdata/lcm")
    }

    /// `expected.txt` lines: `type base_hash fingerprint` in hex, from Debian's lcm-gen.
    #[test]
    fn matches_debian_lcm_gen_test_vectors() {
        let dir = testdata();
        let schema = parse_files(&[dir.join("example_t.lcm"), dir.join("nested.lcm")]).unwrap();
        let expected = std::fs::read_to_string(dir.join("expected.txt")).unwrap();
        let mut checked = 0;
        for line in expected.lines().filter(|l| !l.starts_with('#')) {
            let cols: Vec<&str> = line.split_whitespace().collect();
            if cols.len() != 3 || cols[0].ends_with("_bytes") {
                continue;
            }
            let s = schema.get(cols[0]).unwrap_or_else(|| panic!("{} not parsed", cols[0]));
            assert_eq!(format!("{:016x}", base_hash(s)), cols[1], "base hash of {}", cols[0]);
            assert_eq!(format!("{:016x}", fingerprint(&schema, cols[0])), cols[2], "fingerprint of {}", cols[0]);
            checked += 1;
        }
        assert_eq!(checked, 4, "expected.txt should list four types");
    }
}
