//! Emits Rust types for a schema.
//!
//! Naming: a package becomes a module (dots become `_`), a struct becomes
//! CamelCase with a trailing `_t` dropped (`a1_state_t` -> `A1State`),
//! members keep their schema names (Rust keywords as raw identifiers), and
//! constants become associated constants. Fixed arrays are Rust arrays,
//! variable arrays `Vec`s; a variable array's length member stays a field
//! and `encode` checks that it matches.

use crate::ast::{ConstValue, Dim, Member, Primitive, Schema, Struct, TypeRef};
use crate::fingerprint::fingerprint;
use std::collections::BTreeMap;
use std::fmt::Write;

/// The Rust type name of a struct.
pub fn type_name(lcm_name: &str) -> String {
    let stem = lcm_name.strip_suffix("_t").filter(|s| !s.is_empty()).unwrap_or(lcm_name);
    let mut out = String::new();
    let mut upper = true;
    for c in stem.chars() {
        if c == '_' {
            upper = true;
        } else if upper {
            out.extend(c.to_uppercase());
            upper = false;
        } else {
            out.push(c);
        }
    }
    out
}

/// The Rust module of a package (`""` for none).
pub fn module_name(package: &str) -> String {
    package.replace('.', "_")
}

const KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "dyn", "else", "enum", "extern", "false", "fn", "for", "if",
    "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return", "static", "struct", "trait",
    "true", "type", "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "gen", "macro",
    "override", "priv", "try", "typeof", "unsized", "virtual", "yield",
];

/// A member name usable as a Rust identifier.
pub fn field_name(name: &str) -> String {
    match name {
        "self" | "Self" | "super" | "crate" => format!("{name}_"),
        n if KEYWORDS.contains(&n) => format!("r#{n}"),
        n => n.to_string(),
    }
}

fn rust_primitive(p: Primitive) -> &'static str {
    match p {
        Primitive::Int8 => "i8",
        Primitive::Int16 => "i16",
        Primitive::Int32 => "i32",
        Primitive::Int64 => "i64",
        Primitive::Byte => "u8",
        Primitive::Float => "f32",
        Primitive::Double => "f64",
        Primitive::String => "::std::string::String",
        Primitive::Boolean => "bool",
    }
}

/// Path from the module of `from_package` to the struct `full_name`.
fn struct_path(schema: &Schema, from_package: &str, full_name: &str) -> String {
    let s = schema.get(full_name).expect("schema references are checked");
    let up = if from_package.is_empty() { "" } else { "super::" };
    if s.package.is_empty() {
        format!("{up}{}", type_name(&s.name))
    } else {
        format!("{up}{}::{}", module_name(&s.package), type_name(&s.name))
    }
}

struct Emitter<'a> {
    schema: &'a Schema,
    package: &'a str,
}

