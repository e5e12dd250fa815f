//! `bound run`: the stack in one process.

use bound_tests::{bound, run_ok};

#[test]
fn a_short_run_bounds_logs_and_reports() {
    let dir = tempfile::tempdir().unwrap();
    let (json, log) = (dir.path().join("run.json"), dir.path().join("run.lcm"));
    run_ok(
        bound()
            .args(["run", "--template", "slip", "--speed", "1", "--duration", "3", "--json"])
            .arg(&json)
            .arg("--log")
            .arg(&log),
    );
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["fell"], false, "{v}");
    assert!(v["mean_speed_mps"].as_f64().unwrap() > 0.3, "{v}");
    assert!(v["rtf"].as_f64().unwrap() > 1.0, "{v}");
    let info: serde_json::Value =
        serde_json::from_slice(&run_ok(bound().args(["log", "info", "--json"]).arg(&log)).stdout).unwrap();
    let plans = info["channels"].as_array().unwrap().iter().find(|c| c["channel"] == "LEG_PLAN").unwrap();
    assert_eq!(plans["count"], plans["decoded"]);
    assert_eq!(plans["count"], 2500, "500 Hz for 5 s");
}

/// The events of a log, with the one wall-clock measurement (the QP's solve
/// time in LEG_PLAN) zeroed.
fn events_without_timings(path: &std::path::Path) -> Vec<(String, i64, Vec<u8>)> {
    use bound_types::bound::LegPlan;
    use lcm_codec::Message;
    bound_bus::log::LogReader::open(path)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let data = if e.channel == "LEG_PLAN" {
                let mut plan = LegPlan::decode(&e.data).unwrap();
                plan.qp_solve_us = 0.0;
                plan.encode().unwrap()
            } else {
                e.data
            };
            (e.channel, e.utime, data)
        })
        .collect()
}

#[test]
fn the_same_run_gives_the_same_log() {
    let dir = tempfile::tempdir().unwrap();
    let logs: Vec<_> = (0..2)
        .map(|i| {
            let log = dir.path().join(format!("run{i}.lcm"));
            run_ok(bound().args(["run", "--speed", "0.8", "--stand", "1", "--duration", "1", "--log"]).arg(&log));
            events_without_timings(&log)
        })
        .collect();
    assert_eq!(logs[0].len(), logs[1].len());
    let first = logs[0].iter().zip(&logs[1]).position(|(a, b)| a != b);
    assert_eq!(first, None, "two identical runs differ at event {first:?}");
}

/// The payloads on `channel` in a log, in order.
fn payloads(path: &std::path::Path, channel: &str) -> Vec<Vec<u8>> {
    bound_bus::log::LogReader::open(path)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.channel == channel)
        .map(|e| e.data)
        .collect()
}

/// `bound run` with `extra` arguments in process and over LCM (on `port`) give the
/// same `channels`, message for message.
fn over_lcm_equals_in_process(extra: &[&str], port: u16, channels: &[&str]) {
    bound_tests::require_private_netns();
    let _machine = bound_tests::exclusive();
    let dir = tempfile::tempdir().unwrap();
    let (inproc, over) = (dir.path().join("in.lcm"), dir.path().join("over.lcm"));
    let common: Vec<&str> = ["run", "--speed", "1", "--stand", "0.5", "--duration", "1.5"]
        .into_iter()
        .chain(extra.iter().copied())
        .collect();
    run_ok(bound().args(&common).arg("--log").arg(&inproc));
    let out = run_ok(
        bound_tests::bound_on(&format!("udpm://239.255.76.67:{port}?ttl=0"))
            .args(&common)
            .args(["--over-lcm", "--run-dir"])
            .arg(dir.path().join("run"))
            .arg("--log")
            .arg(&over),
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("(over LCM)"));
    for channel in channels {
        let (a, b) = (payloads(&inproc, channel), payloads(&over, channel));
        assert_eq!(a.len(), 2000, "{channel}: in process");
        assert!(b.len() >= a.len(), "{channel}: {} over LCM, {} in process", b.len(), a.len());
        let first = a.iter().zip(&b).position(|(x, y)| x != y);
        assert_eq!(first, None, "{extra:?} {channel}: over LCM and in process differ at message {first:?}");
    }
    for name in ["sim", "wbc", "planner"] {
        let log = std::fs::read_to_string(dir.path().join("run").join(format!("{name}.log"))).unwrap();
        assert!(log.contains("0 lockstep timeouts"), "{name}: {log}");
    }
}

