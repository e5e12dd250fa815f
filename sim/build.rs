//! Compiles the C++ shim against Debian's double-precision Bullet.

fn main() {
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
