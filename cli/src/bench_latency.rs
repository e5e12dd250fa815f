//! `bound bench latency`: A1_STATE published -> A1_COMMAND back, through wbc and the
//! planner in real time, beside a C echo on Debian's liblcm in the same run.
//!
//! This process plays the robot: at 1 kHz it publishes a standing A1's state
//! (tick k, as the sim or the driver would) and waits up to
//! [`ANSWER_WAIT`] for the command of tick k. Two buses (ports) are
//! measured in alternating blocks, so a busy moment of this shared machine
//! falls on both: one with `bound wbc` and `bound planner` bounding (their
//! full 1 kHz and 500 Hz work on every state), one with `bus/bench/a1_echo.c`,
//! which answers each state at once with nothing computed: the floor any
//! LCM controller on this machine sits on. Both run with the same
//! scheduling (`--realtime`, or `chrt -f` for the echo) when this one does.

use crate::supervise::{spawn, terminate, Child};
use anyhow::{bail, Context, Result};
use bound_bus::Lcm;
use bound_types::bound::{A1Command, A1State, UserCommand};
use bound_types::channels;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// How long a state waits for its command before it counts as unanswered.
const ANSWER_WAIT: Duration = Duration::from_millis(20);
/// States per block before the other bus's turn.
const BLOCK: usize = 500;
/// The robot's period.
const PERIOD: Duration = Duration::from_millis(1);
/// Standing (wbc stands up in `[wbc] stand_up_s`, 1.5 s), then bounding, before measuring, s.
const WARMUP_STAND_S: f64 = 2.5;
const WARMUP_BOUND_S: f64 = 0.5;
/// SCHED_FIFO priority of this process (the robot's side) and of the echo (as wbc).
const ROBOT_PRIORITY: i32 = 90;
const ECHO_PRIORITY: i32 = 85;

/// Latencies of one bus, µs, and the states not answered.
#[derive(Default)]
struct Side {
    latencies_us: Vec<f64>,
    unanswered: usize,
}

impl Side {
    fn figures(&self) -> serde_json::Value {
        let mut v = self.latencies_us.clone();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| if v.is_empty() { f64::NAN } else { v[((p * v.len() as f64) as usize).min(v.len() - 1)] };
        json!({"p50_us": q(0.5), "p99_us": q(0.99), "max_us": v.last().copied().unwrap_or(f64::NAN),
               "answered": v.len(), "unanswered": self.unanswered})
    }
}

/// Builds the C echo against lcm-gen's C types of bound's schema, in `dir`.
fn build_echo(dir: &Path) -> Result<PathBuf> {
    let gen = dir.join("c");
    std::fs::create_dir_all(&gen)?;
    let mut lcm_files = Vec::new();
    for (name, text) in bound_types::SCHEMA_SOURCES.iter().filter(|(n, _)| n.starts_with("a1_")) {
        let p = dir.join(name);
        std::fs::write(&p, text)?;
        lcm_files.push(p);
    }
    let status = Command::new("lcm-gen")
        .arg("-c")
        .arg("--c-cpath")
        .arg(&gen)
        .arg("--c-hpath")
        .arg(&gen)
        .args(&lcm_files)
        .status()
        .context("cannot run lcm-gen (Debian's liblcm-bin; ./bound installs it)")?;
    if !status.success() {
        bail!("lcm-gen -c failed on bound's a1_* types");
    }
    let src = dir.join("a1_echo.c");
    std::fs::write(&src, include_str!("../../bus/bench/a1_echo.c"))?;
    let c_files: Vec<PathBuf> = std::fs::read_dir(&gen)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "c"))
        .collect();
    let bin = dir.join("a1_echo");
    let out = Command::new("cc")
        .args(["-O2", "-o"])
        .arg(&bin)
        .arg(&src)
        .args(&c_files)
        .arg("-I")
        .arg(&gen)
        .arg("-llcm")
        .output()
        .context("cannot run cc (gcc; ./bound installs it)")?;
    if !out.status.success() {
        bail!("cannot build the C echo: {}", String::from_utf8_lossy(&out.stderr));
    }
    Ok(bin)
}

