//! A live stack under test: processes stopped when the test ends, heartbeats,
//! and an operator sending USER_COMMANDs while the robot's truth is sampled.

use bound_bus::Lcm;
use bound_types::bound::{ProcessStatus, SimTruth, UserCommand};
use bound_types::channels;
use std::collections::BTreeMap;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// A child that is stopped (SIGINT, then kill) when the test ends.
pub struct Proc(pub Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = Command::new("kill").args(["-INT", &self.0.id().to_string()]).status();
        let end = Instant::now() + Duration::from_secs(5);
        while self.0.try_wait().ok().flatten().is_none() && Instant::now() < end {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `cmd` with no standard input.
pub fn start(cmd: &mut Command) -> Proc {
    Proc(cmd.stdin(std::process::Stdio::null()).spawn().expect("spawn bound"))
}

/// A polled bus connection on `url`.
pub fn bus(url: &str) -> Lcm {
    Lcm::new_polled(&url.parse().unwrap()).unwrap()
}

/// Heartbeats heard within `for_s`, newest per name.
pub fn heartbeats(
    lcm: &Lcm,
    rx: &crossbeam_channel::Receiver<bound_bus::Received<ProcessStatus>>,
    for_s: f64,
) -> BTreeMap<String, ProcessStatus> {
    let mut m = BTreeMap::new();
    let end = Instant::now() + Duration::from_secs_f64(for_s);
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        if let Some(r) = lcm.recv_timeout(rx, left) {
            m.insert(r.msg.name.clone(), r.msg);
        }
    }
    m
}

/// Waits until each of `names` has sent a heartbeat, at most `within`; panics naming the
/// processes never heard. Every bound process sends its first heartbeat once it listens
/// to the bus, so this is the moment it is ready. Returns the newest heartbeat per name.
pub fn await_heartbeats(lcm: &Lcm, names: &[&str], within: Duration) -> BTreeMap<String, ProcessStatus> {
    let rx = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 4096).unwrap();
    let mut m = BTreeMap::new();
    let end = Instant::now() + within;
    while names.iter().any(|n| !m.contains_key(*n)) {
        let Some(left) = end.checked_duration_since(Instant::now()) else {
            let missing: Vec<_> = names.iter().filter(|n| !m.contains_key(**n)).collect();
            panic!("no heartbeat from {missing:?} within {:.0} s (heard: {:?})", within.as_secs_f64(), m.keys());
        };
        if let Some(r) = lcm.recv_timeout(&rx, left) {
            m.insert(r.msg.name.clone(), r.msg);
        }
    }
    m
}

/// Starts `cmd` (a `bound launch ...`) and returns once every process of `names` has sent
/// its first heartbeat.
pub fn start_ready(lcm: &Lcm, cmd: &mut Command, names: &[&str]) -> Proc {
    let p = start(cmd);
    await_heartbeats(lcm, names, crate::wait::START);
    p
}

/// A SLIP user command of `mode` at `vx` m/s, stamped now.
pub fn user(mode: i8, vx: f32) -> UserCommand {
    UserCommand {
        utime: bound_bus::now_utime(),
        mode,
        template_id: UserCommand::TEMPLATE_SLIP,
        vx_mps: vx,
        ..Default::default()
    }
}

/// What an operator saw while driving the stack.
#[derive(Default)]
pub struct Drive {
    /// (time s, truth) every 10 ms.
    pub truths: Vec<(f64, SimTruth)>,
    /// (time s, heartbeat) as heard.
    pub statuses: Vec<(f64, ProcessStatus)>,
}

impl Drive {
    /// The newest heartbeat of `name` heard by `t` s.
    pub fn status_at(&self, name: &str, t: f64) -> Option<&ProcessStatus> {
        self.statuses.iter().filter(|(at, s)| *at <= t && s.name == name).map(|(_, s)| s).next_back()
    }

    /// Truth samples from `from` to `to` s.
    pub fn between(&self, from: f64, to: f64) -> impl Iterator<Item = &SimTruth> {
        self.truths.iter().filter(move |(t, _)| *t >= from && *t < to).map(|(_, s)| s)
    }
}

/// Sends `commands(t)` every 50 ms for `seconds` while sampling SIM_TRUTH and
/// BOUND_STATUS; `at(t)` runs each loop (to kill a process at a time, say).
pub fn drive_with(
    lcm: &Lcm,
    seconds: f64,
    commands: impl Fn(f64) -> UserCommand,
    mut at: impl FnMut(f64, &Drive),
) -> Drive {
    let truths = lcm.subscribe::<SimTruth>(channels::SIM_TRUTH, 65_536).unwrap();
    let statuses = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 4096).unwrap();
    let t0 = Instant::now();
    let mut out = Drive::default();
    let mut last_cmd = t0 - Duration::from_secs(1);
    while t0.elapsed().as_secs_f64() < seconds {
        let t = t0.elapsed().as_secs_f64();
        if last_cmd.elapsed() >= Duration::from_millis(50) {
            lcm.publish(channels::USER_COMMAND, &commands(t)).unwrap();
            last_cmd = Instant::now();
        }
        lcm.pump();
        if let Some(tr) = truths.try_iter().last() {
            if out.truths.last().is_none_or(|(s, _)| t - s >= 0.01) {
                out.truths.push((t, tr.msg));
            }
        }
        out.statuses.extend(statuses.try_iter().map(|s| (t, s.msg)));
        at(t, &out);
        std::thread::sleep(Duration::from_millis(2));
    }
    out
}

/// [`drive_with`] with nothing done on the way; the truth samples.
pub fn drive(lcm: &Lcm, seconds: f64, commands: impl Fn(f64) -> UserCommand) -> Vec<(f64, SimTruth)> {
    drive_with(lcm, seconds, commands, |_, _| {}).truths
}