/// Every channel between the processes.
const HOPS: &[&str] = &["A1_STATE", "A1_COMMAND", "STATE_ESTIMATE"];

#[test]
fn over_lcm_in_lockstep_equals_in_process() {
    over_lcm_equals_in_process(&[], 17901, HOPS);
}

/// With sensor noise on, in MuJoCo: the sim process publishes the same noisy state the
/// in-process loop uses (it drew the noise a second time before: the runs differed).
#[test]
fn over_lcm_equals_in_process_with_sensor_noise_in_mujoco() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("noisy.toml");
    std::fs::write(
        &cfg,
        "[sim]\nq_noise_rad = 0.001\ndq_noise_radps = 0.05\ngyro_noise_radps = 0.01\naccel_noise_mps2 = 0.1\n",
    )
    .unwrap();
    let cfg = cfg.display().to_string();
    over_lcm_equals_in_process(&["--engine", "mujoco", "--config", &cfg], 17902, HOPS);
}

/// 5 % of every message lost (and duplicates and late messages over the bus, which
/// the processes must shrug off): in lockstep over LCM the processes lose the same
/// messages as the in-process loop and do the same about it (go on with the last
/// state, command, plan), so the robot moves identically, tick for tick, with no
/// process waiting out a lockstep timeout for a message that will not come.
#[test]
fn lost_messages_mean_the_same_over_lcm_as_in_process() {
    over_lcm_equals_in_process(&["--faults", "drop=0.05,seed=3"], 17903, &["SIM_TRUTH"]);
}

