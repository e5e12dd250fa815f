//! Helpers for bound's integration tests: the `bound` binary, the schema,
//! deterministic sample messages (as JSON and as C code that fills the same
//! values into lcm-gen's C structs), and running external programs.

pub mod live;
pub mod sample;
pub mod stalls;
pub mod wait;

pub use bound_bus::isolation::require_private_netns;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Types generated from `../shared/testdata/lcm` (package `exlcm`). The generator's patterns
/// are allowed past clippy as in `bound_types`.
#[allow(clippy::deref_addrof, clippy::needless_borrow, clippy::derivable_impls)]
pub mod testdata {
    include!(concat!(env!("OUT_DIR"), "/testdata_types.rs"));
}

/// Holds the machine for a test that times something: tests in one binary
/// run in parallel threads, and a busy neighbour skews rates on 2 cores.
pub fn exclusive() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `lcmtypes/*.lcm`, sorted.
pub fn schema_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(repo_root().join("lcmtypes"))
        .expect("lcmtypes/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "lcm"))
        .collect();
    v.sort();
    v
}

/// The parsed schema of `lcmtypes/`.
pub fn schema() -> lcm_gen_rs::Schema {
    lcm_gen_rs::parse::parse_files(&schema_files()).expect("lcmtypes parse")
}

/// Longest any command of the suite may take before it counts as hung.
pub const HUNG: std::time::Duration = std::time::Duration::from_secs(600);

/// Runs a command, panicking with its output when it fails (or hangs).
pub fn run_ok(cmd: &mut Command) -> Output {
    let out = output_within(cmd, HUNG);
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The `bound` command as this package builds it (`src/bin/bound-under-test.rs`), which cargo
/// places beside the `deps/` folder that holds the test executables.
pub fn bound() -> Command {
    let exe = std::env::current_exe().expect("test executable path");
    let bin = exe.parent().and_then(Path::parent).expect("target/<profile>/deps").join("bound-under-test");
    assert!(bin.is_file(), "{} is missing: run the tests with cargo test (it builds it)", bin.display());
    Command::new(bin)
}

/// A `bound` command on a given LCM URL (each test picks its own port).
pub fn bound_on(url: &str) -> Command {
    let mut c = bound();
    c.env("LCM_DEFAULT_URL", url);
    c
}

/// Spawns a `bound` command that reports readiness on stderr ("listening
/// on" for spy, "recording" for log record) and returns once it has, with
/// stdout piped. The rest of its stderr is drained in the background.
pub fn spawn_ready(cmd: &mut Command) -> std::process::Child {
    use std::io::BufRead;
    let mut child =
        cmd.stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().expect("spawn");
    let mut lines = std::io::BufReader::new(child.stderr.take().expect("stderr")).lines();
    loop {
        match lines.next() {
            Some(Ok(l)) if l.starts_with("listening on") || l.starts_with("recording") => break,
            Some(Ok(_)) => {}
            _ => panic!("{cmd:?} ended before it was ready"),
        }
    }
    std::thread::spawn(move || lines.for_each(drop));
    child
}

/// Lowercase hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Bytes of lowercase or uppercase hex.
pub fn unhex(s: &str) -> Vec<u8> {
    let s = s.trim();
    (0..s.len()).step_by(2).map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex")).collect()
}

/// Parses `bound spy --once --json` output: one object per line.
pub fn spy_lines(stdout: &[u8]) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("spy printed non-JSON line {l:?}: {e}")))
        .collect()
}

/// The spy line of `channel`, if heard.
pub fn spy_channel<'a>(lines: &'a [serde_json::Value], channel: &str) -> Option<&'a serde_json::Value> {
    lines.iter().find(|l| l["channel"] == channel)
}

/// Whether a program is on PATH.
pub fn have(program: &str) -> bool {
    std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|d| Path::new(&d).join(program).is_file()))
        .unwrap_or(false)
}

/// A program of Debian's LCM packages, by absolute path: other LCM
/// installs (PyPI's `lcm` puts a 1.5 `lcm-gen` on PATH) must not stand in.
pub fn debian(program: &str) -> PathBuf {
    let p = Path::new("/usr/bin").join(program);
    assert!(p.is_file(), "{} is missing: install liblcm-bin (./bound does this)", p.display());
    p
}

/// Runs Debian's `lcm-gen` with `args` on the schema files (plus `extra`).
pub fn lcm_gen(args: &[&str], extra: &[PathBuf]) {
    run_ok(Command::new(debian("lcm-gen")).args(args).args(schema_files()).args(extra));
}

/// The Python that has the `lcm` module: `$BOUND_TEST_PYTHON` (set by
/// `./bound test` to its own virtual environment), else `python3`.
pub fn python_with_lcm() -> PathBuf {
    std::env::var_os("BOUND_TEST_PYTHON").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("python3"))
}

/// Runs a command to its end like `Command::output`, but kills it and panics
/// if it takes longer than `limit`: a hung process must fail the test, not CI.
pub fn output_within(cmd: &mut Command, limit: std::time::Duration) -> Output {
    use std::io::Read;
    let mut child = cmd
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            v
        })
    };
    let out = drain(Box::new(child.stdout.take().expect("stdout")));
    let err = drain(Box::new(child.stderr.take().expect("stderr")));
    let end = std::time::Instant::now() + limit;
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if std::time::Instant::now() > end {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{cmd:?} did not finish within {limit:?}:\n{}", String::from_utf8_lossy(&err.join().unwrap()));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    Output { status, stdout: out.join().unwrap(), stderr: err.join().unwrap() }
}
