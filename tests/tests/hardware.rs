//! The real-robot path end to end, on loopback inside the test's private
//! network namespace: the driver over real UDP sockets, the fake robot,
//! launch files, `bound status`, `bound arm` and the live swap.

use bound_bus::Lcm;
use bound_drivers::protocol::{LowCmd, LowState, POS_STOP_F};
use bound_tests::live::{await_heartbeats, bus, drive, heartbeats, start, start_ready, user, Proc};
use bound_tests::wait::START;
use bound_tests::{bound_on, exclusive, output_within, require_private_netns, run_ok};
use bound_types::bound::{A1Command, A1State, ProcessStatus, SimTruth, UserCommand};
use bound_types::channels;
use std::net::UdpSocket;
use std::process::Command;
use std::time::{Duration, Instant};

/// The processes of `bound launch sim` that the tests wait for.
const SIM_LAUNCH: [&str; 4] = ["launch", "sim", "wbc", "planner"];

/// The newest a1-driver heartbeat once one satisfies `ok`.
fn wait_for_driver(
    lcm: &Lcm,
    rx: &crossbeam_channel::Receiver<bound_bus::Received<ProcessStatus>>,
    what: &str,
    ok: impl Fn(&ProcessStatus) -> bool,
) -> ProcessStatus {
    lcm.recv_until(rx, START, |r| r.msg.name == "a1-driver" && ok(&r.msg))
        .unwrap_or_else(|| panic!("no a1-driver heartbeat showed {what} within {START:?}"))
        .msg
}

fn counter(s: &ProcessStatus, name: &str) -> i64 {
    s.counter_names
        .iter()
        .position(|n| n == name)
        .map_or_else(|| panic!("{} has no counter {name}: {s:?}", s.name), |i| s.counter_values[i])
}

/// `bound driver` on `url`, talking to the test's `robot` socket from an ephemeral loopback port.
fn start_driver(url: &str, robot: &UdpSocket, extra: &[&str]) -> Proc {
    let robot_addr = robot.local_addr().unwrap().to_string();
    start(bound_on(url).args(["driver", "--bind", "127.0.0.1:0", "--robot", &robot_addr]).args(extra))
}

/// A test-owned "robot" socket: receives the driver's LowCmd datagrams.
fn robot_socket() -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200))).unwrap();
    s
}

#[test]
fn the_driver_drops_bad_datagrams_and_publishes_good_ones_over_real_sockets() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17651?ttl=0";
    let robot = robot_socket();
    let lcm = bus(url);
    let states = lcm.subscribe::<A1State>(channels::A1_STATE, 64).unwrap();
    let status = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 64).unwrap();
    let _driver = start_driver(url, &robot, &[]);
    let mut buf = [0u8; 2048];
    let (n, driver_addr) = robot.recv_from(&mut buf).expect("the driver sends commands without being asked");
    assert_eq!(n, 610);
    let first = LowCmd::decode(&buf[..n]).expect("a valid LowCmd with its CRC");
    assert!(first.motors.iter().all(|m| m.kp == 0.0 && m.q_rad == POS_STOP_F), "not armed: damping at most");
    let good = LowState::default().encode();
    let mut bad_crc = good;
    bad_crc[400] ^= 0x55;
    for d in [&good[..], &good[..700], &bad_crc[..], &[0u8; 891][..], &good[..]] {
        robot.send_to(d, driver_addr).unwrap();
        // One datagram per few driver cycles, as a robot replies (pacing, not a wait).
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut published = Vec::new();
    let end = Instant::now() + Duration::from_millis(500);
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        if let Some(s) = lcm.recv_timeout(&states, left) {
            published.push(s.msg);
        }
    }
    assert_eq!(published.len(), 2, "only the two good datagrams become A1_STATE");
    assert!(published.iter().all(|s| s.source == "a1"));
    assert_eq!((published[0].tick, published[1].tick), (0, 1));
    let hb = heartbeats(&lcm, &status, 1.2);
    let d = &hb["a1-driver"];
    assert_eq!(counter(d, "crc_errors"), 1, "{d:?}");
    assert_eq!(counter(d, "bad_length"), 2, "{d:?}");
    assert_eq!(counter(d, "states"), 2);
    assert!(counter(d, "lost_replies") > 100, "the robot answered only twice");
    assert!(d.detail.contains("disarmed"), "{}", d.detail);
}

