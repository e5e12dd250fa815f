//! Processes killed while the robot bounds, under `bound launch` in real time, inside
//! the test's private network namespace: what the rest of the stack does, and the
//! robot's truth meanwhile.

use bound_tests::live::{bus, drive_with, start_ready, user, Drive};
use bound_tests::{bound_on, exclusive, require_private_netns};
use bound_types::bound::{ProcessStatus, SimTruth, UserCommand};

/// Stand for 3 s, then bound: the operator's schedule before any fault.
const STAND_S: f64 = 3.0;
/// The processes of [`launch_file`]'s launch, whose first heartbeats start the schedule.
const PROCESSES: [&str; 4] = ["launch", "sim", "wbc", "planner"];
/// The commanded speed while bounding, m/s.
const BOUND_MPS: f32 = 1.0;

fn launch_file(dir: &tempfile::TempDir, sim_restart: &str) -> std::path::PathBuf {
    let text = format!(
        "[launch]\nsource = \"sim\"\n\
         [[process]]\nname = \"wbc\"\ncommand = [\"wbc\", \"--realtime\"]\nrestart = \"on-failure\"\n\
         [[process]]\nname = \"planner\"\ncommand = [\"planner\", \"--realtime\"]\nrestart = \"on-failure\"\n\
         [[process]]\nname = \"sim\"\nsource = \"sim\"\ncommand = [\"sim\", \"--realtime\"]\nrestart = \"{sim_restart}\"\n"
    );
    let p = dir.path().join("launch.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Kills the process `name` (its pid from its heartbeat) with SIGKILL.
fn kill_9(d: &Drive, name: &str) -> i32 {
    let pid = d.status_at(name, f64::MAX).unwrap_or_else(|| panic!("no heartbeat from {name}")).pid;
    assert!(std::process::Command::new("kill").args(["-9", &pid.to_string()]).status().unwrap().success());
    pid
}

fn pitch_roll(s: &SimTruth) -> (f64, f64) {
    let [w, x, y, z] = s.quat;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    (pitch, roll)
}

fn mean_vx<'a>(it: impl Iterator<Item = &'a SimTruth>) -> f64 {
    let v: Vec<f64> = it.map(|s| s.v_world_mps[0]).collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn counter(s: &ProcessStatus, name: &str) -> i64 {
    s.counter(name).unwrap_or_else(|| panic!("{} has no counter {name}", s.name))
}

/// The planner killed with SIGKILL while bounding at 1 m/s: wbc stands once the plans are
/// `planner_lost_ms` stale and the robot stays up; the launch restarts the planner and says
/// so; the old bound request does not restart bounding, a new one does.
#[test]
fn a_killed_planner_leaves_the_robot_standing_until_asked_again() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17671?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let _launch = start_ready(
        &lcm,
        bound_on(url).arg("launch").arg(launch_file(&dir, "never")).arg("--run-dir").arg(dir.path()),
        &PROCESSES,
    );
    const KILL_S: f64 = 8.0;
    // Bound, planner killed at 8 s, bound still asked until 11 s, stand to 12 s, bound again to 16 s.
    let schedule = |t: f64| match t {
        t if t < STAND_S => user(UserCommand::MODE_STAND, 0.0),
        t if t < 11.0 => user(UserCommand::MODE_BOUND, BOUND_MPS),
        t if t < 12.0 => user(UserCommand::MODE_STAND, 0.0),
        _ => user(UserCommand::MODE_BOUND, BOUND_MPS),
    };
    let mut killed = None;
    let d = drive_with(&lcm, 16.0, schedule, |t, d| {
        if t >= KILL_S && killed.is_none() {
            killed = Some(kill_9(d, "planner"));
        }
    });
    let before = mean_vx(d.between(6.0, KILL_S));
    let after = mean_vx(d.between(14.0, 16.0));
    let lowest = d.between(STAND_S, 16.0).map(|s| s.p_world_m[2]).fold(f64::MAX, f64::min);
    let wbc_after = d.status_at("wbc", 10.9).expect("wbc heartbeats");
    let launch_log = std::fs::read_to_string(dir.path().join("planner.log")).unwrap_or_default();
    eprintln!(
        "before {before:.2} m/s, after {after:.2} m/s, lowest {lowest:.3} m; wbc at 10.9 s: {} {:?}",
        wbc_after.detail, wbc_after.counter_values
    );
    assert!(before > 0.6, "bounding before the kill: {before:.2} m/s");
    assert!(lowest > 0.2, "the robot stayed up (lowest trunk height {lowest:.3} m)");
    assert!(wbc_after.detail.starts_with("Standing; bound again on a new request"), "{wbc_after:?}");
    assert!(counter(wbc_after, "planner_losses") >= 1, "{wbc_after:?}");
    let launch = d.status_at("launch", 11.0).expect("launch heartbeats");
    assert!(
        launch.detail.contains("last: planner exited (signal: 9 (SIGKILL)); restarting (1 of 3)"),
        "{launch:?}\n{launch_log}"
    );
    let planner = d.status_at("planner", 16.0).unwrap();
    assert_ne!(Some(planner.pid), killed, "a new planner runs");
    assert!(after > 0.6, "bounding again once asked: {after:.2} m/s");
}

/// wbc killed while bounding: the sim (as the robot behind the driver) damps after the
/// 20 ms watchdog and the robot sits down without tipping over; the restarted wbc gets it
/// up (once it is at rest, folding legs a landing swept back: `[wbc.get_up]`) but does not
/// bound on the old request. (stack/tests/get_up.rs covers every phase of the stride in
/// process; here the kill lands wherever the real-time stride is.)
#[test]
fn a_killed_wbc_lets_the_robot_sit_down_damped() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17672?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let _launch = start_ready(
        &lcm,
        bound_on(url).arg("launch").arg(launch_file(&dir, "never")).arg("--run-dir").arg(dir.path()),
        &PROCESSES,
    );
    const KILL_S: f64 = 7.0;
    let schedule = |t: f64| {
        if t < STAND_S {
            user(UserCommand::MODE_STAND, 0.0)
        } else {
            user(UserCommand::MODE_BOUND, BOUND_MPS)
        }
    };
    // The fall, the wait for rest, a fold and the stand-up: up to about 4 s after the kill.
    const END_S: f64 = 12.5;
    let d = drive_with(&lcm, END_S, schedule, |t, d| {
        if t >= KILL_S
            && d.status_at("launch", t).is_some_and(|l| !l.detail.contains("last:"))
            && d.status_at("wbc", t).is_some()
        {
            static ONCE: std::sync::Once = std::sync::Once::new();
            ONCE.call_once(|| {
                kill_9(d, "wbc");
            });
        }
    });
    let sim = d.status_at("sim", 8.5).expect("sim heartbeats");
    let worst_tilt = d
        .between(KILL_S, END_S)
        .map(|s| {
            let (p, r) = pitch_roll(s);
            p.abs().max(r.abs())
        })
        .fold(0.0, f64::max);
    let sat = d.between(8.0, 8.3).map(|s| s.p_world_m[2]).fold(f64::MAX, f64::min);
    eprintln!(
        "sim {:?} {:?}; worst tilt {worst_tilt:.2} rad; height at 8 s {sat:.3} m",
        sim.counter_names, sim.counter_values
    );
    assert!(counter(sim, "watchdog_trips") >= 1, "{sim:?}");
    assert!(worst_tilt < 0.6, "did not tip: worst tilt {worst_tilt:.2} rad");
    let wbc = d.status_at("wbc", END_S).expect("a restarted wbc");
    assert!(wbc.detail.starts_with("Standing; bound again on a new request"), "{wbc:?}");
}