impl Emitter<'_> {
    fn elem_type(&self, ty: &TypeRef) -> String {
        match ty {
            TypeRef::Primitive(p) => rust_primitive(*p).to_string(),
            TypeRef::Struct(name) => struct_path(self.schema, self.package, name),
        }
    }

    fn member_type(&self, ty: &TypeRef, dims: &[Dim]) -> String {
        match dims.split_first() {
            None => self.elem_type(ty),
            Some((Dim::Const { size, .. }, rest)) => format!("[{}; {size}]", self.member_type(ty, rest)),
            Some((Dim::Var { .. }, rest)) => format!("::std::vec::Vec<{}>", self.member_type(ty, rest)),
        }
    }

    fn default_expr(&self, ty: &TypeRef, dims: &[Dim]) -> String {
        match dims.split_first() {
            None => match ty {
                TypeRef::Primitive(Primitive::String) => "::std::string::String::new()".into(),
                TypeRef::Primitive(Primitive::Boolean) => "false".into(),
                TypeRef::Primitive(Primitive::Float | Primitive::Double) => "0.0".into(),
                TypeRef::Primitive(_) => "0".into(),
                TypeRef::Struct(_) => "::core::default::Default::default()".into(),
            },
            Some((Dim::Const { .. }, rest)) => {
                format!("::core::array::from_fn(|_| {})", self.default_expr(ty, rest))
            }
            Some((Dim::Var { .. }, _)) => "::std::vec::Vec::new()".into(),
        }
    }

    /// Statements that write `expr` (a reference) with `dims` left to loop over.
    fn encode_stmts(&self, out: &mut String, m: &Member, expr: &str, dims: &[Dim], depth: usize) {
        let indent = "        ".to_string() + &"    ".repeat(depth);
        let field = &m.name;
        match dims.split_first() {
            None => {
                let stmt = match &m.ty {
                    TypeRef::Primitive(Primitive::String) => format!("enc.put_string({expr}, \"{field}\")?;"),
                    TypeRef::Primitive(p) => format!("enc.put_{}(*{expr});", put_suffix(*p)),
                    TypeRef::Struct(_) => format!("::lcm_codec::Message::encode_body({expr}, enc)?;"),
                };
                writeln!(out, "{indent}{stmt}").unwrap();
            }
            Some((dim, rest)) => {
                if let Dim::Var { member } = dim {
                    writeln!(
                        out,
                        "{indent}::lcm_codec::Encoder::check_len(self.{} as i64, ({expr}).len(), \"{field}\", \"{member}\")?;",
                        field_name(member)
                    )
                    .unwrap();
                }
                let var = format!("x{depth}");
                writeln!(out, "{indent}for {var} in ({expr}).iter() {{").unwrap();
                self.encode_stmts(out, m, &var, rest, depth + 1);
                writeln!(out, "{indent}}}").unwrap();
            }
        }
    }

    /// An expression that reads a value with `dims` left.
    fn decode_expr(&self, m: &Member, dims: &[Dim]) -> String {
        match dims.split_first() {
            None => match &m.ty {
                TypeRef::Primitive(p) => format!("dec.{}()?", put_suffix(*p)),
                TypeRef::Struct(name) => format!(
                    "<{} as ::lcm_codec::Message>::decode_body(dec)?",
                    struct_path(self.schema, self.package, name)
                ),
            },
            Some((Dim::Const { .. }, rest)) => format!(
                "{{ let mut a: {} = {}; for x in a.iter_mut() {{ *x = {}; }} a }}",
                self.member_type(&m.ty, dims),
                self.default_expr(&m.ty, dims),
                self.decode_expr(m, rest)
            ),
            Some((Dim::Var { member }, rest)) => {
                let min = self.schema.min_elem_bytes(&m.ty, rest);
                format!(
                    "{{ let n = dec.array_len(m_{member} as i64, {min}, \"{}\")?; let mut v = ::std::vec::Vec::with_capacity(n); for _ in 0..n {{ v.push({}); }} v }}",
                    m.name,
                    self.decode_expr(m, rest)
                )
            }
        }
    }

    /// Statements that decode a value with `dims` left into a place, reusing what it
    /// holds. `call` names the place for method calls (`self.f`, `x0`), `lvalue` for
    /// assignment (`self.f`, `*x0`).
    fn decode_into_stmts(&self, out: &mut String, m: &Member, call: &str, lvalue: &str, dims: &[Dim], depth: usize) {
        let indent = "        ".to_string() + &"    ".repeat(depth);
        match dims.split_first() {
            None => {
                let stmt = match &m.ty {
                    TypeRef::Primitive(Primitive::String) => format!("dec.string_into(&mut {lvalue})?;"),
                    TypeRef::Primitive(p) => format!("{lvalue} = dec.{}()?;", put_suffix(*p)),
                    TypeRef::Struct(_) => format!("::lcm_codec::Message::decode_body_into(&mut {lvalue}, dec)?;"),
                };
                writeln!(out, "{indent}{stmt}").unwrap();
            }
            Some((Dim::Const { .. }, rest)) => {
                let var = format!("x{depth}");
                writeln!(out, "{indent}for {var} in {call}.iter_mut() {{").unwrap();
                self.decode_into_stmts(out, m, &var, &format!("*{var}"), rest, depth + 1);
                writeln!(out, "{indent}}}").unwrap();
            }
            Some((Dim::Var { member }, rest)) => {
                let min = self.schema.min_elem_bytes(&m.ty, rest);
                writeln!(
                    out,
                    "{indent}let n{depth} = dec.array_len(self.{} as i64, {min}, \"{}\")?;",
                    field_name(member),
                    m.name
                )
                .unwrap();
                writeln!(
                    out,
                    "{indent}{call}.truncate(n{depth}); while {call}.len() < n{depth} {{ {call}.push({}); }}",
                    self.default_expr(&m.ty, rest)
                )
                .unwrap();
                let var = format!("x{depth}");
                writeln!(out, "{indent}for {var} in {call}.iter_mut() {{").unwrap();
                self.decode_into_stmts(out, m, &var, &format!("*{var}"), rest, depth + 1);
                writeln!(out, "{indent}}}").unwrap();
            }
        }
    }

    fn emit_struct(&self, out: &mut String, s: &Struct) {
        let name = type_name(&s.name);
        let full = s.full_name();
        write_doc(out, "", s.doc.as_deref(), &format!("LCM type `{full}`."));
        writeln!(out, "#[derive(Debug, Clone, PartialEq)]\npub struct {name} {{").unwrap();
        for m in &s.members {
            write_doc(out, "    ", m.doc.as_deref(), "");
            writeln!(out, "    pub {}: {},", field_name(&m.name), self.member_type(&m.ty, &m.dims)).unwrap();
        }
        writeln!(out, "}}\n").unwrap();

        if !s.constants.is_empty() {
            writeln!(out, "impl {name} {{").unwrap();
            for c in &s.constants {
                write_doc(out, "    ", c.doc.as_deref(), "");
                let value = match c.value {
                    ConstValue::Int(v) => v.to_string(),
                    ConstValue::Float(v) => format!("{v:?}"),
                };
                writeln!(out, "    pub const {}: {} = {value};", c.name, rust_primitive(c.ty)).unwrap();
            }
            writeln!(out, "}}\n").unwrap();
        }

        writeln!(out, "impl ::core::default::Default for {name} {{\n    fn default() -> Self {{\n        Self {{")
            .unwrap();
        for m in &s.members {
            writeln!(out, "            {}: {},", field_name(&m.name), self.default_expr(&m.ty, &m.dims)).unwrap();
        }
        writeln!(out, "        }}\n    }}\n}}\n").unwrap();

        let fp = fingerprint(self.schema, &full);
        writeln!(out, "impl ::lcm_codec::Message for {name} {{").unwrap();
        writeln!(out, "    const TYPE_NAME: &'static str = \"{full}\";").unwrap();
        writeln!(out, "    const FINGERPRINT: u64 = 0x{fp:016x};\n").unwrap();
        let enc_var = if s.members.is_empty() { "_enc" } else { "enc" };
        writeln!(out, "    fn encode_body(&self, {enc_var}: &mut ::lcm_codec::Encoder) -> ::core::result::Result<(), ::lcm_codec::EncodeError> {{").unwrap();
        for m in &s.members {
            self.encode_stmts(out, m, &format!("&self.{}", field_name(&m.name)), &m.dims, 0);
        }
        writeln!(out, "        Ok(())\n    }}\n").unwrap();
        let dec_var = if s.members.is_empty() { "_dec" } else { "dec" };
        writeln!(out, "    fn decode_body({dec_var}: &mut ::lcm_codec::Decoder<'_>) -> ::core::result::Result<Self, ::lcm_codec::DecodeError> {{").unwrap();
        for m in &s.members {
            writeln!(out, "        let m_{} = {};", m.name, self.decode_expr(m, &m.dims)).unwrap();
        }
        writeln!(out, "        Ok(Self {{").unwrap();
        for m in &s.members {
            writeln!(out, "            {}: m_{},", field_name(&m.name), m.name).unwrap();
        }
        writeln!(out, "        }})\n    }}\n").unwrap();
        writeln!(out, "    fn decode_body_into(&mut self, {dec_var}: &mut ::lcm_codec::Decoder<'_>) -> ::core::result::Result<(), ::lcm_codec::DecodeError> {{").unwrap();
        for m in &s.members {
            let field = format!("self.{}", field_name(&m.name));
            self.decode_into_stmts(out, m, &field, &field, &m.dims, 0);
        }
        writeln!(out, "        Ok(())\n    }}\n}}\n").unwrap();
    }
}