/// Arming needs the operator's key and a confirmation; an unsigned ARM from another peer on
/// the bus (which armed the driver before) is refused and counted; then the watchdog.
#[test]
fn arming_needs_the_key_and_a_confirmation_and_the_watchdog_damps_after_20_ms() {
    require_private_netns();
    let _machine = exclusive();
    bound_tests::stalls::timed("the driver's watchdog", arming_and_the_watchdog);
}

/// One attempt of the test above: `Err` if the watchdog's timing missed its bounds.
fn arming_and_the_watchdog() -> Result<(), String> {
    let url = "udpm://239.255.76.67:17652?ttl=0";
    let robot = robot_socket();
    let lcm = bus(url);
    let keys = tempfile::tempdir().unwrap();
    let cfg = keys.path().join("arm.toml");
    std::fs::write(&cfg, format!("[driver]\narm_key_file = \"{}\"\n", keys.path().join("arm.key").display())).unwrap();
    let cfg_s = cfg.display().to_string();
    let no_key = output_within(bound_on(url).args(["arm", "--yes", "--config", &cfg_s]), Duration::from_secs(20));
    assert!(!no_key.status.success() && String::from_utf8_lossy(&no_key.stderr).contains("bound arm --init"));
    run_ok(bound_on(url).args(["arm", "--init", "--config", &cfg_s]));
    let _driver = start_driver(url, &robot, &["--config", &cfg_s]);
    let mut buf = [0u8; 2048];
    let (_, driver_addr) = robot.recv_from(&mut buf).unwrap();
    // A robot that answers every command, standing still at the stand pose.
    let mut stand = LowState::default();
    for (i, q) in [0.0f32, 0.67, -1.3].iter().cycle().take(12).enumerate() {
        stand.motors[i].q_rad = *q;
    }
    let answer = stand.encode();
    let (tx, rx) = crossbeam_channel::unbounded::<(Instant, LowCmd)>();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let robot_thread = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                if let Ok((n, from)) = robot.recv_from(&mut buf) {
                    let _ = robot.send_to(&answer, from);
                    if let Ok(c) = LowCmd::decode(&buf[..n]) {
                        let _ = tx.send((Instant::now(), c));
                    }
                }
            }
        })
    };
    let status = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 64).unwrap();
    // Anyone on the LAN: an unsigned ARM, to a driver whose robot replies (so that only
    // the key decides).
    await_heartbeats(&lcm, &["a1-driver"], START);
    wait_for_driver(&lcm, &status, "the robot's replies", |s| s.counter("robot_link") == Some(1));
    let forged = bound_types::bound::DriverControl {
        utime: bound_bus::now_utime(),
        command: bound_types::bound::DriverControl::ARM,
        origin: "mallory".into(),
        ..Default::default()
    };
    for _ in 0..3 {
        lcm.publish(channels::DRIVER_CONTROL, &forged).unwrap();
    }
    let d = wait_for_driver(&lcm, &status, "three refused ARMs", |s| s.counter("refused_arms") == Some(3));
    assert_eq!(d.counter("armed"), Some(0), "an unsigned ARM does not arm: {}", d.detail);
    let _ = driver_addr;
    let out = output_within(bound_on(url).args(["arm", "--config", &cfg_s]), Duration::from_secs(20));
    assert!(!out.status.success(), "no terminal, no --yes: refused");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--yes"), "{}", String::from_utf8_lossy(&out.stderr));
    let armed = run_ok(bound_on(url).args(["arm", "--yes", "--config", &cfg_s]));
    assert!(String::from_utf8_lossy(&armed.stdout).contains("armed"), "{}", String::from_utf8_lossy(&armed.stdout));
    // Servo commands for 300 ms at 1 kHz, then silence.
    let servo = |tick| A1Command {
        tick,
        mode: A1Command::MODE_SERVO,
        q_des: stand.motors.map(|m| m.q_rad),
        kp: [30.0; 12],
        kd: [1.0; 12],
        ..Default::default()
    };
    for k in 0..300 {
        lcm.publish(channels::A1_COMMAND, &servo(k)).unwrap();
        // wbc's 1 kHz, as the driver sees it (pacing, not a wait).
        std::thread::sleep(Duration::from_millis(1));
    }
    let silence = Instant::now();
    // The behaviour under test: 100 ms with no command, in which the watchdog must damp.
    std::thread::sleep(Duration::from_millis(100));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    robot_thread.join().unwrap();
    let sent: Vec<(Instant, LowCmd)> = rx.try_iter().collect();
    let servoing = |c: &LowCmd| c.motors.iter().all(|m| m.kp == 30.0);
    let damping = |c: &LowCmd| c.motors.iter().all(|m| m.kp == 0.0 && m.kd == 2.0 && m.q_rad == POS_STOP_F);
    assert!(sent.iter().any(|(_, c)| servoing(c)), "armed: the servo commands reach the robot");
    let last_servo = sent.iter().rev().find(|(_, c)| servoing(c)).unwrap().0;
    let first_damping_after =
        sent.iter().find(|(t, c)| *t > last_servo && damping(c)).expect("damping after the silence").0;
    let gap_ms = (first_damping_after - silence).as_secs_f64() * 1e3;
    assert!(
        sent.iter().filter(|(t, _)| *t > first_damping_after).all(|(_, c)| damping(c)),
        "damping until commands return"
    );
    let disarmed = run_ok(bound_on(url).args(["arm", "--disarm"]));
    assert!(String::from_utf8_lossy(&disarmed.stdout).contains("disarmed"));
    // 20 ms watchdog + one 1 ms cycle; the rest is this shared machine's scheduling.
    let kept_ms = (last_servo - silence).as_secs_f64() * 1e3;
    if gap_ms >= 30.0 {
        return Err(format!("damping {gap_ms:.1} ms after the last command"));
    }
    if kept_ms <= 15.0 {
        return Err(format!("the last command acted for only {kept_ms:.1} ms of the 20 ms watchdog"));
    }
    Ok(())
}

