//! `bound log record|play|info`, and files of Debian's lcm-logger / lcm-logplayer both ways.

use bound_tests::sample::sample_json;
use bound_tests::{
    bound, bound_on, debian, require_private_netns, run_ok, schema, spawn_ready, wait_for_lcm_self_test,
};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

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
    let logger = wait_for_lcm_self_test(url, || {
        Command::new(debian("lcm-logger"))
            .arg("-f")
            .arg(&file)
            .arg("--lcm-url")
            .arg(url)
            .stdout(Stdio::null())
            .spawn()
            .unwrap()
    });
    send_samples(url, "A1_STATE", "bound.a1_state_t", 25);
    send_samples(url, "USER_COMMAND", "bound.user_command_t", 4);
    std::thread::sleep(Duration::from_millis(500));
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
    let rec = spawn_ready(bound_on(url).args(["log", "record"]).arg(&ours).args(["--seconds", "1.5"]));
    send_samples(url, "LEG_PLAN", "bound.leg_plan_t", 30);
    assert!(rec.wait_with_output().unwrap().status.success());
    let i = info(&ours);
    assert_eq!(channel(&i, "LEG_PLAN")["count"], 30);
    assert_eq!(channel(&i, "LEG_PLAN")["decoded"], 30);
    // Debian's player replays our file; Debian's logger records the replay.
    let theirs = dir.path().join("replayed.log");
    let logger = wait_for_lcm_self_test(url, || {
        Command::new(debian("lcm-logger"))
            .arg("-f")
            .arg(&theirs)
            .arg("--lcm-url")
            .arg(url)
            .stdout(Stdio::null())
            .spawn()
            .unwrap()
    });
    run_ok(Command::new(debian("lcm-logplayer")).arg("--lcm-url").arg(url).arg(&ours).stdout(Stdio::null()));
    std::thread::sleep(Duration::from_millis(500));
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
    let timed = |speed: &str| {
        let t = std::time::Instant::now();
        run_ok(bound_on(url).args(["log", "play", "--speed", speed]).arg(&file));
        t.elapsed().as_secs_f64()
    };
    let normal = timed("1");
    let fast = timed("4");
    assert!(normal >= 0.95, "a 1 s log played in {normal} s at speed 1");
    assert!(fast >= 0.24 && fast < normal * 0.6, "speed 4 took {fast} s against {normal} s");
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
