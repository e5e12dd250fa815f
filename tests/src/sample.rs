//! Deterministic sample messages, the same on the Rust and the C side.
//!
//! Every primitive leaf of a message, in declaration order (arrays
//! row-major, nested structs depth first), gets a value from a running
//! counter `k`; a member that sizes a variable array is always 2. The
//! values are exact in their types, so both sides agree bit for bit.

use lcm_gen_rs::{Dim, Primitive, Schema, Struct, TypeRef};
use serde_json::{json, Value};
use std::collections::HashSet;
use std::fmt::Write;

/// The length every variable array gets.
pub const VAR_LEN: i64 = 2;

fn length_members(s: &Struct) -> HashSet<&str> {
    s.members
        .iter()
        .flat_map(|m| m.dims.iter())
        .filter_map(|d| match d {
            Dim::Var { member } => Some(member.as_str()),
            Dim::Const { .. } => None,
        })
        .collect()
}

/// The value of leaf `k` of type `p`, as JSON.
pub fn leaf_json(p: Primitive, k: i64) -> Value {
    match p {
        Primitive::Int8 => json!(k % 120 - 60),
        Primitive::Int16 => json!(k * 3 - 1000),
        Primitive::Int32 => json!(k * 100_003 - 7),
        Primitive::Int64 => json!(k * (1i64 << 40) + 3),
        Primitive::Byte => json!((k * 5) % 256),
        Primitive::Float => json!(k as f64 * 0.5 + 0.25),
        Primitive::Double => json!(k as f64 * 0.125 - 3.0),
        Primitive::Boolean => json!(k % 2 == 1),
        Primitive::String => json!(format!("s{k}")),
    }
}

/// The C expression for leaf `k` (a C variable named `k`) of type `p`.
fn leaf_c(p: Primitive) -> &'static str {
    match p {
        Primitive::Int8 => "(int8_t)(k % 120 - 60)",
        Primitive::Int16 => "(int16_t)(k * 3 - 1000)",
        Primitive::Int32 => "(int32_t)(k * 100003 - 7)",
        Primitive::Int64 => "((int64_t)k * ((int64_t)1 << 40) + 3)",
        Primitive::Byte => "(uint8_t)((k * 5) % 256)",
        Primitive::Float => "(float)(k * 0.5 + 0.25)",
        Primitive::Double => "(double)(k * 0.125 - 3.0)",
        Primitive::Boolean => "(int8_t)(k % 2 == 1)",
        Primitive::String => "sample_string(k)",
    }
}

/// The sample of struct `name` as JSON (what `bound spy` should show).
pub fn sample_json(schema: &Schema, name: &str) -> Value {
    let mut k = 0;
    struct_json(schema, name, &mut k)
}

fn struct_json(schema: &Schema, name: &str, k: &mut i64) -> Value {
    let s = schema.get(name).expect("type in schema");
    let lengths = length_members(s);
    let mut obj = serde_json::Map::new();
    for m in &s.members {
        let v = if lengths.contains(m.name.as_str()) {
            *k += 1;
            json!(VAR_LEN)
        } else {
            dims_json(schema, &m.ty, &m.dims, k)
        };
        obj.insert(m.name.clone(), v);
    }
    Value::Object(obj)
}

fn dims_json(schema: &Schema, ty: &TypeRef, dims: &[Dim], k: &mut i64) -> Value {
    match dims.split_first() {
        None => match ty {
            TypeRef::Primitive(p) => {
                let v = leaf_json(*p, *k);
                *k += 1;
                v
            }
            TypeRef::Struct(n) => struct_json(schema, n, k),
        },
        Some((d, rest)) => {
            let n = match d {
                Dim::Const { size, .. } => *size as i64,
                Dim::Var { .. } => VAR_LEN,
            };
            Value::Array((0..n).map(|_| dims_json(schema, ty, rest, k)).collect())
        }
    }
}

/// lcm-gen's C name of a struct: `package_name` with dots as underscores.
pub fn c_type(full_name: &str) -> String {
    full_name.replace('.', "_")
}

/// C functions `fill_<type>(type *p, int64_t *k)` for every struct, which
/// put the same sample into lcm-gen's C structs. Variable dimensions are
/// supported as the outermost dimension (all that bound's schema uses).
pub fn c_fill_functions(schema: &Schema) -> String {
    let mut out = String::from(
        "static char *sample_string(int64_t k) { char *s = malloc(32); snprintf(s, 32, \"s%lld\", (long long)k); return s; }\n",
    );
    for s in &schema.structs {
        writeln!(out, "static void fill_{0}({0} *p, int64_t *kp);", c_type(&s.full_name())).unwrap();
    }
    for s in &schema.structs {
        let lengths = length_members(s);
        writeln!(out, "static void fill_{0}({0} *p, int64_t *kp) {{\n    int64_t k;", c_type(&s.full_name())).unwrap();
        for m in &s.members {
            if lengths.contains(m.name.as_str()) {
                writeln!(out, "    p->{} = {VAR_LEN}; (*kp)++;", m.name).unwrap();
                continue;
            }
            let mut index = String::new();
            let mut closes = 0;
            for (depth, d) in m.dims.iter().enumerate() {
                let len = match d {
                    Dim::Const { size, .. } => size.to_string(),
                    Dim::Var { member } => {
                        assert_eq!(depth, 0, "{}: the C sample supports variable dims only outermost", m.name);
                        writeln!(out, "    p->{0} = calloc({VAR_LEN}, sizeof(*p->{0}));", m.name).unwrap();
                        format!("p->{member}")
                    }
                };
                writeln!(out, "    for (int i{depth} = 0; i{depth} < {len}; i{depth}++) {{").unwrap();
                write!(index, "[i{depth}]").unwrap();
                closes += 1;
            }
            let lhs = format!("p->{}{index}", m.name);
            match &m.ty {
                TypeRef::Primitive(p) => writeln!(out, "    k = (*kp)++; {lhs} = {};", leaf_c(*p)).unwrap(),
                TypeRef::Struct(n) => writeln!(out, "    fill_{}(&{lhs}, kp);", c_type(n)).unwrap(),
            }
            for _ in 0..closes {
                out.push_str("    }\n");
            }
        }
        out.push_str("    (void)k;\n}\n");
    }
    out
}
