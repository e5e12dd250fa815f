//! Schema-driven encoding and decoding of messages as JSON values.
//!
//! No generated code is needed: any struct of a [`Schema`] can be shown
//! (spy, log tools) or built from JSON (tests, command-line publishing).
//! Members become object keys by their schema names, nested structs
//! objects, arrays lists; 64-bit integers stay exact; non-finite floats
//! are the strings `"NaN"`, `"inf"` and `"-inf"` since JSON has no such
//! numbers.

use crate::ast::{Dim, Member, Primitive, Schema, TypeRef};
use crate::fingerprint::fingerprint;
use primitive_json::{read_prim, write_prim};
use serde_json::{Map, Value};
use thiserror::Error;

/// Why a message could not be decoded or encoded dynamically.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DynamicError {
    #[error("no struct named {0} in the schema")]
    UnknownType(String),
    #[error("fingerprint 0x{found:016x} is not {type_name} (0x{expected:016x})")]
    WrongFingerprint { type_name: String, expected: u64, found: u64 },
    #[error("message truncated at offset {0}")]
    Truncated(usize),
    #[error("{0} byte(s) left over after the message")]
    TrailingBytes(usize),
    #[error("field '{field}': {why}")]
    Field { field: String, why: String },
}

fn field_err(field: &str, why: impl Into<String>) -> DynamicError {
    DynamicError::Field { field: field.to_string(), why: why.into() }
}

/// Decodes a complete message (fingerprint first) of struct `type_name`.
pub fn decode(schema: &Schema, type_name: &str, bytes: &[u8]) -> Result<Value, DynamicError> {
    let expected = fingerprint(schema, type_name);
    if schema.get(type_name).is_none() {
        return Err(DynamicError::UnknownType(type_name.into()));
    }
    let mut r = Reader { buf: bytes, pos: 0 };
    let found = u64::from_be_bytes(r.take(8)?.try_into().expect("8 bytes"));
    if found != expected {
        return Err(DynamicError::WrongFingerprint { type_name: type_name.into(), expected, found });
    }
    let value = decode_struct(schema, type_name, &mut r)?;
    match bytes.len() - r.pos {
        0 => Ok(value),
        n => Err(DynamicError::TrailingBytes(n)),
    }
}

/// Encodes a JSON object as a complete message of struct `type_name`.
pub fn encode(schema: &Schema, type_name: &str, value: &Value) -> Result<Vec<u8>, DynamicError> {
    if schema.get(type_name).is_none() {
        return Err(DynamicError::UnknownType(type_name.into()));
    }
    let mut out = fingerprint(schema, type_name).to_be_bytes().to_vec();
    encode_struct(schema, type_name, value, &mut out)?;
    Ok(out)
}

struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], DynamicError> {
        if self.buf.len() - self.pos < n {
            return Err(DynamicError::Truncated(self.pos));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
}

fn decode_struct(schema: &Schema, name: &str, r: &mut Reader<'_>) -> Result<Value, DynamicError> {
    let s = schema.get(name).ok_or_else(|| DynamicError::UnknownType(name.into()))?;
    let mut obj = Map::new();
    for m in &s.members {
        let v = decode_dims(schema, m, &m.dims, &obj, r)?;
        obj.insert(m.name.clone(), v);
    }
    Ok(Value::Object(obj))
}

fn length_of(obj: &Map<String, Value>, member: &str) -> i64 {
    obj.get(member).and_then(Value::as_i64).unwrap_or(-1)
}

fn decode_dims(
    schema: &Schema,
    m: &Member,
    dims: &[Dim],
    obj: &Map<String, Value>,
    r: &mut Reader<'_>,
) -> Result<Value, DynamicError> {
    let Some((dim, rest)) = dims.split_first() else {
        return match &m.ty {
            TypeRef::Primitive(p) => read_prim(*p, r.take_for(*p)?).map_err(|why| field_err(&m.name, why)),
            TypeRef::Struct(child) => decode_struct(schema, child, r),
        };
    };
    let n = match dim {
        Dim::Const { size, .. } => *size,
        Dim::Var { member } => {
            let len = length_of(obj, member);
            let min = schema.min_elem_bytes(&m.ty, rest).max(1) as u64;
            let remaining = (r.buf.len() - r.pos) as u64;
            if len < 0 || (len as u64).saturating_mul(min) > remaining {
                return Err(field_err(
                    &m.name,
                    format!("length {len} from '{member}' is negative or exceeds the data"),
                ));
            }
            len as usize
        }
    };
    let mut items = Vec::with_capacity(n.min(r.buf.len() - r.pos + 1));
    for _ in 0..n {
        items.push(decode_dims(schema, m, rest, obj, r)?);
    }
    Ok(Value::Array(items))
}

impl<'a> Reader<'a> {
    /// The bytes of one primitive value (a string's length prefix decides its size).
    fn take_for(&mut self, p: Primitive) -> Result<&'a [u8], DynamicError> {
        if p != Primitive::String {
            return self.take(p.min_wire_bytes());
        }
        let start = self.pos;
        let len = i32::from_be_bytes(self.take(4)?.try_into().expect("4 bytes"));
        if len < 1 {
            return Err(field_err("string", format!("length prefix {len} at offset {start} is not positive")));
        }
        self.take(len as usize)?;
        Ok(&self.buf[start..self.pos])
    }
}

