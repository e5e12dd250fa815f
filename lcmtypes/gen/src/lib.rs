//! `lcm-gen-rs`: the LCM type language, read and emitted in Rust.
//!
//! Debian's `lcm-gen` 1.3.1 has no Rust back end, so bound reads its own
//! `.lcm` files with this crate:
//!
//! - [`parse`] turns `.lcm` sources into a checked [`Schema`] (packages,
//!   structs, constants, all primitive types, nested structs, fixed,
//!   variable and multi-dimensional arrays, comments kept as docs);
//! - [`fingerprint`] computes the same 64-bit fingerprints as `lcm-gen`;
//! - [`rust`] emits Rust types implementing [`lcm_codec::Message`]
//!   (the runtime lives in the small `lcm-codec` crate);
//! - [`dynamic`] encodes and decodes any schema type to and from JSON
//!   without generated code, which is what `bound spy` and `bound log info`
//!   use to show traffic of any known type, including a user's own files.

pub mod ast;
pub mod dynamic;
pub mod fingerprint;
pub mod parse;
pub mod rust;

pub use ast::{ConstValue, Constant, Dim, Member, Primitive, Schema, Struct, TypeRef};
pub use parse::SchemaError;
