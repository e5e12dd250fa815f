//! `bound launch` and `bound swap`: the processes a launch file lists,
//! supervised, with the state source swappable while the controllers run.
//!
//! A launch file (TOML, see `config/launch/sim.toml`) lists processes in
//! start order. Those with a `source` form state-source groups ("sim",
//! "driver"), of which one runs at a time; `bound swap NAME` asks the
//! supervisor (over BOUND_LAUNCH) to stop the running group and start
//! `NAME`. Each process's output goes to `<run dir>/<name>.log`. A process
//! that exits is restarted if its policy says so (up to `max_restarts`);
//! otherwise a failure stops all the others and names the one that failed.
//! Ctrl-C stops everything cleanly. The supervisor's heartbeat is "launch"
//! on BOUND_STATUS, its detail starting with `source=<group>`.

use crate::supervise::{spawn, terminate, Child};
use anyhow::{bail, Context, Result};
use bound_bus::Lcm;
use bound_types::bound::{A1State, LaunchControl, ProcessStatus};
use bound_types::{channels, HeartbeatClock};
use clap::Args;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The supervisor's name on BOUND_STATUS.
const NAME: &str = "launch";
/// Pause before a restart, so a process failing at start does not spin.
const RESTART_PAUSE: Duration = Duration::from_millis(500);

/// The launch files that come with bound.
pub(crate) const BUNDLED: &[(&str, &str)] = &[
    ("sim", include_str!("../../config/launch/sim.toml")),
    ("fake", include_str!("../../config/launch/fake.toml")),
    ("hardware", include_str!("../../config/launch/hardware.toml")),
];

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum Restart {
    #[default]
    Never,
    OnFailure,
    Always,
}