fn encode_struct(schema: &Schema, name: &str, value: &Value, out: &mut Vec<u8>) -> Result<(), DynamicError> {
    let s = schema.get(name).ok_or_else(|| DynamicError::UnknownType(name.into()))?;
    let obj = value.as_object().ok_or_else(|| field_err(name, "expected a JSON object with one key per member"))?;
    for m in &s.members {
        let v = obj.get(&m.name).ok_or_else(|| field_err(&m.name, "missing"))?;
        encode_dims(schema, m, &m.dims, v, obj, out)?;
    }
    Ok(())
}

fn encode_dims(
    schema: &Schema,
    m: &Member,
    dims: &[Dim],
    v: &Value,
    obj: &Map<String, Value>,
    out: &mut Vec<u8>,
) -> Result<(), DynamicError> {
    let Some((dim, rest)) = dims.split_first() else {
        return match &m.ty {
            TypeRef::Primitive(p) => write_prim(*p, v, out).map_err(|why| field_err(&m.name, why)),
            TypeRef::Struct(child) => encode_struct(schema, child, v, out),
        };
    };
    let items = v.as_array().ok_or_else(|| field_err(&m.name, "expected a JSON list"))?;
    let want = match dim {
        Dim::Const { size, .. } => *size as i64,
        Dim::Var { member } => length_of(obj, member),
    };
    if want != items.len() as i64 {
        return Err(field_err(&m.name, format!("has {} element(s), the schema needs {want}", items.len())));
    }
    items.iter().try_for_each(|item| encode_dims(schema, m, rest, item, obj, out))
}

/// Conversions between one primitive's wire bytes and JSON.
mod primitive_json {
    use crate::ast::Primitive;
    use serde_json::{Number, Value};

    fn float_json(v: f64) -> Value {
        if v.is_nan() {
            Value::String("NaN".into())
        } else if v.is_infinite() {
            Value::String(if v > 0.0 { "inf" } else { "-inf" }.into())
        } else {
            Number::from_f64(v).map(Value::Number).expect("finite")
        }
    }

    fn json_float(v: &Value) -> Result<f64, String> {
        match v {
            Value::Number(n) => n.as_f64().ok_or_else(|| "not a number".to_string()),
            Value::String(s) if s == "NaN" => Ok(f64::NAN),
            Value::String(s) if s == "inf" => Ok(f64::INFINITY),
            Value::String(s) if s == "-inf" => Ok(f64::NEG_INFINITY),
            other => Err(format!("expected a number, found {other}")),
        }
    }

    fn json_int(v: &Value, min: i64, max: i64) -> Result<i64, String> {
        let i = v.as_i64().ok_or_else(|| format!("expected an integer, found {v}"))?;
        if i < min || i > max {
            return Err(format!("{i} is out of range {min}..={max}"));
        }
        Ok(i)
    }

