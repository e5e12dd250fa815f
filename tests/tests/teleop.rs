//! `bound teleop` as a person uses it, driven through tmux: from a fresh `bound launch
//! sim`, stand the robot up, bound at 2 m/s with SLIP, switch to LIP, stop and damp; the
//! same from a gamepad (synthetic joystick events through a pipe); and a teleop killed
//! while bounding (a lost link): the deadman stands the robot.

use bound_tests::live::{bus, heartbeats, start_ready, Proc};
use bound_tests::wait::{self, START};
use bound_tests::{bound, bound_on, exclusive, require_private_netns};
use bound_types::bound::SimTruth;
use bound_types::channels;
use std::process::Command;
use std::time::Duration;

/// A tmux server of the test's own, with `bound teleop` in a 120x30 window.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn start(url: &str, extra: &str) -> Tmux {
        static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let socket = format!("bound-teleop-test-{}-{n}", std::process::id());
        let exe = bound().get_program().to_owned();
        let cmd = format!("{} --lcm-url '{url}' teleop {extra}", exe.display());
        let ok = Command::new("tmux")
            .args(["-L", &socket, "new-session", "-d", "-s", "t", "-x", "120", "-y", "30", &cmd])
            .status()
            .unwrap()
            .success();
        assert!(ok, "tmux started");
        Tmux { socket }
    }

    fn keys(&self, keys: &[&str]) {
        for k in keys {
            assert!(Command::new("tmux")
                .args(["-L", &self.socket, "send-keys", "-t", "t", k])
                .status()
                .unwrap()
                .success());
        }
    }

    /// The screen once it shows every one of `texts`.
    fn await_screen(&self, texts: &[&str]) -> String {
        let what = format!("teleop's screen to show {texts:?}");
        wait::until(&what, START, || Some(self.screen()).filter(|s| texts.iter().all(|t| s.contains(t))))
    }

    fn screen(&self) -> String {
        let out = Command::new("tmux").args(["-L", &self.socket, "capture-pane", "-p", "-t", "t"]).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux").args(["-L", &self.socket, "kill-server"]).status();
    }
}

/// SIM_TRUTH samples (every 10 ms) over `seconds` of the sim's time: on a loaded machine
/// the real-time sim loses steps to overruns, and the robot gets its seconds all the same.
fn watch(
    lcm: &bound_bus::Lcm,
    rx: &crossbeam_channel::Receiver<bound_bus::Received<SimTruth>>,
    seconds: f64,
) -> Vec<SimTruth> {
    let span_us = (seconds * 1e6) as i64;
    let mut out: Vec<SimTruth> = Vec::new();
    let deadline = START + Duration::from_secs_f64(3.0 * seconds);
    wait::until(&format!("{seconds} s of SIM_TRUTH"), deadline, || {
        while let Some(t) = lcm.recv_timeout(rx, Duration::from_millis(20)) {
            if out.last().is_none_or(|l| t.msg.utime - l.utime >= 10_000) {
                out.push(t.msg);
            }
            if out.last().unwrap().utime - out[0].utime >= span_us {
                return Some(());
            }
        }
        None
    });
    out
}

/// A fresh `bound launch sim` on `url`, returned once its processes are up (each has sent a
/// heartbeat).
fn launch(lcm: &bound_bus::Lcm, url: &str, dir: &std::path::Path) -> Proc {
    start_ready(lcm, bound_on(url).args(["launch", "sim", "--run-dir"]).arg(dir), &["launch", "sim", "wbc", "planner"])
}