#[test]
fn a_stopping_driver_leaves_the_robot_damping() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17658?ttl=0";
    let robot = robot_socket();
    let lcm = bus(url);
    let mut driver = start_driver(url, &robot, &["--armed"]);
    let mut buf = [0u8; 2048];
    let (_, driver_addr) = robot.recv_from(&mut buf).unwrap();
    let answer = LowState::default().encode();
    let servo = A1Command { mode: A1Command::MODE_SERVO, kp: [5.0; 12], ..Default::default() };
    let mut seen = Vec::new();
    let t0 = Instant::now();
    let mut signalled = false;
    while t0.elapsed() < Duration::from_secs(3) {
        // Commands keep coming until the driver is asked to stop (at 0.5 s).
        if !signalled {
            lcm.publish(channels::A1_COMMAND, &servo).unwrap();
        }
        if !signalled && t0.elapsed() > Duration::from_millis(500) {
            let _ = Command::new("kill").args(["-INT", &driver.0.id().to_string()]).status();
            signalled = true;
        }
        match robot.recv_from(&mut buf) {
            Ok((n, _)) => {
                let _ = robot.send_to(&answer, driver_addr);
                seen.push(LowCmd::decode(&buf[..n]).expect("valid LowCmd"));
            }
            Err(_) if signalled => break,
            Err(_) => {}
        }
    }
    assert!(driver.0.try_wait().unwrap().is_some(), "the driver stopped on SIGINT");
    assert!(seen.iter().any(|c| c.motors[0].kp == 5.0), "servo commands reached the robot first");
    let last = seen.last().unwrap();
    assert!(
        last.motors.iter().all(|m| m.kp == 0.0 && m.kd == 2.0 && m.q_rad == POS_STOP_F),
        "last command damping: {last:?}"
    );
}

/// Bounding at 1 m/s with every message through the driver and the fake
/// robot over the A1's UDP protocol (CRC, fixed point, the safety layer), in
/// lockstep: this shared VM stalls single processes for 20-70 ms several
/// times a second (measured with a bare sleep loop), which no real-time 1 kHz
/// loop survives reliably, so the real-time path is tested standing below.
#[test]
fn driver_and_fake_robot_bound_at_1_mps_with_wbc_and_planner() {
    require_private_netns();
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str], name: &str| -> serde_json::Value {
        let json = dir.path().join(format!("{name}.json"));
        run_ok(
            bound_on("udpm://239.255.76.67:17654?ttl=0")
                .args(["run", "--speed", "1", "--duration", "6", "--json"])
                .arg(&json)
                .args(extra)
                .arg("--run-dir")
                .arg(dir.path().join(name)),
        );
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
    };
    let via = run(&["--via-driver"], "via");
    let direct = run(&[], "direct");
    assert_eq!(via["fell"], false, "{via}");
    let (v, d) = (via["mean_speed_mps"].as_f64().unwrap(), direct["mean_speed_mps"].as_f64().unwrap());
    assert!((v - 1.0).abs() < 0.2, "through the driver: {v:.2} m/s for 1 m/s commanded");
    // Quantised gains and torques and f32 states change the trajectory, not the result.
    assert!((v - d).abs() < 0.1, "through the driver {v:.3} m/s, sim directly {d:.3} m/s");
    let driver_log = std::fs::read_to_string(dir.path().join("via/a1-driver.log")).unwrap();
    assert!(driver_log.contains(" 0 CRC errors, 0 wrong-size"), "{driver_log}");
    assert!(!driver_log.contains("damping"), "no watchdog or protection event: {driver_log}");
}