fn url_on(port: u16) -> String {
    format!("udpm://239.255.76.67:{port}?ttl=0")
}

/// Publishes `state` as tick `tick` and waits for its command; the latency, µs.
fn round_trip(
    lcm: &Lcm,
    rx: &crossbeam_channel::Receiver<bound_bus::Received<A1Command>>,
    state: &mut A1State,
    tick: i64,
) -> Result<Option<f64>> {
    state.tick = tick;
    state.utime = tick * 1000;
    let sent = Instant::now();
    lcm.publish(channels::A1_STATE, state)?;
    Ok(lcm.recv_until(rx, ANSWER_WAIT, |c| c.msg.tick == tick).map(|_| sent.elapsed().as_secs_f64() * 1e6))
}

/// One bus: its connection, the commands coming back, and what was measured.
struct Bus {
    lcm: Lcm,
    commands: crossbeam_channel::Receiver<bound_bus::Received<A1Command>>,
    side: Side,
    tick: i64,
}

impl Bus {
    fn open(port: u16) -> Result<Bus> {
        let lcm = Lcm::new_polled(&url_on(port).parse()?)?;
        let commands = lcm.subscribe::<A1Command>(channels::A1_COMMAND, 4096)?;
        Ok(Bus { lcm, commands, side: Side::default(), tick: 0 })
    }

    /// `n` states at 1 kHz; measured or not.
    fn run(&mut self, state: &mut A1State, n: usize, measure: bool, user: Option<&UserCommand>) -> Result<()> {
        let mut next = Instant::now();
        for _ in 0..n {
            if let Some(u) = user {
                if self.tick % 50 == 0 {
                    self.lcm.publish(channels::USER_COMMAND, &UserCommand { utime: self.tick * 1000, ..u.clone() })?;
                }
            }
            self.tick += 1;
            let answer = round_trip(&self.lcm, &self.commands, state, self.tick)?;
            if measure {
                match answer {
                    Some(us) => self.side.latencies_us.push(us),
                    None => self.side.unanswered += 1,
                }
            }
            next += PERIOD;
            match next.checked_duration_since(Instant::now()) {
                Some(wait) => std::thread::sleep(wait),
                None => next = Instant::now(),
            }
        }
        Ok(())
    }
}