#[test]
fn the_demo_leaves_a_run_folder_with_log_summary_and_plots() {
    let _machine = bound_tests::exclusive();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    // The demo isolates itself; from inside ./bound test's namespace it runs there.
    run_ok(bound().args(["demo", "--duration", "2", "--out"]).arg(&out));
    for f in [
        "summary.json",
        "summary.md",
        "run.lcm",
        "speed.png",
        "pitch.png",
        "hip_height.png",
        "grf.png",
        "gait.gif",
        "sim.log",
        "wbc.log",
        "planner.log",
    ] {
        let p = out.join(f);
        assert!(p.is_file() && std::fs::metadata(&p).unwrap().len() > 0, "{f} missing from the run folder");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["over_lcm"], true);
    assert_eq!(v["fell"], false, "{v}");
    let png = std::fs::read(out.join("speed.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // The gait's animation: a GIF of 25 frames a second over the last 1.2 s (one graphic
    // control block per frame).
    let gif = std::fs::read(out.join("gait.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    let frames = gif.windows(3).filter(|w| *w == [0x21, 0xf9, 0x04]).count();
    assert!((25..=35).contains(&frames), "{frames} frames");
}

/// Bad values on the command line: a one-line error naming the flag, a non-zero exit, and no
/// run (nothing on stdout, no run folder).
#[test]
fn bad_command_line_values_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let out_arg = out.display().to_string();
    let cases: &[(&[&str], &str)] = &[
        (&["run", "--speed", "nan"], "invalid value 'nan' for '--speed <SPEED>': nan is not a finite number"),
        (&["run", "--speed", "inf"], "inf is not a finite number"),
        (&["run", "--speed", "50"], "error: --speed 50: bound's top command is 6.0 m/s ([planner] max_speed_mps)"),
        (&["run", "--speed", "-1"], "'--speed <SPEED>': -1 must be 0 or more"),
        (&["run", "--duration", "-1"], "'--duration <DURATION>': -1 must be above 0"),
        (&["run", "--ramp", "0"], "'--ramp <RAMP>': 0 must be above 0"),
        (&["run", "--stand", "fast"], "'--stand <STAND>': 'fast' is not a number"),
        (&["run", "--template", "trot"], "invalid value 'trot' for '--template <TEMPLATE>'"),
        (&["run", "--faults", "drop=1.5"], "a probability is 0..1"),
        (&["run", "--faults", "lose=0.1"], "unknown key 'lose'"),
        (&["run", "--faults", "dup=0.1"], "in process only `drop` faults happen"),
        (&["demo", "--speed", "50", "--out", &out_arg], "--speed 50: bound's top command is 6.0 m/s"),
        (&["demo", "--duration", "nan", "--out", &out_arg], "nan is not a finite number"),
        (&["experiment", "paper", "--top", "7", "--out", &out_arg], "--top 7: bound's top command is 6.0 m/s"),
        (&["experiment", "paper", "--ramp", "-0.5", "--out", &out_arg], "-0.5 must be above 0"),
        (&["model", "fk", "--leg", "FR", "--q", "0", "nan", "0"], "nan is not a finite number"),
        (&["status", "--wait", "-1"], "-1 must be above 0"),
        (&["log", "play", "x.lcm", "--speed", "-2"], "-2 must be 0 or more"),
        (&["bench", "qp", "--instances", "0"], "a count of at least 1 is needed"),
        (&["send", "X", "--type", "t", "--json", "{}", "--count", "0"], "--count <COUNT>"),
    ];
    for (args, expected) in cases {
        let o = bound_tests::output_within(bound().args(*args), std::time::Duration::from_secs(30));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} was accepted:\n{err}");
        let first = err.lines().next().unwrap_or("");
        assert!(first.contains(expected), "{args:?}: the first line of\n{err}\nshould say {expected:?}");
        assert!(o.stdout.is_empty(), "{args:?} printed {}", String::from_utf8_lossy(&o.stdout));
    }
    assert!(!out.exists(), "a refused command made its run folder");
    let o = bound().args(["run", "--template", "trot"]).output().unwrap();
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("[possible values: com, lip, slip]"),
        "the templates are listed"
    );
    // With a user's lower top speed, the configured range is the one named.
    let cfg = dir.path().join("slow.toml");
    std::fs::write(&cfg, "[planner]\nmax_speed_mps = 2.5\n").unwrap();
    let o = bound().args(["run", "--speed", "3", "--config"]).arg(&cfg).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--speed 3: bound's top command is 2.5 m/s ([planner] max_speed_mps)"), "{err}");
}

/// The whole demo (16 000 ticks over LCM in lockstep, up to 3 m/s) moves the robot
/// exactly as the in-process loop does with the same scenario: a longer check than the
/// 2 s ones above, where a divergence late in a run would hide.
#[test]
fn the_whole_demo_over_lcm_equals_the_in_process_run() {
    let _machine = bound_tests::exclusive();
    let dir = tempfile::tempdir().unwrap();
    let inproc = dir.path().join("in.lcm");
    // The demo's scenario (cli/src/demo_cmd.rs): 2 s standing, SLIP ramping at 0.25 m/s² to 3 m/s, 14 s.
    let json = dir.path().join("in.json");
    let scenario = ["run", "--template", "slip", "--speed", "3", "--ramp", "0.25", "--stand", "2", "--duration", "14"];
    run_ok(bound().args(scenario).arg("--log").arg(&inproc).arg("--json").arg(&json));
    let out = dir.path().join("demo");
    run_ok(bound().args(["demo", "--out"]).arg(&out));
    // The summary too: the observer pairs every truth with its estimate, whichever came first.
    let read = |p: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (a, b) = (read(&json), read(&out.join("summary.json")));
    for key in ["mean_speed_mps", "peak_fz_n", "pitch_amp_rad", "estimator_vx_rmse_mps"] {
        assert_eq!(a[key], b[key], "{key}: in process {}, the demo {}", a[key], b[key]);
    }
    for channel in ["SIM_TRUTH", "A1_STATE", "A1_COMMAND", "STATE_ESTIMATE"] {
        let (a, b) = (payloads(&inproc, channel), payloads(&out.join("run.lcm"), channel));
        assert_eq!(a.len(), 16_000, "{channel}: in process");
        let first = a.iter().zip(&b).position(|(x, y)| x != y);
        assert_eq!(first, None, "{channel}: the demo and the in-process run differ at message {first:?}");
    }
}
