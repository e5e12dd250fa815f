//! `bound types`: one line per type, `package.type 0x<fingerprint>`.

use crate::schema::Catalog;
use anyhow::Result;
use std::path::PathBuf;

pub fn run(extra: &[PathBuf]) -> Result<()> {
    for (name, fp) in Catalog::load(extra)?.types() {
        println!("{name} 0x{fp:016x}");
    }
    Ok(())
}
