//! Java (lcm-gen -j, lcm.jar) and Python (lcm-gen -p, the lcm module)
//! programs: the same fingerprints, and what they publish `bound spy` shows.

use bound_tests::sample::sample_json;
use bound_tests::{
    bound_on, have, hex, lcm_gen, python_with_lcm, repo_root, require_private_netns, run_ok, schema, spawn_ready,
    spy_channel, spy_lines,
};
use lcm_gen_rs::fingerprint::fingerprint;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const LCM_JAR: &str = "/usr/share/java/lcm.jar";

fn java_classes() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        assert!(
            Path::new(LCM_JAR).exists() && have("javac"),
            "Java interop needs liblcm-java and a JDK (./bound installs them)"
        );
        let dir = tempfile::Builder::new().prefix("bound-java-").tempdir().unwrap().keep();
        let src = dir.join("src");
        lcm_gen(&["-j", "--jpath", &src.display().to_string()], &[]);
        let mut files = vec![repo_root().join("tests/interop/Interop.java")];
        files.extend(std::fs::read_dir(src.join("bound")).unwrap().map(|e| e.unwrap().path()));
        let classes = dir.join("classes");
        run_ok(Command::new("javac").args(["-nowarn", "-cp", LCM_JAR, "-d"]).arg(&classes).args(&files));
        classes
    })
}

fn java() -> Command {
    let mut c = Command::new("java");
    c.args(["-Djava.net.preferIPv4Stack=true", "-cp", &format!("{LCM_JAR}:{}", java_classes().display()), "Interop"]);
    c
}

fn python_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let ok = Command::new(python_with_lcm()).args(["-c", "import lcm"]).status().is_ok_and(|s| s.success());
        assert!(ok, "Python interop needs the lcm module: `./bound test` installs it in a virtual environment and sets BOUND_TEST_PYTHON");
        let dir = tempfile::Builder::new().prefix("bound-py-").tempdir().unwrap().keep();
        lcm_gen(&["-p", "--ppath", &dir.display().to_string()], &[]);
        dir
    })
}

fn python() -> Command {
    let mut c = Command::new(python_with_lcm());
    c.arg(repo_root().join("tests/interop/interop.py")).env("PYTHONPATH", python_dir());
    c
}

fn type_names() -> Vec<String> {
    schema().structs.iter().map(|s| s.full_name()).collect()
}

fn check_hashes(out: &[u8]) {
    let schema = schema();
    let text = String::from_utf8_lossy(out);
    assert_eq!(text.lines().count(), schema.structs.len(), "{text}");
    for line in text.lines() {
        let (name, fp) = line.split_once(' ').unwrap();
        assert_eq!(format!("{:016x}", fingerprint(&schema, name)), fp, "{name}");
    }
}

#[test]
fn java_fingerprints_equal_ours() {
    check_hashes(&run_ok(java().arg("hashes").args(type_names())).stdout);
}

#[test]
fn python_fingerprints_equal_ours() {
    check_hashes(&run_ok(python().arg("hashes").args(type_names())).stdout);
}

/// Publishes the sample of `type_name` with `publisher` and returns what the spy printed for
/// `channel`: the spy listens until it has heard the publisher's 10 messages (or a minute has
/// passed: a JVM that starts slowly on a loaded machine is waited for, not raced).
fn spy_while(url: &str, channel: &str, publish: impl FnOnce()) -> serde_json::Value {
    let spy = spawn_ready(bound_on(url).args(["spy", "--once", "--json", "--seconds", "60", "--count", "10"]));
    publish();
    let lines = spy_lines(&spy.wait_with_output().unwrap().stdout);
    spy_channel(&lines, channel).unwrap_or_else(|| panic!("spy heard nothing on {channel}: {lines:?}")).clone()
}

fn sample_hex(type_name: &str) -> String {
    let schema = schema();
    hex(&lcm_gen_rs::dynamic::encode(&schema, type_name, &sample_json(&schema, type_name)).unwrap())
}

#[test]
fn spy_shows_what_a_java_program_publishes() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17621?ttl=0";
    let t = "bound.leg_plan_t";
    let line = spy_while(url, "LEG_PLAN", || {
        run_ok(java().env("LCM_DEFAULT_URL", url).args(["publish", t, "LEG_PLAN", &sample_hex(t), "10"]));
    });
    assert_eq!(line["type"], t);
    assert_eq!(line["count"], 10);
    assert_eq!(line["last"], sample_json(&schema(), t));
}

#[test]
fn spy_shows_what_a_python_program_publishes() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17622?ttl=0";
    let t = "bound.state_estimate_t";
    let line = spy_while(url, "STATE_ESTIMATE", || {
        run_ok(python().env("LCM_DEFAULT_URL", url).args(["publish", t, "STATE_ESTIMATE", &sample_hex(t), "10"]));
    });
    assert_eq!(line["type"], t);
    assert_eq!(line["count"], 10);
    assert_eq!(line["last"], sample_json(&schema(), t));
}