    /// `bytes` is exactly one value's encoding (a string with its prefix).
    pub fn read_prim(p: Primitive, bytes: &[u8]) -> Result<Value, String> {
        Ok(match p {
            Primitive::Int8 => Value::from(bytes[0] as i8),
            Primitive::Byte => Value::from(bytes[0]),
            Primitive::Boolean => Value::Bool(bytes[0] != 0),
            Primitive::Int16 => Value::from(i16::from_be_bytes([bytes[0], bytes[1]])),
            Primitive::Int32 => Value::from(i32::from_be_bytes(bytes.try_into().expect("4"))),
            Primitive::Int64 => Value::from(i64::from_be_bytes(bytes.try_into().expect("8"))),
            Primitive::Float => {
                let f = f32::from_bits(u32::from_be_bytes(bytes.try_into().expect("4")));
                // Shortest decimal of the f32 value: 0.1f32 shows as 0.1.
                float_json(f.to_string().parse::<f64>().unwrap_or(f as f64))
            }
            Primitive::Double => float_json(f64::from_bits(u64::from_be_bytes(bytes.try_into().expect("8")))),
            Primitive::String => {
                let (last, text) = bytes[4..].split_last().ok_or("empty string encoding")?;
                if *last != 0 {
                    return Err("string is not NUL-terminated".into());
                }
                Value::String(String::from_utf8(text.to_vec()).map_err(|_| "string is not valid UTF-8")?)
            }
        })
    }

    pub fn write_prim(p: Primitive, v: &Value, out: &mut Vec<u8>) -> Result<(), String> {
        match p {
            Primitive::Int8 => out.push(json_int(v, i8::MIN.into(), i8::MAX.into())? as i8 as u8),
            Primitive::Byte => out.push(json_int(v, 0, 255)? as u8),
            Primitive::Boolean => {
                out.push(u8::from(v.as_bool().ok_or_else(|| format!("expected true or false, found {v}"))?))
            }
            Primitive::Int16 => out.extend((json_int(v, i16::MIN.into(), i16::MAX.into())? as i16).to_be_bytes()),
            Primitive::Int32 => out.extend((json_int(v, i32::MIN.into(), i32::MAX.into())? as i32).to_be_bytes()),
            Primitive::Int64 => out.extend(json_int(v, i64::MIN, i64::MAX)?.to_be_bytes()),
            Primitive::Float => out.extend((json_float(v)? as f32).to_bits().to_be_bytes()),
            Primitive::Double => out.extend(json_float(v)?.to_bits().to_be_bytes()),
            Primitive::String => {
                let s = v.as_str().ok_or_else(|| format!("expected a string, found {v}"))?;
                if s.contains('\0') {
                    return Err("string contains a NUL byte".into());
                }
                out.extend(((s.len() + 1) as i32).to_be_bytes());
                out.extend(s.as_bytes());
                out.push(0);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::parse_files;
    use std::path::PathBuf;

    fn testdata() -> (Schema, String) {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/testdata/lcm");
        let schema = parse_files(&[dir.join("example_t.lcm"), dir.join("nested.lcm")]).unwrap();
        let expected = std::fs::read_to_string(dir.join("expected.txt")).unwrap();
        let hex = expected
            .lines()
            .find_map(|l| l.strip_prefix("example_t_bytes "))
            .expect("example_t_bytes line")
            .trim()
            .to_string();
        (schema, hex)
    }

    fn unhex(s: &str) -> Vec<u8> {
        (0..s.len()).step_by(2).map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap()).collect()
    }

    #[test]
    fn decodes_and_encodes_the_lcm_gen_test_vector() {
        let (schema, hex) = testdata();
        let bytes = unhex(&hex);
        let v = decode(&schema, "exlcm.example_t", &bytes).unwrap();
        let expected = serde_json::json!({
            "timestamp": 0x0102030405060708i64, "position": [1.0, 2.0, 3.0],
            "orientation": [1.0, 0.0, 0.0, 0.0], "num_ranges": 2, "ranges": [1, -2],
            "name": "hi", "enabled": true
        });
        assert_eq!(v, expected);
        assert_eq!(encode(&schema, "exlcm.example_t", &expected).unwrap(), bytes);
    }

    #[test]
    fn rejects_bad_input_with_reasons() {
        let (schema, hex) = testdata();
        let bytes = unhex(&hex);
        assert!(matches!(decode(&schema, "exlcm.example_t", &bytes[..40]), Err(DynamicError::Truncated(_))));
        let mut long = bytes.clone();
        long.push(0);
        assert_eq!(decode(&schema, "exlcm.example_t", &long), Err(DynamicError::TrailingBytes(1)));
        assert!(matches!(decode(&schema, "exlcm.point_t", &bytes), Err(DynamicError::WrongFingerprint { .. })));
        let bad = serde_json::json!({"x": 1.0});
        assert!(encode(&schema, "exlcm.point_t", &bad).unwrap_err().to_string().contains("'y': missing"));
    }
}