fn default_max_restarts() -> u32 {
    3
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProcessSpec {
    name: String,
    command: Vec<String>,
    #[serde(default)]
    program: Option<String>,
    #[serde(default)]
    source: Option<String>,
    #[serde(default)]
    restart: Restart,
    #[serde(default = "default_max_restarts")]
    max_restarts: u32,
    #[serde(default)]
    start_delay_s: f64,
    /// A process the robot does not need (the view): its failure is said, and the rest run on.
    #[serde(default)]
    optional: bool,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct LaunchSection {
    #[serde(default)]
    source: Option<String>,
    /// Physics engine of the simulated processes (`sim`, `fake-a1`): "bullet" or "mujoco".
    #[serde(default)]
    engine: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LaunchFile {
    launch: LaunchSection,
    process: Vec<ProcessSpec>,
}

impl LaunchFile {
    pub(crate) fn parse(text: &str, origin: &str) -> Result<LaunchFile> {
        let f: LaunchFile = toml::from_str(text).with_context(|| format!("bad launch file {origin}"))?;
        let mut names: Vec<&str> = f.process.iter().map(|p| p.name.as_str()).collect();
        names.sort();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            bail!("launch file {origin}: two processes are named '{}'; names must be unique", w[0]);
        }
        if let Some(p) = f.process.iter().find(|p| p.command.is_empty() && p.program.is_none()) {
            bail!("launch file {origin}: process '{}' has an empty command", p.name);
        }
        if let Some(e) = &f.launch.engine {
            bound_sim::Engine::from_name(e)
                .map_err(|why| anyhow::anyhow!("launch file {origin}: [launch] engine: {why}"))?;
        }
        let groups = f.groups();
        match &f.launch.source {
            Some(s) if !groups.contains(s) => {
                bail!("launch file {origin}: [launch] source = '{s}' but no process has source = '{s}' (groups: {groups:?})")
            }
            None if !groups.is_empty() => bail!("launch file {origin}: set [launch] source to one of {groups:?}"),
            _ => {}
        }
        Ok(f)
    }

    /// The state-source groups, in file order.
    fn groups(&self) -> Vec<String> {
        let mut g: Vec<String> = Vec::new();
        for s in self.process.iter().filter_map(|p| p.source.clone()) {
            if !g.contains(&s) {
                g.push(s);
            }
        }
        g
    }
}

/// `sim`, `fake`, `hardware` or a file.
fn load(which: &str) -> Result<(LaunchFile, String)> {
    if let Some((_, text)) = BUNDLED.iter().find(|(n, _)| *n == which) {
        return Ok((LaunchFile::parse(text, &format!("config/launch/{which}.toml"))?, text.to_string()));
    }
    let path = Path::new(which);
    if !path.exists() {
        let names: Vec<&str> = BUNDLED.iter().map(|(n, _)| *n).collect();
        bail!("no launch file '{which}': give one of {names:?} or the path of a TOML launch file");
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok((LaunchFile::parse(&text, &path.display().to_string())?, text))
}

#[derive(Args, Debug)]
pub struct LaunchArgs {
    /// sim, fake, hardware (bundled in config/launch/) or a launch file.
    which: String,
    /// Run folder (default runs/launch-<time>).
    #[arg(long, value_name = "DIR")]
    run_dir: Option<PathBuf>,
    /// Physics engine of the simulated processes (over the file's [launch] engine; default bullet).
    #[arg(long, value_enum)]
    engine: Option<crate::EngineArg>,
}

/// The simulated processes (`sim`, `fake-a1`) of `file` run in `engine`.
fn set_engine(file: &mut LaunchFile, engine: bound_sim::Engine) {
    for p in file.process.iter_mut().filter(|p| p.program.is_none()) {
        if matches!(p.command.first().map(String::as_str), Some("sim" | "fake-a1")) {
            p.command.extend(["--engine".to_string(), engine.name().to_string()]);
        }
    }
}

struct Running {
    spec: ProcessSpec,
    child: Child,
    restarts: u32,
}

struct Supervisor {
    file: LaunchFile,
    dir: PathBuf,
    source: Option<String>,
    running: Vec<Running>,
    restarts: u64,
    swaps: u64,
    /// The last BOUND_LAUNCH request handled: its utime and what was done.
    last_request: Option<(i64, SwapResult)>,
    /// The last exit or restart, for the heartbeat (`bound status`).
    last_event: Option<String>,
}

impl Supervisor {
    fn start(&self, spec: &ProcessSpec) -> Result<Child> {
        if spec.start_delay_s > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(spec.start_delay_s));
        }
        let run_dir = self.dir.display().to_string();
        let args: Vec<String> = spec.command.iter().map(|a| a.replace("{run_dir}", &run_dir)).collect();
        eprintln!("launch: starting {} ({})", spec.name, args.join(" "));
        spawn(&self.dir, &spec.name, spec.program.as_deref(), &args)
    }

    /// Starts the processes of no group and of `group`, in file order.
    fn start_group(&mut self, group: Option<&str>, with_common: bool) -> Result<()> {
        let specs: Vec<ProcessSpec> = self
            .file
            .process
            .iter()
            .filter(|p| match &p.source {
                None => with_common,
                Some(s) => Some(s.as_str()) == group,
            })
            .cloned()
            .collect();
        for spec in specs {
            let child = self.start(&spec)?;
            self.running.push(Running { spec, child, restarts: 0 });
        }
        Ok(())
    }

    fn swap(&mut self, to: &str) -> Result<SwapResult> {
        if self.source.as_deref() == Some(to) {
            eprintln!("launch: source {to} is already running");
            return Ok(SwapResult::Already);
        }
        if !self.file.groups().iter().any(|g| g == to) {
            eprintln!("launch: swap to '{to}' ignored: this launch file's sources are {:?}", self.file.groups());
            return Ok(SwapResult::Unknown);
        }
        let old = self.source.clone();
        let (mut leaving, staying): (Vec<Running>, Vec<Running>) = std::mem::take(&mut self.running)
            .into_iter()
            .partition(|r| r.spec.source.is_some() && r.spec.source == old);
        self.running = staying;
        eprintln!(
            "launch: swap {} -> {to}: stopping {:?}",
            old.as_deref().unwrap_or("-"),
            leaving.iter().map(|r| &r.spec.name).collect::<Vec<_>>()
        );
        let mut children: Vec<Child> = leaving.drain(..).map(|r| r.child).collect();
        terminate(&mut children);
        self.start_group(Some(to), false)?;
        self.source = Some(to.to_string());
        self.swaps += 1;
        Ok(SwapResult::Swapped)
    }

    /// Restarts or reports processes that exited; `Err` is a failure that stops the launch.
    fn check(&mut self) -> Result<()> {
        let mut finished = Vec::new();
        for i in 0..self.running.len() {
            // Each exit is seen here once, so none slips by between two looks.
            let Some(status) = self.running[i].child.exited() else { continue };
            let r = &self.running[i];
            let again = match r.spec.restart {
                Restart::Always => true,
                Restart::OnFailure => !status.success(),
                Restart::Never => false,
            };
            if again && r.restarts < r.spec.max_restarts {
                let event = format!(
                    "{} exited ({status}); restarting ({} of {})",
                    r.spec.name,
                    r.restarts + 1,
                    r.spec.max_restarts
                );
                eprintln!("launch: {event}");
                self.last_event = Some(event);
                std::thread::sleep(RESTART_PAUSE);
                let spec = r.spec.clone();
                let child = self.start(&spec)?;
                self.running[i].child = child;
                self.running[i].restarts += 1;
                self.restarts += 1;
            } else if status.success() && !again {
                eprintln!("launch: {} finished ({status})", r.spec.name);
                finished.push(i);
            } else if r.spec.optional {
                let event = format!("{} exited ({status}); optional, the rest run on", r.spec.name);
                eprintln!("launch: {event}; its output is in {}", r.child.log.display());
                self.last_event = Some(event);
                finished.push(i);
            } else {
                bail!("{} exited with {status}; its output is in {}", r.spec.name, r.child.log.display());
            }
        }
        for i in finished.into_iter().rev() {
            self.running.remove(i);
        }
        Ok(())
    }

    fn heartbeat(&self) -> ProcessStatus {
        let names: Vec<&str> = self.running.iter().map(|r| r.spec.name.as_str()).collect();
        let mut detail = format!("source={}; running: {}", self.source.as_deref().unwrap_or("-"), names.join(" "));
        if let Some(e) = &self.last_event {
            detail.push_str(&format!("; last: {e}"));
        }
        let (request_utime, result) = self.last_request.map_or((0, 0), |(u, r)| (u, r as i64));
        let counters = [
            ("processes", names.len() as i64),
            ("swaps", self.swaps as i64),
            ("restarts", self.restarts as i64),
            (REQUEST_UTIME, request_utime),
            (REQUEST_RESULT, result),
        ];
        ProcessStatus::heartbeat(NAME, ProcessStatus::RUNNING, detail, 0.0, 0, &counters)
    }
}

/// Heartbeat counter of the launch: `utime` of the last BOUND_LAUNCH request handled.
const REQUEST_UTIME: &str = "request_utime";
/// Heartbeat counter of the launch: what was done with it ([`SwapResult`] as its number).
const REQUEST_RESULT: &str = "request_result";

/// What the launch did with a swap request: data in its heartbeat, which `bound swap` reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SwapResult {
    Swapped = 1,
    Already = 2,
    Unknown = 3,
}