fn yaw_of(t: &SimTruth) -> f64 {
    let [w, x, y, z] = t.quat;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// The mean yaw rate over `v`, unwrapped, rad/s.
fn yaw_rate(v: &[SimTruth]) -> f64 {
    let turned: f64 = v
        .windows(2)
        .map(|w| {
            let d = yaw_of(&w[1]) - yaw_of(&w[0]);
            (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
        })
        .sum();
    let span_s = (v.last().unwrap().utime - v[0].utime) as f64 * 1e-6;
    turned / span_s
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

#[test]
fn teleop_alone_stands_bounds_switches_template_stops_and_damps() {
    require_private_netns();
    if !bound_tests::have("tmux") {
        panic!("tmux is missing: ./bound installs it");
    }
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17675?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let truths = lcm.subscribe::<SimTruth>(channels::SIM_TRUTH, 65_536).unwrap();
    let _launch = launch(&lcm, url, dir.path());
    let tmux = Tmux::start(url, "");
    // On the bus: it hears the stack's heartbeats.
    tmux.await_screen(&["wbc", "planner"]);
    let lying = watch(&lcm, &truths, 0.5);
    tmux.keys(&["s"]);
    let standing = watch(&lcm, &truths, 4.0);
    tmux.keys(&["b"]);
    for _ in 0..20 {
        tmux.keys(&["w"]);
    }
    let bounding = watch(&lcm, &truths, 8.0);
    let screen_bounding = tmux.screen();
    tmux.keys(&["2"]);
    let lip = watch(&lcm, &truths, 4.0);
    tmux.keys(&["0"]);
    // The planner brings the speed down within its command shaping limits: watched for as
    // long as that takes from 2 m/s, and a stride-averaged second more.
    let stop_s = bound_planner::PlannerConfig::defaults().speed_shaping().settle_s(2.0);
    let slowing = watch(&lcm, &truths, stop_s + 1.0);
    tmux.keys(&["s"]);
    let _stood = watch(&lcm, &truths, 2.0);
    tmux.keys(&["Space"]);
    let damped = watch(&lcm, &truths, 2.0);
    let screen_damped = tmux.screen();
    let z = |v: &[SimTruth]| v.last().map_or(f64::NAN, |t| t.p_world_m[2]);
    let vx_tail = |v: &[SimTruth], s: usize| mean(v.iter().rev().take(s).map(|t| t.v_world_mps[0]));
    eprintln!(
        "lying {:.3} m, stood {:.3} m, SLIP {:.2} m/s, LIP {:.2} m/s, slowed to {:.2} m/s, damped {:.3} m",
        z(&lying),
        z(&standing),
        vx_tail(&bounding, 200),
        vx_tail(&lip, 200),
        vx_tail(&slowing, 100),
        z(&damped)
    );
    assert!(z(&standing) > 0.28, "stood up: {:.3} m", z(&standing));
    assert!(screen_bounding.contains("asked: bound  template SLIP  speed 2.0 m/s"), "{screen_bounding}");
    assert!((vx_tail(&bounding, 200) - 2.0).abs() < 0.4, "SLIP at 2 m/s: {:.2}", vx_tail(&bounding, 200));
    let lowest = bounding.iter().chain(&lip).map(|t| t.p_world_m[2]).fold(f64::MAX, f64::min);
    // Above the stack's fall height (bound_stack::FALLEN_HEIGHT_M, 0.15 m); lying is 0.10 m.
    assert!(lowest > 0.15, "stayed up while bounding: lowest {lowest:.3} m");
    assert!((vx_tail(&lip, 200) - 2.0).abs() < 0.5, "LIP at 2 m/s: {:.2}", vx_tail(&lip, 200));
    assert!(vx_tail(&slowing, 100).abs() < 0.4, "stopped: {:.2}", vx_tail(&slowing, 100));
    assert!(z(&damped) < 0.2, "damped, it sat down: {:.3} m", z(&damped));
    for seen in ["bound teleop", "asked: damping", "wbc", "planner", "sim", "running"] {
        assert!(screen_damped.contains(seen), "the screen shows {seen:?}:\n{screen_damped}");
    }
}

/// The Linux joystick interface's event: time (ms), value, type (1 button, 2 axis), number;
/// written here from the kernel's documentation (Documentation/input/joydev), not from teleop's code.
fn js_event(kind: u8, number: u8, value: i16) -> [u8; 8] {
    let mut b = [0u8; 8];
    b[4..6].copy_from_slice(&value.to_le_bytes());
    b[6] = kind;
    b[7] = number;
    b
}

#[test]
fn a_gamepad_stands_bounds_turns_and_damps_it() {
    use std::io::Write;
    require_private_netns();
    assert!(bound_tests::have("tmux"), "tmux is missing: ./bound installs it");
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17676?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let truths = lcm.subscribe::<SimTruth>(channels::SIM_TRUTH, 65_536).unwrap();
    let _launch = launch(&lcm, url, dir.path());
    let pipe = dir.path().join("js0");
    assert!(Command::new("mkfifo").arg(&pipe).status().unwrap().success());
    let tmux = Tmux::start(url, &format!("--gamepad {}", pipe.display()));
    // Opening blocks until teleop opens its end. Then the burst a device sends on open.
    let mut pad = std::fs::OpenOptions::new().write(true).open(&pipe).unwrap();
    let (button, axis, init) = (1u8, 2u8, 0x80u8);
    for n in 0..4 {
        pad.write_all(&js_event(button | init, n, 0)).unwrap();
    }
    let mut send = |kind: u8, number: u8, value: i16| pad.write_all(&js_event(kind, number, value)).unwrap();
    let screen_start = tmux.await_screen(&["wbc", "planner", "gamepad: connected"]);
    // The bundled layout ([teleop.gamepad], an Xbox 360 pad): A stand, Y bound, B damping,
    // left stick y (forward negative) speed, right stick x (left negative) yaw; 2.5 m/s and
    // 1 rad/s at full deflection past a 10 % dead zone.
    send(button, 0, 1);
    send(button, 0, 0);
    let standing = watch(&lcm, &truths, 4.0);
    send(button, 3, 1);
    send(button, 3, 0);
    let deflection = |fraction: f64| -((fraction * 0.9 + 0.1) * 32767.0) as i16;
    send(axis, 1, deflection(1.0 / 2.5));
    let bounding = watch(&lcm, &truths, 6.0);
    let screen_bounding = tmux.screen();
    send(axis, 3, deflection(0.5));
    let _settling = watch(&lcm, &truths, 1.0);
    let turning = watch(&lcm, &truths, 4.0);
    send(axis, 3, 0);
    send(axis, 1, 0);
    let _slowing = watch(&lcm, &truths, 2.0);
    send(button, 1, 1);
    let damped = watch(&lcm, &truths, 2.0);
    drop(pad);
    let screen_unplugged = tmux.await_screen(&["gamepad: LOST"]);
    let z = |v: &[SimTruth]| v.last().map_or(f64::NAN, |t| t.p_world_m[2]);
    let speed_tail = |v: &[SimTruth]| mean(v.iter().rev().take(200).map(|t| t.v_world_mps[0].hypot(t.v_world_mps[1])));
    let turn = yaw_rate(&turning);
    eprintln!(
        "gamepad: stood {:.3} m, bounded {:.2} m/s (1.0 asked), turned {turn:.2} rad/s (0.5 asked) at {:.2} m/s, damped {:.3} m",
        z(&standing),
        speed_tail(&bounding),
        speed_tail(&turning),
        z(&damped)
    );
    assert!(screen_start.contains("gamepad: connected"), "{screen_start}");
    assert!(z(&standing) > 0.28, "A stood it up: {:.3} m", z(&standing));
    assert!(screen_bounding.contains("asked: bound  template SLIP  speed 1.0 m/s"), "{screen_bounding}");
    assert!((speed_tail(&bounding) - 1.0).abs() < 0.3, "the stick's 1 m/s: {:.2}", speed_tail(&bounding));
    assert!((turn - 0.5).abs() < 0.15, "the right stick's 0.5 rad/s: {turn:.2}");
    let lowest = bounding.iter().chain(&turning).map(|t| t.p_world_m[2]).fold(f64::MAX, f64::min);
    assert!(lowest > 0.15, "stayed up: lowest {lowest:.3} m");
    assert!(z(&damped) < 0.2, "B damped it: {:.3} m", z(&damped));
    assert!(screen_unplugged.contains("gamepad: LOST") && screen_unplugged.contains("closed"), "{screen_unplugged}");
}

#[test]
fn a_teleop_killed_while_bounding_leaves_the_robot_standing() {
    require_private_netns();
    assert!(bound_tests::have("tmux"), "tmux is missing: ./bound installs it");
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17677?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let truths = lcm.subscribe::<SimTruth>(channels::SIM_TRUTH, 65_536).unwrap();
    let statuses = lcm.subscribe::<bound_types::bound::ProcessStatus>(channels::BOUND_STATUS, 4096).unwrap();
    let _launch = launch(&lcm, url, dir.path());
    let tmux = Tmux::start(url, "");
    // On the bus: it hears the stack's heartbeats.
    tmux.await_screen(&["wbc", "planner"]);
    tmux.keys(&["s"]);
    let _standing = watch(&lcm, &truths, 4.0);
    tmux.keys(&["b"]);
    for _ in 0..10 {
        tmux.keys(&["w"]);
    }
    let bounding = watch(&lcm, &truths, 5.0);
    // The link is lost: teleop is killed with its terminal, sending nothing more.
    drop(tmux);
    let after = watch(&lcm, &truths, 3.0);
    let status = heartbeats(&lcm, &statuses, 1.2);
    let vx_tail = |v: &[SimTruth]| mean(v.iter().rev().take(50).map(|t| t.v_world_mps[0]));
    let z = |v: &[SimTruth]| v.last().map_or(f64::NAN, |t| t.p_world_m[2]);
    let lowest = after.iter().map(|t| t.p_world_m[2]).fold(f64::MAX, f64::min);
    // From the kill until the trunk last went faster than 0.2 m/s.
    let moving_s = after
        .iter()
        .rposition(|t| t.v_world_mps[0].abs() > 0.2)
        .map_or(0.0, |i| (after[i].utime - after[0].utime) as f64 * 1e-6);
    let wbc = &status["wbc"];
    let counter = |s: &bound_types::bound::ProcessStatus, name: &str| {
        s.counter_names.iter().position(|n| n == name).map(|i| s.counter_values[i])
    };
    eprintln!(
        "deadman: bounding {:.2} m/s; moving for {moving_s:.2} s after the kill, then {:.2} m/s, trunk {:.3} m (lowest {lowest:.3}); wbc: {:?}, operator_losses {:?}; planner: {:?}",
        vx_tail(&bounding),
        vx_tail(&after),
        z(&after),
        wbc.detail,
        counter(wbc, "operator_losses"),
        status["planner"].detail
    );
    assert!((vx_tail(&bounding) - 1.0).abs() < 0.3, "bounding at 1 m/s first: {:.2}", vx_tail(&bounding));
    assert!(vx_tail(&after).abs() < 0.2, "stopped: {:.2} m/s", vx_tail(&after));
    assert!(z(&after) > 0.28, "standing, not lying: {:.3} m", z(&after));
    assert!(lowest > 0.15, "it did not fall on the way: {lowest:.3} m");
    assert!(wbc.detail.starts_with("Standing") && wbc.detail.contains("operator lost (deadman)"), "{:?}", wbc.detail);
    assert_eq!(counter(wbc, "operator_losses"), Some(1));
    assert!(status["planner"].detail.contains("operator lost (deadman)"), "{:?}", status["planner"].detail);
}
