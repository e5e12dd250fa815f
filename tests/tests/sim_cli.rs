//! `bound sim` and `bound bench sim` as a user runs them.

use bound_tests::live::await_heartbeats;
use bound_tests::wait::START;
use bound_tests::{bound, bound_on, exclusive, require_private_netns, run_ok, spawn_ready, spy_channel, spy_lines};
use std::process::Stdio;

fn config_file(dir: &tempfile::TempDir, text: &str) -> std::path::PathBuf {
    let p = dir.path().join("sim.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn lockstep_without_a_controller_reports_its_timeouts() {
    require_private_netns();
    let dir = tempfile::tempdir().unwrap();
    let cfg = config_file(&dir, "[sim]\nlockstep_timeout_s = 0.02\n");
    let out = run_ok(
        bound_on("udpm://239.255.76.67:17711?ttl=0").args(["sim", "--lockstep", "--steps", "5", "--config"]).arg(&cfg),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("5 steps") && err.contains("5 lockstep timeouts"), "{err}");
}

/// The sim process on the bus: state, truth and heartbeat, paced at 1 kHz apart from the
/// time it says it lost to overruns (which a loaded machine causes; their number is a
/// figure the sim prints at its end, not this test's verdict).
#[test]
fn the_sim_process_publishes_state_truth_and_status_at_1_khz() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17712?ttl=0";
    let lcm = bound_tests::live::bus(url);
    let states = lcm.subscribe_raw("A1_STATE", 16).unwrap();
    let sim = bound_on(url).args(["sim", "--steps", "3000"]).stderr(Stdio::piped()).spawn().unwrap();
    lcm.recv_timeout(&states, START).expect("the sim's first A1_STATE");
    let spy = spawn_ready(bound_on(url).args(["spy", "--once", "--json", "--seconds", "1.5"]));
    let lines = spy_lines(&spy.wait_with_output().unwrap().stdout);
    let report = String::from_utf8_lossy(&sim.wait_with_output().unwrap().stderr).into_owned();
    let state = spy_channel(&lines, "A1_STATE").expect("A1_STATE heard");
    let status = spy_channel(&lines, "BOUND_STATUS").expect("heartbeat heard");
    let hz = state["hz"].as_f64().unwrap();
    assert!(hz < 1050.0 && hz > 100.0, "A1_STATE at {hz} Hz");
    // Wall time = steps x 1 ms + the time lost to overruns: the loop's own arithmetic, which
    // holds on a busy machine too (a loop pacing itself wrongly would miss it).
    let (wall_s, _overruns, lost_s) = sim_report(&report);
    let paced_s = wall_s - lost_s;
    assert!((paced_s - 3.0).abs() < 0.06, "{wall_s} s for 3000 steps, {lost_s} s lost: {report}");
    let lost_ms = counter(&status["last"], "overrun_lost_ms").expect("the heartbeat reports the time lost");
    assert!(lost_ms >= 0 && lost_ms as f64 <= lost_s * 1e3 + 1.0, "heartbeat {lost_ms} ms, report {lost_s} s");
    assert_eq!(state["last"]["source"], "sim");
    // No controller runs here: the robot sinks under the default damping, so its IMU
    // reads whatever the fall gives (the reading at rest is tested in sim/tests/physics.rs).
    assert_eq!(state["last"]["q"].as_array().unwrap().len(), 12);
    assert!(spy_channel(&lines, "SIM_TRUTH").is_some());
    assert_eq!(status["last"]["name"], "sim");
    assert_eq!(status["last"]["detail"], "real time");
}

#[test]
fn a_bad_config_key_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config_file(&dir, "[sim]\nfricton = 0.5\n");
    let out = bound().args(["--isolated", "sim", "--steps", "1", "--config"]).arg(&cfg).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("'sim.fricton' is not a setting of bound"));
}

#[test]
fn bench_sim_writes_its_figures() {
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bench.json");
    let out = run_ok(bound().args(["bench", "sim", "--steps", "500", "--no-pybullet", "--json"]).arg(&file));
    assert!(String::from_utf8_lossy(&out.stdout).contains("us per step"));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    for engine in ["bullet", "mujoco"] {
        let e = &v[engine];
        for key in ["step_us_p50", "step_us_p99", "realtime_factor"] {
            assert!(e[key].as_f64().is_some_and(|x| x > 0.0), "{engine} {key} in {v}");
        }
        assert!(e["step_us_p99"].as_f64() >= e["step_us_p50"].as_f64());
        assert!((e["base_z_m"].as_f64().unwrap() - 0.33).abs() < 0.02, "{engine} stands: {v}");
    }
    let ratio = v["ratio_p50_mujoco_vs_bullet"].as_f64().unwrap();
    let expected = v["mujoco"]["step_us_p50"].as_f64().unwrap() / v["bullet"]["step_us_p50"].as_f64().unwrap();
    assert!((ratio - expected).abs() < 1e-9, "{v}");
    assert_eq!(v["steps"], 500);
}

#[test]
fn bench_qp_writes_its_figures() {
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("qp.json");
    run_ok(bound().args(["bench", "qp", "--instances", "300", "--json"]).arg(&file));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    for key in ["clarabel_p50_us", "clarabel_p99_us", "osqp_p50_us", "osqp_p99_us"] {
        assert!(v[key].as_f64().is_some_and(|x| x > 0.0), "{key} in {v}");
    }
    assert_eq!((v["instances"].as_u64(), v["unsolved"].as_u64()), (Some(300), Some(0)));
    assert!(v["max_force_diff_n"].as_f64().unwrap() < 0.5, "clarabel and OSQP agree: {v}");
    let t = &v["with_torque_rows"];
    for key in ["clarabel_p50_us", "clarabel_p99_us", "osqp_p50_us", "osqp_p99_us"] {
        assert!(t[key].as_f64().is_some_and(|x| x > 0.0), "{key} with torque rows in {v}");
    }
    assert_eq!(t["unsolved"].as_u64(), Some(0), "{v}");
    assert!(t["max_force_diff_n"].as_f64().unwrap() < 0.5, "with torque rows too: {v}");
}