pub fn bench(states: usize, realtime: bool, json_file: Option<PathBuf>) -> Result<()> {
    if std::env::var_os(bound_bus::isolation::ISOLATED_ENV).is_none() {
        bail!("bench latency puts multicast on the bus: run it as `./bound --isolated bench latency`");
    }
    let dir = std::env::temp_dir().join(format!("bound-bench-latency-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let echo_bin = build_echo(&dir)?;
    let (stack_port, echo_port) = (17991, 17992);
    let rt: Vec<String> = if realtime { vec!["--realtime".into()] } else { vec![] };
    let with_url = |port: u16, args: &[&str]| -> Vec<String> {
        ["--lcm-url".to_string(), url_on(port)]
            .into_iter()
            .chain(args.iter().map(|s| s.to_string()))
            .chain(rt.iter().cloned())
            .collect()
    };
    let mut children: Vec<Child> = vec![
        spawn(&dir, "wbc", None, &with_url(stack_port, &["wbc"]))?,
        spawn(&dir, "planner", None, &with_url(stack_port, &["planner"]))?,
    ];
    let chrt_ok = realtime
        && Command::new("chrt").args(["-f", &ECHO_PRIORITY.to_string(), "true"]).status().is_ok_and(|s| s.success());
    let echo_args: Vec<String> = if chrt_ok {
        vec!["-f".into(), ECHO_PRIORITY.to_string(), echo_bin.display().to_string(), url_on(echo_port)]
    } else {
        vec![url_on(echo_port)]
    };
    children.push(spawn(
        &dir,
        "a1_echo",
        Some(if chrt_ok { "chrt" } else { echo_bin.to_str().unwrap_or("a1_echo") }),
        &echo_args,
    )?);
    let result = measure(states, realtime, stack_port, echo_port);
    terminate(&mut children);
    let (stack, echo) = result.with_context(|| format!("each process's output is in {}", dir.display()))?;
    let _ = std::fs::remove_dir_all(&dir);
    let (s, e) = (stack.figures(), echo.figures());
    let ratio = |k: &str| s[k].as_f64().unwrap_or(f64::NAN) / e[k].as_f64().unwrap_or(f64::NAN);
    let out = json!({
        "states_each": states, "block": BLOCK, "realtime": realtime, "echo_chrt": chrt_ok,
        "stack": s, "echo": e,
        "ratio_p50_stack_vs_echo": ratio("p50_us"), "ratio_p99_stack_vs_echo": ratio("p99_us"),
    });
    println!(
        "bench latency: A1_STATE -> A1_COMMAND at 1 kHz, {states} states each, alternating blocks of {BLOCK}{}",
        if realtime { ", real-time scheduling" } else { "" }
    );
    println!("{:<26} {:>9} {:>9} {:>9} {:>11}", "", "p50 us", "p99 us", "max us", "unanswered");
    for (name, f) in [("wbc + planner (bounding)", &out["stack"]), ("liblcm C echo", &out["echo"])] {
        println!(
            "{:<26} {:>9.1} {:>9.1} {:>9.0} {:>11}",
            name,
            f["p50_us"].as_f64().unwrap_or(f64::NAN),
            f["p99_us"].as_f64().unwrap_or(f64::NAN),
            f["max_us"].as_f64().unwrap_or(f64::NAN),
            f["unanswered"]
        );
    }
    println!("ratio stack / echo: p50 {:.2}, p99 {:.2}", ratio("p50_us"), ratio("p99_us"));
    if let Some(f) = json_file {
        std::fs::write(&f, serde_json::to_string_pretty(&out)? + "\n")
            .with_context(|| format!("cannot write {}", f.display()))?;
    }
    Ok(())
}

/// Warms both up, then alternates measured blocks; (stack, echo).
fn measure(states: usize, realtime: bool, stack_port: u16, echo_port: u16) -> Result<(Side, Side)> {
    if realtime {
        let granted = bound_bus::realtime::Realtime { priority: ROBOT_PRIORITY, cpu: None }.enter();
        for line in granted.lines() {
            eprintln!("bench: realtime {line}");
        }
    }
    let (mut stack, mut echo) = (Bus::open(stack_port)?, Bus::open(echo_port)?);
    std::thread::sleep(Duration::from_millis(500));
    let mut state = bound_sim::Sim::a1_default().state();
    let stand =
        UserCommand { mode: UserCommand::MODE_STAND, template_id: UserCommand::TEMPLATE_SLIP, ..Default::default() };
    let bound = UserCommand { mode: UserCommand::MODE_BOUND, vx_mps: 1.0, ..stand.clone() };
    eprintln!("bench: warming up ({WARMUP_STAND_S} s standing, {WARMUP_BOUND_S} s bounding)");
    stack.run(&mut state, (WARMUP_STAND_S * 1e3) as usize, false, Some(&stand))?;
    stack.run(&mut state, (WARMUP_BOUND_S * 1e3) as usize, false, Some(&bound))?;
    echo.run(&mut state, 500, false, None)?;
    let pb = crate::run_cmd::progress((2 * states) as u64);
    let mut done = 0;
    while done < states {
        let n = BLOCK.min(states - done);
        stack.run(&mut state, n, true, Some(&bound))?;
        echo.run(&mut state, n, true, None)?;
        done += n;
        pb.set_position((2 * done) as u64);
    }
    pb.finish_and_clear();
    if stack.side.latencies_us.is_empty() {
        bail!("wbc never answered");
    }
    Ok((stack.side, echo.side))
}
