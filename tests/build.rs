//! Generates Rust types for the LCM test vectors in `../shared/testdata/lcm`.

use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let dir = manifest.join("../../shared/testdata/lcm");
    println!("cargo:rerun-if-changed={}", dir.display());
    let files = [dir.join("example_t.lcm"), dir.join("nested.lcm")];
    let schema = lcm_gen_rs::parse::parse_files(&files).unwrap_or_else(|e| {
        eprintln!(
            "the LCM test vectors are missing or bad ({e}); they live in ../shared/testdata/lcm beside the checkout"
        );
        std::process::exit(1);
    });
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("set by cargo")).join("testdata_types.rs");
    std::fs::write(out, lcm_gen_rs::rust::emit(&schema)).expect("OUT_DIR writable");
}