#[test]
fn the_planner_process_answers_estimates() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17713?ttl=0";
    let bus = bound_tests::live::bus(url);
    let planner = bound_on(url).args(["planner", "--plans", "3"]).stderr(Stdio::piped()).spawn().unwrap();
    await_heartbeats(&bus, &["planner"], START);
    // Six estimates 5 ms apart, as a slow estimator would send them (the planner plans
    // every second one).
    for tick in 0..6i64 {
        let e = bound_types::bound::StateEstimate {
            utime: tick * 1000,
            tick,
            quat: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        bus.publish(bound_types::channels::STATE_ESTIMATE, &e).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let out = planner.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && err.contains("3 plans"), "{err}");
}

/// (wall s, overruns, s lost to overruns) from the sim's closing line.
fn sim_report(stderr: &str) -> (f64, i64, f64) {
    let line = stderr.lines().find(|l| l.contains(" steps in ")).unwrap_or_else(|| panic!("no report in {stderr}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    let after = |w: &str| words.iter().position(|x| *x == w).map(|i| words[i + 1]);
    let before = |w: &str| words.iter().position(|x| *x == w).map(|i| words[i - 1]);
    let num = |s: Option<&str>| s.and_then(|s| s.parse::<f64>().ok()).unwrap_or_else(|| panic!("cannot read {line}"));
    (num(after("in")), num(before("overruns")) as i64, num(after("losing")))
}

/// A heartbeat counter by name, from `bound spy --json`'s decoded message.
fn counter(status: &serde_json::Value, name: &str) -> Option<i64> {
    let names = status["counter_names"].as_array()?;
    let i = names.iter().position(|n| n == name)?;
    status["counter_values"][i].as_i64()
}

/// The lockstep wait of the planner (as of wbc and the driver) is `[sim] lockstep_timeout_s`,
/// not a second built into the command: with 0.05 s, three plans without user commands take
/// three short waits (with the old built-in second they took over 3 s).
#[test]
fn the_planners_lockstep_wait_is_the_configured_one() {
    use bound_types::bound::StateEstimate;
    require_private_netns();
    let url = "udpm://239.255.76.67:17714?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let cfg = config_file(&dir, "[sim]\nlockstep_timeout_s = 0.05\n");
    let lcm = bound_tests::live::bus(url);
    // The built-in second made three plans take over 3 s: a bound under that is a verdict on
    // the code; what a busy machine adds to the 0.15 s configured is judged by the harness.
    bound_tests::stalls::timed("three lockstep plans", || {
        let mut planner = bound_on(url)
            .args(["planner", "--lockstep", "--plans", "3", "--config"])
            .arg(&cfg)
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        await_heartbeats(&lcm, &["planner"], START);
        let started = std::time::Instant::now();
        // Estimates 20 ms apart, each one a lockstep wait for a command that never comes.
        for tick in 0..6 {
            let e = StateEstimate { utime: tick * 1000, tick, quat: [1.0, 0.0, 0.0, 0.0], ..Default::default() };
            lcm.publish(bound_types::channels::STATE_ESTIMATE, &e).unwrap();
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let status = planner.wait().unwrap();
        let took = started.elapsed();
        assert!(status.success());
        if took < std::time::Duration::from_secs(2) {
            Ok(())
        } else {
            Err(format!("three plans took {took:?}"))
        }
    });
}

/// `--realtime`: the sim asks for SCHED_FIFO, locked memory (and a CPU when configured),
/// says what it got, and runs either way; an unprivileged user gets each refusal with its fix.
#[test]
fn realtime_says_what_it_got_and_runs_without_it() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17715?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let cfg = config_file(&dir, "[realtime]\ncpu = { sim = 0 }\n");
    let out = run_ok(bound_on(url).args(["sim", "--realtime", "--steps", "200", "--config"]).arg(&cfg));
    let err = String::from_utf8_lossy(&out.stderr);
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let root = status.lines().any(|l| l.starts_with("Uid:") && l.split_whitespace().nth(2) == Some("0"));
    if root {
        for granted in ["ok: SCHED_FIFO priority 90", "ok: memory locked (mlockall)", "ok: pinned to CPU 0"] {
            assert!(err.contains(&format!("sim: realtime {granted}")), "{err}");
        }
    }
    assert!(err.contains("200 steps"), "{err}");
    if !root || !bound_tests::have("setpriv") {
        return;
    }
    // The same as nobody, without capabilities (from a copy nobody may run, wherever the checkout is).
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
    let exe = dir.path().join("bound");
    std::fs::copy(bound_tests::bound().get_program(), &exe).unwrap();
    let o = bound_tests::output_within(
        std::process::Command::new("setpriv")
            .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--inh-caps=-all", "--bounding-set=-all"])
            .arg(&exe)
            .args(["--lcm-url", url, "sim", "--realtime", "--steps", "200"]),
        std::time::Duration::from_secs(60),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("sim: realtime refused: SCHED_FIFO priority 90") && err.contains("CAP_SYS_NICE"), "{err}");
    assert!(err.contains("sim: realtime refused: mlockall") && err.contains("ulimit -l"), "{err}");
    assert!(err.contains("200 steps"), "it ran anyway: {err}");
}