/// Where to look and how to drive: the view's address if the file starts one, and teleop.
fn say_how_to_use(file: &LaunchFile) {
    let view = file.process.iter().find(|p| p.program.is_none() && p.command.first().is_some_and(|c| c == "view"));
    let isolated = std::env::var_os(bound_bus::isolation::ISOLATED_ENV).is_some();
    let pid = std::process::id();
    if let Some(v) = view {
        let addr = v.command.iter().position(|a| a == "--addr").and_then(|i| v.command.get(i + 1));
        let addr = addr.map_or(crate::view::DEFAULT_ADDR, |a| a.as_str());
        eprintln!("launch: watch it at http://{addr}/ (bound view)");
        if isolated {
            eprintln!(
                "launch: isolated, so the view serves inside this namespace only: open it with \
                 sudo nsenter -t {pid} -n <browser> http://{addr}/, or launch without --isolated \
                 (the bus's ttl=0 keeps multicast on this machine)"
            );
        }
    }
    if isolated {
        eprintln!("launch: drive it with `sudo nsenter -t {pid} -n ./bound teleop` (s stand, b bound, up/down speed, space e-stop)");
    } else {
        eprintln!("launch: drive it with `bound teleop` (s stand, b bound, up/down speed, space e-stop)");
    }
}

pub fn run(url: Option<&str>, args: LaunchArgs) -> Result<()> {
    let (mut file, text) = load(&args.which)?;
    let engine = match (args.engine, &file.launch.engine) {
        (Some(e), _) => Some(e.engine()),
        (None, Some(name)) => Some(bound_sim::Engine::from_name(name).map_err(anyhow::Error::msg)?),
        (None, None) => None,
    };
    if let Some(e) = engine {
        set_engine(&mut file, e);
        eprintln!("launch: simulated processes in {e}");
    }
    let dir = args
        .run_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/launch-{}", bound_bus::now_utime() / 1_000_000)));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    std::fs::write(dir.join("launch.toml"), &text)?;
    let lcm = Lcm::from_env_polled(url)?;
    let requests = lcm.subscribe::<LaunchControl>(channels::BOUND_LAUNCH, 16)?;
    let stop = crate::stop_flag()?;
    if std::env::var_os(bound_bus::isolation::ISOLATED_ENV).is_some() {
        eprintln!(
            "launch: isolated; to reach this bus from another terminal: sudo nsenter -t {} -n ./bound status",
            std::process::id()
        );
    }
    let source = file.launch.source.clone();
    let mut sup = Supervisor {
        file,
        dir: dir.clone(),
        source: source.clone(),
        running: Vec::new(),
        restarts: 0,
        swaps: 0,
        last_request: None,
        last_event: None,
    };
    eprintln!("launch: {} in {} (Ctrl-C stops all)", args.which, dir.display());
    let mut outcome = sup.start_group(source.as_deref(), true);
    if outcome.is_ok() {
        say_how_to_use(&sup.file);
    }
    let mut heartbeat = HeartbeatClock::due_now();
    while outcome.is_ok() && !stop.load(std::sync::atomic::Ordering::Relaxed) {
        if let Some(r) = lcm.recv_timeout(&requests, Duration::from_millis(50)) {
            if r.msg.command == LaunchControl::SWAP_SOURCE {
                match sup.swap(&r.msg.source) {
                    Ok(done) => sup.last_request = Some((r.msg.utime, done)),
                    Err(e) => outcome = Err(e),
                }
            }
        }
        outcome = outcome.and_then(|_| sup.check());
        if heartbeat.due(0).is_some() {
            lcm.publish(channels::BOUND_STATUS, &sup.heartbeat())?;
        }
    }
    let mut children: Vec<Child> = sup.running.drain(..).rev().map(|r| r.child).collect();
    eprintln!("launch: stopping {} processes", children.len());
    terminate(&mut children);
    outcome.map_err(|e| e.context(format!("launch stopped every process; the run folder is {}", dir.display())))
}

