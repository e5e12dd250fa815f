//! `bound spy --gui`: Debian's lcm-spy, with bound's types on its classpath.
//!
//! `/usr/bin/lcm-spy` passes `-Xincgc`, which Java 17 rejects, so the spy
//! is started directly (shared/design/lcm.md). The types jar is built
//! from the schema compiled into this binary with `lcm-gen -j` and `javac`,
//! and cached by content hash.

use anyhow::{bail, Context, Result};
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::process::Command;

const LCM_JAR: &str = "/usr/share/java/lcm.jar";
const JCHART_JAR: &str = "/usr/share/java/jchart2d.jar";
/// Debian's lcm-gen, by path: PyPI's `lcm` may put a different one on PATH.
const LCM_GEN: &str = "/usr/bin/lcm-gen";

fn require_file(path: &str, package: &str) -> Result<()> {
    if !Path::new(path).exists() {
        bail!("{path} is missing: install it with `apt-get install {package}` (./bound does this on first use)");
    }
    Ok(())
}

fn run_tool(cmd: &mut Command, what: &str) -> Result<()> {
    let out = cmd.output().with_context(|| format!("cannot run {what}: is it installed?"))?;
    if !out.status.success() {
        bail!("{what} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    }
    Ok(())
}

/// Builds (or finds cached) the jar of bound's types; returns its path.
pub fn types_jar(extra: &[PathBuf]) -> Result<PathBuf> {
    let mut sources: Vec<(String, String)> =
        bound_types::SCHEMA_SOURCES.iter().map(|(n, t)| (n.to_string(), t.to_string())).collect();
    for f in extra {
        let text = std::fs::read_to_string(f).with_context(|| format!("cannot read {}", f.display()))?;
        sources.push((f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(), text));
    }
    let mut h = std::collections::hash_map::DefaultHasher::new();
    sources.hash(&mut h);
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir)
        .join("bound/spy");
    let jar = cache.join(format!("types-{:016x}.jar", h.finish()));
    if jar.exists() {
        return Ok(jar);
    }
    require_file(LCM_JAR, "liblcm-java")?;
    require_file(LCM_GEN, "liblcm-bin")?;
    let work = cache.join(format!("build-{}", std::process::id()));
    let (lcm_dir, java_dir, class_dir) = (work.join("lcm"), work.join("java"), work.join("classes"));
    for d in [&lcm_dir, &java_dir, &class_dir] {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let mut lcm_files = Vec::new();
    for (i, (name, text)) in sources.iter().enumerate() {
        let p = lcm_dir.join(format!("{i}_{name}"));
        std::fs::write(&p, text)?;
        lcm_files.push(p);
    }
    run_tool(Command::new(LCM_GEN).arg("-j").arg("--jpath").arg(&java_dir).args(&lcm_files), "lcm-gen -j")?;
    let java_files = find_java(&java_dir)?;
    run_tool(Command::new("javac").args(["-nowarn", "-cp", LCM_JAR, "-d"]).arg(&class_dir).args(&java_files), "javac")?;
    let tmp = work.join("types.jar");
    run_tool(Command::new("jar").arg("cf").arg(&tmp).arg("-C").arg(&class_dir).arg("."), "jar")?;
    std::fs::rename(&tmp, &jar)?;
    let _ = std::fs::remove_dir_all(&work);
    Ok(jar)
}

fn find_java(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        if p.is_dir() {
            out.extend(find_java(&p)?);
        } else if p.extension().is_some_and(|x| x == "java") {
            out.push(p);
        }
    }
    Ok(out)
}

pub fn run(url: Option<&str>, extra: &[PathBuf], jar_only: bool) -> Result<()> {
    let jar = types_jar(extra)?;
    if jar_only {
        println!("{}", jar.display());
        return Ok(());
    }
    require_file(JCHART_JAR, "libjchart2d-java")?;
    if std::env::var_os("DISPLAY").is_none() {
        bail!(
            "lcm-spy is a graphical program and DISPLAY is not set: use `ssh -X`, or `bound spy` for the terminal view"
        );
    }
    let url = bound_bus::LcmUrl::resolve(url)?;
    let status = Command::new("java")
        .env("CLASSPATH", &jar)
        .args([
            "-Djava.net.preferIPv4Stack=true",
            "-cp",
            &format!("{LCM_JAR}:{JCHART_JAR}:{}", jar.display()),
            "lcm.spy.Spy",
        ])
        .arg(format!("--lcm-url={url}"))
        .status()
        .context("cannot start java: install default-jre")?;
    if !status.success() {
        bail!("lcm-spy exited with {status}");
    }
    Ok(())
}
