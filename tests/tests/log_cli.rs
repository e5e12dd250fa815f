//! `bound log record|play|info`, and files of Debian's lcm-logger / lcm-logplayer both ways.

use bound_tests::sample::sample_json;
use bound_tests::wait::{self, START};
use bound_tests::{bound, bound_on, debian, require_private_netns, run_ok, schema, spawn_ready};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The channel the tests publish on until a logger has recorded it: proof that the logger
/// subscribed (its LCM_SELF_TEST comes before it does, so it proves nothing).
const PROBE: &str = "LOGGER_PROBE";

/// Events per channel of an LCM log file as it stands (a record still being written at its
/// end is not counted).
fn recorded(file: &Path) -> std::collections::BTreeMap<String, usize> {
    let mut m = std::collections::BTreeMap::new();
    if let Ok(r) = bound_bus::log::LogReader::open(file) {
        for e in r.map_while(Result::ok) {
            *m.entry(e.channel).or_default() += 1;
        }
    }
    m
}

/// Debian's lcm-logger recording `url` to `file`, returned once it has recorded a probe
/// message (published every 20 ms until then).
fn lcm_logger(url: &str, file: &Path) -> Child {
    let logger = Command::new(debian("lcm-logger"))
        .args(["--force", "--flush-interval=10", "--lcm-url", url])
        .arg(file)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let bus = bound_bus::Lcm::new(&url.parse().unwrap()).unwrap();
    let mut last = Instant::now() - Duration::from_secs(1);
    wait::until("lcm-logger to record its first message", START, || {
        if last.elapsed() >= Duration::from_millis(20) {
            bus.publish_raw(PROBE, b"probe").unwrap();
            last = Instant::now();
        }
        recorded(file).contains_key(PROBE).then_some(())
    });
    logger
}

/// Waits until `file` holds `count` events of each channel given.
fn await_recorded(file: &Path, want: &[(&str, usize)]) {
    let what = format!("{} to hold {want:?}", file.display());
    wait::until(&what, START, || {
        let got = recorded(file);
        want.iter().all(|(ch, n)| got.get(*ch).copied().unwrap_or(0) >= *n).then_some(())
    });
}

fn send_samples(url: &str, channel: &str, type_name: &str, count: u32) {
    let json = sample_json(&schema(), type_name).to_string();
    run_ok(bound_on(url).args(["send", channel, "--type", type_name, "--json", &json, "--count", &count.to_string()]));
}

fn info(file: &Path) -> serde_json::Value {
    let out = run_ok(bound().args(["log", "info", "--json"]).arg(file));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn channel<'a>(info: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    info["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["channel"] == name)
        .unwrap_or_else(|| panic!("{name} not in {info}"))
}

fn stop(mut child: Child) {
    // SIGINT, as Ctrl-C would: both loggers flush and exit on it.
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    let _ = child.wait();
}

#[test]
fn info_reads_a_file_written_by_lcm_logger() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17641?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("lcm-logger.log");
    let logger = lcm_logger(url, &file);
    send_samples(url, "A1_STATE", "bound.a1_state_t", 25);
    send_samples(url, "USER_COMMAND", "bound.user_command_t", 4);
    await_recorded(&file, &[("A1_STATE", 25), ("USER_COMMAND", 4)]);
    stop(logger);
    let i = info(&file);
    assert_eq!(channel(&i, "A1_STATE")["count"], 25);
    assert_eq!(channel(&i, "A1_STATE")["decoded"], 25);
    assert_eq!(channel(&i, "A1_STATE")["type"], "bound.a1_state_t");
    assert_eq!(channel(&i, "USER_COMMAND")["decoded"], 4);
    assert_eq!(i["truncated"], false);
    assert!(i["duration_s"].as_f64().unwrap() > 0.1);
}

