//! `bound teleop` as a person uses it, driven through tmux: from a fresh `bound launch
//! sim`, stand the robot up, bound at 2 m/s with SLIP, switch to LIP, stop and damp.

use bound_tests::live::{bus, start};
use bound_tests::{bound, bound_on, exclusive, require_private_netns};
use bound_types::bound::SimTruth;
use bound_types::channels;
use std::process::Command;
use std::time::{Duration, Instant};

/// A tmux server of the test's own, with `bound teleop` in a 120x30 window.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn start(url: &str) -> Tmux {
        let socket = format!("bound-teleop-test-{}", std::process::id());
        let exe = bound().get_program().to_owned();
        let cmd = format!("{} --lcm-url '{url}' teleop", exe.display());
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

/// SIM_TRUTH samples (every 10 ms) for `seconds`.
fn watch(
    lcm: &bound_bus::Lcm,
    rx: &crossbeam_channel::Receiver<bound_bus::Received<SimTruth>>,
    seconds: f64,
) -> Vec<SimTruth> {
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    let mut out: Vec<SimTruth> = Vec::new();
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        if let Some(t) = lcm.recv_timeout(rx, left.min(Duration::from_millis(20))) {
            if out.last().is_none_or(|l| t.msg.utime - l.utime >= 10_000) {
                out.push(t.msg);
            }
        }
    }
    out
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
    let _launch = start(bound_on(url).args(["launch", "sim", "--run-dir"]).arg(dir.path()));
    std::thread::sleep(Duration::from_secs(2));
    let tmux = Tmux::start(url);
    std::thread::sleep(Duration::from_secs(1));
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
    let slowing = watch(&lcm, &truths, 3.0);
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
