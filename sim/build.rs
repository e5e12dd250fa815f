//! Compiles the C++ shim against Debian's double-precision Bullet, and the C
//! shim against Debian's MuJoCo.

fn main() {
    bullet();
    mujoco();
}

fn bullet() {
    println!("cargo:rerun-if-changed=shim/bullet_shim.cpp");
    println!("cargo:rerun-if-changed=shim/bullet_shim.h");
    let bullet = pkg_config::Config::new().probe("bullet-float64").unwrap_or_else(|e| {
        eprintln!("Bullet (double precision) was not found through pkg-config ({e}).\nInstall it with `apt-get install libbullet-dev pkg-config` (./bound does this).");
        std::process::exit(1);
    });
    let mut build = cc::Build::new();
    build.cpp(true).file("shim/bullet_shim.cpp").flag_if_supported("-std=c++14").flag_if_supported("-w").opt_level(2);
    for dir in &bullet.include_paths {
        build.include(dir);
    }
    for (name, value) in &bullet.defines {
        build.define(name, value.as_deref());
    }
    // pkg-config's --cflags carries -DBT_USE_DOUBLE_PRECISION; keep it explicit,
    // since the define must match the -float64 libraries.
    build.define("BT_USE_DOUBLE_PRECISION", None);
    build.compile("bullet_shim");
}

/// Where Debian's libmujoco-dev puts MuJoCo's headers (it ships no pkg-config file).
const MUJOCO_HEADER: &str = "/usr/include/mujoco/mujoco.h";

fn mujoco() {
    println!("cargo:rerun-if-changed=shim/mujoco_shim.c");
    println!("cargo:rerun-if-changed=shim/mujoco_shim.h");
    if !std::path::Path::new(MUJOCO_HEADER).is_file() {
        eprintln!("MuJoCo was not found ({MUJOCO_HEADER} is missing).\nInstall it with `apt-get install libmujoco-dev` (./bound does this).");
        std::process::exit(1);
    }
    cc::Build::new().file("shim/mujoco_shim.c").flag_if_supported("-w").opt_level(2).compile("mujoco_shim");
    println!("cargo:rustc-link-lib=mujoco");
}