#[test]
fn record_then_lcm_logplayer_replays_it_and_lcm_logger_agrees() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17642?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let ours = dir.path().join("bound.log");
    let rec = spawn_ready(bound_on(url).args(["log", "record"]).arg(&ours));
    send_samples(url, "LEG_PLAN", "bound.leg_plan_t", 30);
    // The recorder goes to disk every 100 ms: the file shows when all 30 are in.
    await_recorded(&ours, &[("LEG_PLAN", 30)]);
    let _ = Command::new("kill").args(["-INT", &rec.id().to_string()]).status();
    assert!(rec.wait_with_output().unwrap().status.success());
    let i = info(&ours);
    assert_eq!(channel(&i, "LEG_PLAN")["count"], 30);
    assert_eq!(channel(&i, "LEG_PLAN")["decoded"], 30);
    // Debian's player replays our file; Debian's logger records the replay.
    let theirs = dir.path().join("replayed.log");
    let logger = lcm_logger(url, &theirs);
    run_ok(Command::new(debian("lcm-logplayer")).arg("--lcm-url").arg(url).arg(&ours).stdout(Stdio::null()));
    await_recorded(&theirs, &[("LEG_PLAN", 30)]);
    stop(logger);
    assert_eq!(channel(&info(&theirs), "LEG_PLAN")["decoded"], 30);
}

#[test]
fn play_keeps_timing_and_speed() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17643?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("timed.log");
    // 11 events 100 ms apart: 1 s of log.
    let mut w = bound_bus::log::LogWriter::create(&file).unwrap();
    let msg =
        lcm_gen_rs::dynamic::encode(&schema(), "bound.user_command_t", &sample_json(&schema(), "bound.user_command_t"))
            .unwrap();
    for i in 0..11 {
        w.write(1_000_000 + i * 100_000, "USER_COMMAND", &msg).unwrap();
    }
    w.flush().unwrap();
    drop(w);
    // What the bus carried: the span from the first event heard to the last, as a listener
    // here received them.
    let bus = bound_bus::Lcm::new(&url.parse().unwrap()).unwrap();
    let heard = bus.subscribe_raw("USER_COMMAND", 64).unwrap();
    let span_s = |speed: &str| {
        run_ok(bound_on(url).args(["log", "play", "--speed", speed]).arg(&file));
        let at: Vec<i64> = (0..11)
            .map(|_| heard.recv_timeout(START).expect("every played event reaches the bus").recv_utime)
            .collect();
        (at[10] - at[0]) as f64 * 1e-6
    };
    // A player keeps the log's timing at least: it may be late (a loaded machine delays
    // it), never early, so these lower bounds hold however busy the machine is.
    let normal = span_s("1");
    assert!(normal >= 0.95, "a 1 s log played over {normal:.3} s at speed 1");
    // Faster at speed 4: that it is not also 1 s is a figure of the wall clock, judged by
    // the one harness that tells a late machine from late code.
    bound_tests::stalls::timed("log play --speed 4", || {
        let fast = span_s("4");
        assert!(fast >= 0.24, "speed 4 played a 1 s log over {fast:.3} s: early");
        if fast < 0.6 {
            Ok(())
        } else {
            Err(format!("speed 4 played a 1 s log over {fast:.3} s"))
        }
    });
}

#[test]
fn info_survives_a_corrupt_and_truncated_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.log");
    let mut w = bound_bus::log::LogWriter::create(&file).unwrap();
    w.write(1, "A", b"not a message").unwrap();
    w.write(2, "A", &[0; 20]).unwrap();
    w.flush().unwrap();
    drop(w);
    let mut bytes = b"junk at the start".to_vec();
    bytes.extend(std::fs::read(&file).unwrap());
    bytes.truncate(bytes.len() - 5);
    std::fs::write(&file, &bytes).unwrap();
    let i = info(&file);
    assert_eq!(channel(&i, "A")["count"], 1);
    assert_eq!(channel(&i, "A")["unknown"], 1);
    assert_eq!(i["truncated"], true);
    assert_eq!(i["corrupt_stretches"], 1);
    let out = bound().args(["log", "info", "/nonexistent.log"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot open /nonexistent.log"));
}
