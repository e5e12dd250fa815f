//! The checked schema: what the parser produces and every back end reads.

use std::collections::HashMap;
use std::path::PathBuf;

/// LCM's primitive types.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Primitive {
    Int8,
    Int16,
    Int32,
    Int64,
    Byte,
    Float,
    Double,
    String,
    Boolean,
}

impl Primitive {
    /// All primitives, for parsing and tests.
    pub const ALL: [Primitive; 9] = [
        Primitive::Int8,
        Primitive::Int16,
        Primitive::Int32,
        Primitive::Int64,
        Primitive::Byte,
        Primitive::Float,
        Primitive::Double,
        Primitive::String,
        Primitive::Boolean,
    ];

    /// The type's name in the LCM language (and in its fingerprint).
    pub fn lcm_name(self) -> &'static str {
        match self {
            Primitive::Int8 => "int8_t",
            Primitive::Int16 => "int16_t",
            Primitive::Int32 => "int32_t",
            Primitive::Int64 => "int64_t",
            Primitive::Byte => "byte",
            Primitive::Float => "float",
            Primitive::Double => "double",
            Primitive::String => "string",
            Primitive::Boolean => "boolean",
        }
    }

    pub fn from_lcm_name(name: &str) -> Option<Primitive> {
        Primitive::ALL.into_iter().find(|p| p.lcm_name() == name)
    }

    /// Integer types can hold a variable array's length.
    pub fn is_integer(self) -> bool {
        matches!(self, Primitive::Int8 | Primitive::Int16 | Primitive::Int32 | Primitive::Int64 | Primitive::Byte)
    }

    /// Bytes one value takes on the wire at the least (a string's prefix and NUL).
    pub fn min_wire_bytes(self) -> usize {
        match self {
            Primitive::Int8 | Primitive::Byte | Primitive::Boolean => 1,
            Primitive::Int16 => 2,
            Primitive::Int32 | Primitive::Float => 4,
            Primitive::Int64 | Primitive::Double => 8,
            Primitive::String => 5,
        }
    }
}

/// A member's element type, resolved: a primitive or a struct by full name.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum TypeRef {
    Primitive(Primitive),
    /// Full name `package.type` (or `type` for a struct with no package).
    Struct(String),
}

/// One array dimension.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Dim {
    /// `[3]` or `[0x10]`: fixed size; `token` is the size as written (it is hashed).
    Const { size: usize, token: String },
    /// `[n]`: size taken from the earlier integer member `n`.
    Var { member: String },
}

impl Dim {
    /// The size token as written, which the fingerprint hashes.
    pub fn token(&self) -> &str {
        match self {
            Dim::Const { token, .. } => token,
            Dim::Var { member } => member,
        }
    }
}

/// A struct member (a field on the wire).
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    pub name: String,
    pub ty: TypeRef,
    /// Outermost first: `x[2][3]` is `[Const 2, Const 3]`.
    pub dims: Vec<Dim>,
    pub doc: Option<String>,
    pub line: usize,
}

/// A constant's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConstValue {
    Int(i64),
    Float(f64),
}

/// A `const` declaration: part of the type, not of the wire format.
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    pub name: String,
    pub ty: Primitive,
    pub value: ConstValue,
    pub doc: Option<String>,
}

/// A struct of the schema.
#[derive(Debug, Clone, PartialEq)]
pub struct Struct {
    /// Package, `""` when the file declares none.
    pub package: String,
    pub name: String,
    pub doc: Option<String>,
    pub members: Vec<Member>,
    pub constants: Vec<Constant>,
    pub file: PathBuf,
    pub line: usize,
}

impl Struct {
    /// `package.name`, or `name` without a package.
    pub fn full_name(&self) -> String {
        if self.package.is_empty() {
            self.name.clone()
        } else {
            format!("{}.{}", self.package, self.name)
        }
    }

    pub fn member(&self, name: &str) -> Option<&Member> {
        self.members.iter().find(|m| m.name == name)
    }
}

/// Every struct of a set of `.lcm` files, with all references checked.
#[derive(Debug, Clone, Default)]
pub struct Schema {
    pub structs: Vec<Struct>,
    index: HashMap<String, usize>,
}

impl Schema {
    /// Builds the index; the parser calls this after checking the structs.
    pub(crate) fn from_structs(structs: Vec<Struct>) -> Schema {
        let index = structs.iter().enumerate().map(|(i, s)| (s.full_name(), i)).collect();
        Schema { structs, index }
    }

    /// The struct with this full name (`package.type`).
    pub fn get(&self, full_name: &str) -> Option<&Struct> {
        self.index.get(full_name).map(|&i| &self.structs[i])
    }

    /// Fingerprint of every struct, keyed by fingerprint, for recognising traffic.
    pub fn by_fingerprint(&self) -> HashMap<u64, &Struct> {
        self.structs.iter().map(|s| (crate::fingerprint::fingerprint(self, &s.full_name()), s)).collect()
    }

    /// Smallest encoded size of one value of `ty` (variable arrays empty).
    pub fn min_wire_bytes(&self, ty: &TypeRef) -> usize {
        self.min_wire_bytes_inner(ty, &mut Vec::new())
    }

    fn min_wire_bytes_inner(&self, ty: &TypeRef, stack: &mut Vec<String>) -> usize {
        match ty {
            TypeRef::Primitive(p) => p.min_wire_bytes(),
            TypeRef::Struct(name) => {
                if stack.contains(name) {
                    return 0;
                }
                let Some(s) = self.get(name) else { return 0 };
                stack.push(name.clone());
                let total = s.members.iter().map(|m| self.member_min_bytes(&m.ty, &m.dims, stack)).sum();
                stack.pop();
                total
            }
        }
    }

    fn member_min_bytes(&self, ty: &TypeRef, dims: &[Dim], stack: &mut Vec<String>) -> usize {
        let mut count = 1usize;
        for d in dims {
            match d {
                Dim::Const { size, .. } => count = count.saturating_mul(*size),
                Dim::Var { .. } => return 0,
            }
        }
        count.saturating_mul(self.min_wire_bytes_inner(ty, stack))
    }

    /// Smallest encoded size of one element of an array whose remaining dims are `dims`.
    pub fn min_elem_bytes(&self, ty: &TypeRef, dims: &[Dim]) -> usize {
        self.member_min_bytes(ty, dims, &mut Vec::new())
    }
}