/// The real-time stack against the fake robot: it stands up from lying over
/// the protocol and stays up; `bound status` shows every process.
#[test]
fn the_fake_launch_stands_the_robot_up_in_real_time() {
    require_private_netns();
    let _machine = exclusive();
    bound_tests::stalls::timed("the fake launch", the_fake_launch);
}

/// One attempt of the test above: `Err` if wbc's loop rate fell under 500 Hz.
fn the_fake_launch() -> Result<(), String> {
    let url = "udpm://239.255.76.67:17653?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let _launch = start_ready(
        &lcm,
        bound_on(url).args(["launch", "fake", "--run-dir"]).arg(dir.path()),
        &["launch", "a1-fake", "a1-driver", "wbc", "planner"],
    );
    let samples = drive(&lcm, 6.0, |_| user(UserCommand::MODE_STAND, 0.0));
    let status = run_ok(bound_on(url).arg("status"));
    let table = String::from_utf8_lossy(&status.stdout).to_string();
    for name in ["launch", "a1-driver", "a1-fake", "wbc", "planner"] {
        assert!(table.contains(name), "bound status lists {name}:\n{table}");
    }
    let json: serde_json::Value =
        serde_json::from_slice(&run_ok(bound_on(url).args(["status", "--json"])).stdout).unwrap();
    let driver = json["processes"].as_array().unwrap().iter().find(|p| p["name"] == "a1-driver").unwrap().clone();
    let wbc = json["processes"].as_array().unwrap().iter().find(|p| p["name"] == "wbc").unwrap().clone();
    // wbc answers every state of the 1 kHz driver; this VM's stalls cost it a share of them.
    let wbc_hz = wbc["loop_hz"].as_f64().unwrap();
    assert!(wbc_hz < 1100.0, "wbc's measured loop rate: {wbc}");
    let logs = std::fs::read_to_string(dir.path().join("a1-driver.log")).unwrap_or_default();
    assert!(samples.len() > 300, "SIM_TRUTH from the fake robot: {} samples", samples.len());
    let lying_z = samples[0].1.p_world_m[2];
    let end_z: Vec<f64> = samples.iter().filter(|(t, _)| *t > 4.5).map(|(_, s)| s.p_world_m[2]).collect();
    let min_end = end_z.iter().cloned().fold(f64::MAX, f64::min);
    assert!(lying_z < 0.15, "starts lying: {lying_z:.3} m");
    assert!(min_end > 0.25, "standing over the last 1.5 s (lowest {min_end:.3} m); driver: {driver}\n{logs}");
    assert_eq!(driver["counters"]["crc_errors"], 0, "{driver}");
    assert_eq!(driver["counters"]["trips"], 0, "{driver}\n{logs}");
    assert_eq!(driver["counters"]["armed"], 1, "{driver}");
    if wbc_hz < 500.0 {
        return Err(format!("wbc's measured loop rate {wbc_hz:.0} Hz: {wbc}"));
    }
    Ok(())
}

/// `bound launch sim --engine mujoco`: the simulated source runs in MuJoCo, and the stack
/// stands the robot up in real time there too.
#[test]
fn the_sim_launch_runs_in_mujoco_when_asked() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17659?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let _launch = start_ready(
        &lcm,
        bound_on(url).args(["launch", "sim", "--engine", "mujoco", "--run-dir"]).arg(dir.path()),
        &SIM_LAUNCH,
    );
    let samples = drive(&lcm, 4.0, |_| user(UserCommand::MODE_STAND, 0.0));
    let end_z: Vec<f64> = samples.iter().filter(|(t, _)| *t > 3.0).map(|(_, s)| s.p_world_m[2]).collect();
    assert!(!end_z.is_empty() && end_z.iter().all(|&z| z > 0.25), "standing in MuJoCo: {end_z:?}");
    let sim_log = std::fs::read_to_string(dir.path().join("sim.log")).unwrap();
    assert!(sim_log.contains("sim: mujoco, real time"), "{sim_log}");
}

