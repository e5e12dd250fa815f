//! Generates the Rust types from every `.lcm` file in this folder.

use std::fmt::Write;
use std::path::PathBuf;

fn main() {
    let dir = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("lcmtypes/ is readable")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "lcm"))
        .collect();
    files.sort();
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
    }
    let schema = match lcm_gen_rs::parse::parse_files(&files) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error in the LCM schema: {e}");
            std::process::exit(1);
        }
    };
    let mut code = lcm_gen_rs::rust::emit(&schema);
    code.push_str("\n/// The schema sources, `(file name, text)`, for schema-driven tools.\npub static SCHEMA_SOURCES: &[(&str, &str)] = &[\n");
    for f in &files {
        let name = f.file_name().expect("file name").to_string_lossy();
        writeln!(code, "    ({name:?}, include_str!({:?})),", f.display().to_string()).unwrap();
    }
    code.push_str("];\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("types.rs");
    std::fs::write(&out, code).expect("OUT_DIR is writable");
}