#[derive(Args, Debug)]
pub struct SwapArgs {
    /// The state source to run: sim or driver (a source group of the launch file).
    source: String,
    /// How long to wait for the new source's first state, s.
    #[arg(long, default_value_t = 15.0, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    timeout: f64,
}

/// The `source` field of the states a group publishes.
fn state_source(group: &str) -> Option<&'static str> {
    match group {
        "sim" => Some("sim"),
        "driver" => Some(bound_drivers::driver::SOURCE),
        _ => None,
    }
}

pub fn swap(url: Option<&str>, args: SwapArgs) -> Result<()> {
    let lcm = Lcm::from_env_polled(url)?;
    let status = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 256)?;
    let states = lcm.subscribe::<A1State>(channels::A1_STATE, 4096)?;
    let request = LaunchControl {
        utime: bound_bus::now_utime(),
        command: LaunchControl::SWAP_SOURCE,
        source: args.source.clone(),
    };
    let end = Instant::now() + Duration::from_secs_f64(args.timeout);
    let (mut confirmed, mut heard_launch) = (false, false);
    let mut last_send = Instant::now() - Duration::from_secs(2);
    while Instant::now() < end {
        if !confirmed && last_send.elapsed() >= Duration::from_secs(1) {
            lcm.publish(channels::BOUND_LAUNCH, &request)?;
            last_send = Instant::now();
        }
        lcm.pump();
        for s in status.try_iter().filter(|s| s.msg.name == NAME) {
            heard_launch = true;
            // The launch's heartbeat says, as data, what it did with this very request.
            if confirmed || s.msg.counter(REQUEST_UTIME) != Some(request.utime) {
                continue;
            }
            if s.msg.counter(REQUEST_RESULT) == Some(SwapResult::Unknown as i64) {
                bail!("the launch has no source '{}' to swap to ({})", args.source, s.msg.detail);
            }
            confirmed = true;
            eprintln!("swap: launch runs {}", s.msg.detail);
        }
        if confirmed {
            let Some(want) = state_source(&args.source) else { return Ok(()) };
            if let Some(s) = states.try_iter().find(|s| s.msg.source == want) {
                println!("swap: A1_STATE now from '{}' (tick {}); wbc resets, damps, then stands", want, s.msg.tick);
                return Ok(());
            }
        } else {
            for _ in states.try_iter() {}
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    if !heard_launch {
        bail!(
            "no `bound launch` heard on {} ({}): swap works on a stack started with `bound launch sim|fake|hardware`",
            channels::BOUND_STATUS,
            lcm.url()
        );
    }
    if !confirmed {
        bail!("`bound launch` did not switch to '{}' within {:.0} s: is it a source of its launch file? (its output says)", args.source, args.timeout);
    }
    bail!(
        "the launch runs '{}' but no A1_STATE came from it within {:.0} s: see that process's log in the run folder",
        args.source,
        args.timeout
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_launch_files_parse_and_run_the_loops_real_time() {
        for (name, text) in BUNDLED {
            let f = LaunchFile::parse(text, name).unwrap_or_else(|e| panic!("{name}: {e:#}"));
            // The loops and the robot's side; not the logger, nor what the robot does not need (the view).
            for p in f.process.iter().filter(|p| p.name != "logger" && !p.optional) {
                assert!(p.command.iter().any(|a| a == "--realtime"), "{name}: {} runs without --realtime", p.name);
            }
            assert!(f.process.iter().any(|p| p.name == "view" && p.optional), "{name} starts the view, optional");
        }
    }
}