/// The state source killed: wbc damps within `source_lost_ms` and says so; the launch
/// restarts the sim and wbc stands the new robot up, bounding only when asked anew.
#[test]
fn a_killed_source_makes_wbc_damp() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17673?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let _launch = start_ready(
        &lcm,
        bound_on(url).arg("launch").arg(launch_file(&dir, "on-failure")).arg("--run-dir").arg(dir.path()),
        &PROCESSES,
    );
    const KILL_S: f64 = 6.0;
    let schedule = |t: f64| {
        if t < STAND_S {
            user(UserCommand::MODE_STAND, 0.0)
        } else {
            user(UserCommand::MODE_BOUND, BOUND_MPS)
        }
    };
    let mut killed = false;
    let mut damped_at = None;
    let d = drive_with(&lcm, 10.0, schedule, |t, d| {
        if t >= KILL_S && !killed {
            kill_9(d, "sim");
            killed = true;
        }
        if killed && damped_at.is_none() && d.status_at("wbc", t).is_some_and(|w| w.detail.contains("no A1_STATE")) {
            damped_at = Some(t);
        }
    });
    let damped_at = damped_at.expect("wbc reported the silent source");
    eprintln!("wbc said so {:.2} s after the kill", damped_at - KILL_S);
    assert!(damped_at - KILL_S < 1.2, "within a heartbeat or two: {damped_at:.2} s");
    let wbc = d.status_at("wbc", 10.0).unwrap();
    assert!(counter(wbc, "source_losses") >= 1, "{wbc:?}");
    assert!(wbc.detail.starts_with("Standing; bound again on a new request"), "the new sim's robot stood up: {wbc:?}");
    let launch = d.status_at("launch", 10.0).unwrap();
    assert!(launch.detail.contains("last: sim exited (signal: 9 (SIGKILL)); restarting (1 of 3)"), "{launch:?}");
}