/// The A1_STATE sources heard within `for_s`.
fn state_sources(lcm: &Lcm, for_s: f64) -> std::collections::BTreeSet<String> {
    let rx = lcm.subscribe::<A1State>(channels::A1_STATE, 65_536).unwrap();
    let end = Instant::now() + Duration::from_secs_f64(for_s);
    let mut set = std::collections::BTreeSet::new();
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        if let Some(s) = lcm.recv_timeout(&rx, left) {
            set.insert(s.msg.source);
        }
    }
    set
}

#[test]
fn swap_from_sim_to_driver_and_back_keeps_wbc_and_planner_and_the_robot_standing() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17655?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let status = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 1024).unwrap();
    let _launch = start_ready(&lcm, bound_on(url).args(["launch", "sim", "--run-dir"]).arg(dir.path()), &SIM_LAUNCH);
    let stand = |_| user(UserCommand::MODE_STAND, 0.0);
    let lowest_after = |samples: &[(f64, SimTruth)], t0: f64| {
        samples.iter().filter(|(t, _)| *t > t0).map(|(_, s)| s.p_world_m[2]).fold(f64::MAX, f64::min)
    };
    let logs = || std::fs::read_to_string(dir.path().join("a1-driver.log")).unwrap_or_default();
    let samples = drive(&lcm, 4.0, stand);
    assert!(lowest_after(&samples, 3.0) > 0.25, "standing in the sim first");
    let before = heartbeats(&lcm, &status, 1.1);
    let (wbc_pid, planner_pid) = (before["wbc"].pid, before["planner"].pid);
    for (to, source) in [("driver", "a1"), ("sim", "sim")] {
        let swap = bound_on(url).args(["swap", to]).stdout(std::process::Stdio::piped()).spawn().unwrap();
        // The new source: 0.5 s of damping, 1.5 s standing up (the fake robot starts lying).
        let samples = drive(&lcm, 6.0, stand);
        let out = swap.wait_with_output().unwrap();
        assert!(out.status.success(), "bound swap {to}: {}", String::from_utf8_lossy(&out.stdout));
        assert!(String::from_utf8_lossy(&out.stdout).contains(&format!("from '{source}'")));
        let z = lowest_after(&samples, 4.5);
        assert!(z > 0.25, "after the swap to {to}: lowest trunk height {z:.3} m over the last 1.5 s\n{}", logs());
        assert_eq!(state_sources(&lcm, 0.3), [source.to_string()].into(), "only the {to} publishes A1_STATE");
    }
    let after = heartbeats(&lcm, &status, 1.1);
    assert_eq!((after["wbc"].pid, after["planner"].pid), (wbc_pid, planner_pid), "neither restarted");
    assert_eq!(counter(&after["wbc"], "source_changes"), 2);
    assert_eq!(counter(&after["launch"], "swaps"), 2);
    assert!(after["launch"].detail.starts_with("source=sim;"), "{}", after["launch"].detail);
}

fn launch_file(dir: &tempfile::TempDir, text: &str) -> std::path::PathBuf {
    let p = dir.path().join("test-launch.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_crashing_process_stops_the_launch_after_its_restarts_and_is_named() {
    require_private_netns();
    let dir = tempfile::tempdir().unwrap();
    let file = launch_file(
        &dir,
        r#"
[launch]
[[process]]
name = "steady"
program = "sleep"
command = ["30"]
[[process]]
name = "flaky"
program = "sh"
command = ["-c", "echo started; exit 3"]
restart = "on-failure"
max_restarts = 2
"#,
    );
    let started = Instant::now();
    let out = bound_on("udpm://239.255.76.67:17656?ttl=0")
        .arg("launch")
        .arg(&file)
        .arg("--run-dir")
        .arg(dir.path().join("run"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("flaky exited with exit status: 3"), "{err}");
    assert_eq!(err.matches("restarting").count(), 2, "{err}");
    assert!(started.elapsed() < Duration::from_secs(15), "the steady process (sleep 30) was stopped too");
    let log = std::fs::read_to_string(dir.path().join("run/flaky.log")).unwrap();
    assert_eq!(log.matches("started").count(), 3, "three runs, output appended: {log}");
}

#[test]
fn bad_launch_files_get_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("[launch]\nsource = \"sim\"\n[[process]]\nname = \"a\"\ncommand = [\"wbc\"]\n", "no process has source = 'sim'"),
        ("[launch]\n[[process]]\nname = \"a\"\ncommand = [\"wbc\"]\n[[process]]\nname = \"a\"\ncommand = [\"planner\"]\n", "two processes are named 'a'"),
        ("[launch]\n[[process]]\nname = \"a\"\ncommand = [\"wbc\"]\nrestrat = \"always\"\n", "restrat"),
        ("[launch]\nengine = \"ode\"\n[[process]]\nname = \"a\"\ncommand = [\"wbc\"]\n", "unknown engine 'ode': use bullet or mujoco"),
    ];
    for (text, want) in cases {
        let out =
            bound_on("udpm://239.255.76.67:17657?ttl=0").arg("launch").arg(launch_file(&dir, text)).output().unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{text}\n-> {err}");
    }
    let out =
        output_within(bound_on("udpm://239.255.76.67:17657?ttl=0").args(["launch", "simm"]), Duration::from_secs(20));
    assert!(String::from_utf8_lossy(&out.stderr).contains("[\"sim\", \"fake\", \"hardware\"]"));
}