/// The name suffix of the `Encoder::put_*` / `Decoder` method of a primitive.
fn put_suffix(p: Primitive) -> &'static str {
    match p {
        Primitive::String => "string",
        other => rust_primitive(other),
    }
}

fn write_doc(out: &mut String, indent: &str, doc: Option<&str>, fallback: &str) {
    let text = doc.unwrap_or(fallback);
    for line in text.lines().filter(|l| !l.is_empty()) {
        writeln!(out, "{indent}#[doc = {:?}]", format!(" {line}")).unwrap();
    }
}

/// Rust source for every struct of the schema, grouped in package modules,
/// followed by `TYPES`, a table of every type (name, fingerprint, round trip).
pub fn emit(schema: &Schema) -> String {
    let mut by_package: BTreeMap<&str, Vec<&Struct>> = BTreeMap::new();
    for s in &schema.structs {
        by_package.entry(s.package.as_str()).or_default().push(s);
    }
    let mut out = String::from("// Generated by lcm-gen-rs from .lcm files. Do not edit.\n\n");
    for (package, structs) in &by_package {
        let mut body = String::new();
        let emitter = Emitter { schema, package };
        for s in structs {
            emitter.emit_struct(&mut body, s);
        }
        if package.is_empty() {
            out.push_str(&body);
        } else {
            writeln!(out, "#[doc = \" LCM package `{package}`.\"]\npub mod {} {{\n", module_name(package)).unwrap();
            out.push_str(&body);
            out.push_str("}\n\n");
        }
    }
    out.push_str("/// Every type of the schema, for looking types up by fingerprint.\npub static TYPES: &[::lcm_codec::TypeInfo] = &[\n");
    for s in &schema.structs {
        let path = struct_path(schema, "", &s.full_name());
        writeln!(out, "    ::lcm_codec::TypeInfo::of::<{path}>(),").unwrap();
    }
    out.push_str("];\n");
    out
}