/// Real time with 5 % of every message lost and 1 % doubled (`--faults`, inherited by
/// every process the launch starts): the robot stands up and bounds at 1 m/s.
#[test]
fn real_time_bounding_shrugs_off_lost_and_doubled_messages() {
    require_private_netns();
    let _machine = exclusive();
    bound_tests::stalls::timed("real-time bounding with faults", bounding_with_faults);
}

/// One attempt of the test above: `Err` if the robot sagged or slowed (in real time, what a
/// stalled machine does to it too).
fn bounding_with_faults() -> Result<(), String> {
    let url = "udpm://239.255.76.67:17674?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let _launch = start_ready(
        &lcm,
        bound_on(url)
            .args(["--faults", "drop=0.05,dup=0.01,seed=4", "launch"])
            .arg(launch_file(&dir, "never"))
            .arg("--run-dir")
            .arg(dir.path()),
        &PROCESSES,
    );
    let schedule = |t: f64| {
        if t < STAND_S {
            user(UserCommand::MODE_STAND, 0.0)
        } else {
            user(UserCommand::MODE_BOUND, BOUND_MPS)
        }
    };
    let d = drive_with(&lcm, 9.0, schedule, |_, _| {});
    let held = mean_vx(d.between(7.0, 9.0));
    let lowest = d.between(STAND_S, 9.0).map(|s| s.p_world_m[2]).fold(f64::MAX, f64::min);
    let sim_log = std::fs::read_to_string(dir.path().join("sim.log")).unwrap_or_default();
    eprintln!("real time, 5 % lost, 1 % doubled: {held:.2} m/s held at 1 m/s, lowest trunk {lowest:.3} m");
    assert!(sim_log.contains("injecting transport faults"), "{sim_log}");
    if lowest <= 0.2 {
        return Err(format!("the trunk sank to {lowest:.3} m"));
    }
    if (held - 1.0).abs() >= 0.3 {
        return Err(format!("bounding with losses in real time: {held:.2} m/s held at 1 m/s"));
    }
    Ok(())
}