/// `bound arm` prints what the driver did with its request, read from the driver's
/// heartbeat as data, and exits 0 only when that was done: arming refused while no robot
/// replies, refused for another key, accepted with the fake robot answering; disarming in
/// every state (never armed, disarmed, armed, armed with the robot gone).
#[test]
fn bound_arm_says_what_the_driver_did() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17669?ttl=0";
    let lcm = bus(url);
    let status = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 256).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let config = |name: &str| {
        let cfg = dir.path().join(format!("{name}.toml"));
        let key = dir.path().join(format!("{name}.key"));
        std::fs::write(&cfg, format!("[driver]\narm_key_file = \"{}\"\n", key.display())).unwrap();
        let cfg = cfg.display().to_string();
        run_ok(bound_on(url).args(["arm", "--init", "--config", &cfg]));
        cfg
    };
    let (ours, other) = (config("ours"), config("other"));
    // Where the fake robot will listen: a free loopback port, silent until it starts.
    let robot_addr = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().to_string();
    let _driver =
        start(bound_on(url).args(["driver", "--bind", "127.0.0.1:0", "--robot", &robot_addr, "--config", &ours]));
    await_heartbeats(&lcm, &["a1-driver"], START);
    let arm = |args: &[&str]| {
        let o = output_within(bound_on(url).arg("arm").args(args), Duration::from_secs(30));
        let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        (o.status.code(), text)
    };
    let armed_now = || {
        let since = bound_bus::now_utime();
        let s = wait_for_driver(&lcm, &status, "a heartbeat", |s| s.utime > since);
        s.counter("armed").expect("the driver's heartbeat has the counter armed") == 1
    };
    // No robot answering yet.
    let (code, said) = arm(&["--yes", "--config", &ours]);
    assert_eq!(code, Some(1), "{said}");
    assert!(said.contains("a1-driver (pid") && said.contains("not armed: no reply from the robot yet"), "{said}");
    assert!(!armed_now());
    let (code, said) = arm(&["--disarm", "--config", &ours]);
    assert_eq!((code, said.contains("): disarmed")), (Some(0), true), "disarm, never armed: {said}");
    // The fake robot answers.
    let fake = start(bound_on(url).args(["fake-a1", "--no-bus", "--bind", &robot_addr]));
    wait_for_driver(&lcm, &status, "the robot's replies", |s| s.counter("robot_link") == Some(1));
    let (code, said) = arm(&["--yes", "--config", &other]);
    assert_eq!(code, Some(1), "{said}");
    assert!(said.contains("not armed: the request is not signed with the driver's arm key"), "{said}");
    assert!(!armed_now());
    let (code, said) = arm(&["--disarm", "--config", &ours]);
    assert_eq!((code, said.contains("): disarmed")), (Some(0), true), "disarm, disarmed: {said}");
    let (code, said) = arm(&["--yes", "--config", &ours]);
    assert_eq!((code, said.contains("): armed")), (Some(0), true), "{said}");
    assert!(armed_now());
    let (code, said) = arm(&["--yes", "--config", &other]);
    assert_eq!(code, Some(1), "another key: {said}");
    assert!(armed_now(), "a refused ARM leaves an armed driver armed");
    // The robot goes away while armed; disarming still works.
    drop(fake);
    wait_for_driver(&lcm, &status, "the robot's silence", |s| s.counter("robot_link") == Some(0));
    let (code, said) = arm(&["--disarm", "--config", &ours]);
    assert_eq!((code, said.contains("): disarmed")), (Some(0), true), "disarm, robot gone: {said}");
    assert!(!armed_now());
}
