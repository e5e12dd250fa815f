//! `bound`: the operator's command line for the bound control stack.
//!
//! The library holds every command; `src/main.rs` is a one-line binary, and
//! the `tests` crate builds the same entry point for its cross-process tests.

mod arg_checks;
mod bench_cmd;
mod bench_latency;
mod demo_cmd;
mod driver_cmd;
mod experiment_cmd;
mod fuzz_cmd;
mod gait_gif;
mod launch_cmd;
mod legend;
mod log_cmd;
mod model_cmd;
mod planner_cmd;
mod push_cmd;
mod report_cmd;
mod robustness_cmd;
mod run_cmd;
mod schema;
mod send_cmd;
mod sim_cmd;
mod spy;
mod status_cmd;
mod supervise;
mod teleop;
mod types_cmd;
mod view;
mod wbc_cmd;

use anyhow::Result;
use bound_bus::isolation;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(name = "bound", version, about = "bound: fast bounding for the Unitree A1, over LCM")]
struct Cli {
    /// LCM URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0).
    #[arg(long, global = true, value_name = "URL")]
    lcm_url: Option<String>,
    /// Run in a private network namespace, so no multicast leaves it
    /// (only processes started inside it are heard).
    #[arg(long, global = true)]
    isolated: bool,
    /// Inject seeded transport faults into every message this process and the
    /// processes it starts publish, e.g. `drop=0.05,seed=7` or
    /// `LEG_PLAN:drop=0.2,delay_ms=3;*:dup=0.01` (keys: drop, dup, reorder,
    /// delay_ms, jitter_ms, reorder_ms, seed). Sets $BOUND_FAULTS.
    #[arg(long, global = true, value_name = "SPEC", value_parser = arg_checks::fault_spec)]
    faults: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the message types with their fingerprints.
    Types {
        /// Also read these .lcm files.
        #[arg(long = "types", value_name = "FILE.lcm")]
        extra: Vec<PathBuf>,
    },
    /// Watch the bus: channels, types, rates, last message.
    Spy(spy::SpyArgs),
    /// Record, replay and inspect LCM log files.
    Log {
        #[command(subcommand)]
        command: log_cmd::LogCommand,
    },
    /// Publish one message given as JSON (fields by schema name).
    Send(send_cmd::SendArgs),
    /// The robot model: mass properties, standing pose, leg kinematics.
    Model(model_cmd::ModelArgs),
    /// The Bullet simulation of the A1 as a process on the bus.
    Sim(sim_cmd::SimArgs),
    /// The whole stack over LCM, isolated, SLIP bounding ramping to 3 m/s: a run folder with log, summary and plots.
    Demo(demo_cmd::DemoArgs),
    /// A closed-loop run in the simulator: sim, wbc and planner in one process, or over LCM with --over-lcm (deterministic).
    Run(run_cmd::RunArgs),
    /// Plots of a run from its LCM log.
    Report(report_cmd::ReportArgs),
    /// The whole-body controller (estimator and leg control) as a process on the bus.
    Wbc(wbc_cmd::WbcArgs),
    /// The planner as a process on the bus (gait, templates, force QP, footholds).
    Planner(planner_cmd::PlannerArgs),
    /// The A1 driver: the robot's low-level UDP protocol <-> A1_COMMAND / A1_STATE, with the safety layer.
    Driver(driver_cmd::DriverArgs),
    /// A fake A1 on UDP: the robot's side of the protocol, backed by the Bullet sim.
    #[command(name = "fake-a1")]
    FakeA1(driver_cmd::FakeArgs),
    /// Arm (or --disarm) the A1 driver: servo commands reach the robot only when armed.
    Arm(driver_cmd::ArmArgs),
    /// Each process's health, from the heartbeats on BOUND_STATUS.
    Status(status_cmd::StatusArgs),
    /// Drive the robot from the keyboard or a gamepad (space: damping; s stand, b bound; 1 2 3 templates; arrows speed and turn), with live telemetry.
    Teleop(TeleopArgs),
    /// The robot in the browser, live from the bus or replayed from a LOG (play, pause, seek).
    View(view::ViewArgs),
    /// Start and supervise the processes of a launch file: sim, fake, hardware or FILE.toml.
    Launch(launch_cmd::LaunchArgs),
    /// Swap the state source of a running `bound launch` (sim or driver); wbc and planner keep running.
    Swap(launch_cmd::SwapArgs),
    /// Experiments: `bound experiment paper` (CoM vs LIP vs SLIP from 0 to 4 m/s, with figures).
    Experiment {
        #[command(subcommand)]
        command: experiment_cmd::ExperimentCommand,
    },
    /// Benchmarks that print figures (and JSON with --json FILE).
    Bench {
        #[command(subcommand)]
        command: bench_cmd::BenchCommand,
    },
}

/// Parses the process arguments and runs the command; exits on error.
pub fn main() {
    let cli = Cli::parse();
    // A namespace bound made (with its multicast route) is not made twice.
    // The demo always runs in a namespace of its own: its multicast stays there.
    let isolate = cli.isolated || matches!(cli.command, Command::Demo(_));
    if isolate && std::env::var_os(isolation::ISOLATED_ENV).is_none() {
        std::process::exit(rerun_isolated());
    }
    if let Some(spec) = &cli.faults {
        // Read by every bus connection made from here on, here and in the children.
        std::env::set_var(bound_bus::faults::FAULTS_ENV, spec);
    }
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// Runs this same command line, without `--isolated`, in a new namespace.
fn rerun_isolated() -> i32 {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--isolated").collect();
    let exe = match std::env::current_exe() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot find this program to run it isolated: {e}");
            return 1;
        }
    };
    match isolation::isolated_command(&exe, &args).status() {
        Ok(status) => status.code().unwrap_or(1),
        Err(e) => {
            eprintln!("error: cannot start `unshare` for --isolated ({e}); it comes with util-linux, and needs root or user namespaces");
            1
        }
    }
}

/// A flag that Ctrl-C sets, for commands that run until stopped.
pub(crate) fn stop_flag() -> Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    use anyhow::Context;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s = std::sync::Arc::clone(&stop);
    ctrlc::set_handler(move || s.store(true, std::sync::atomic::Ordering::Relaxed))
        .context("cannot install the Ctrl-C handler")?;
    Ok(stop)
}

/// The physics engine of a simulated run (`--engine`), over `[sim] engine`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum EngineArg {
    Bullet,
    Mujoco,
}

impl EngineArg {
    pub(crate) fn engine(self) -> bound_sim::Engine {
        match self {
            EngineArg::Bullet => bound_sim::Engine::Bullet,
            EngineArg::Mujoco => bound_sim::Engine::Mujoco,
        }
    }
}

/// How long a lockstep process waits for the message it needs (`[sim] lockstep_timeout_s`).
pub(crate) fn lockstep_timeout(cfg: &bound_config::Config) -> Result<std::time::Duration> {
    Ok(std::time::Duration::from_secs_f64(bound_sim::SimConfig::from_config(cfg)?.lockstep_timeout_s))
}

/// `cfg` with `[sim] engine` set to `engine` when one is given.
pub(crate) fn with_engine(
    cfg: bound_config::Config,
    engine: Option<bound_sim::Engine>,
) -> Result<bound_config::Config> {
    Ok(match engine {
        Some(e) => e.in_config(cfg, "--engine")?,
        None => cfg,
    })
}

/// `cfg` with `[sim.terrain]` from a `--terrain KIND[,KEY=VALUE...]` when one is given.
pub(crate) fn with_terrain(cfg: bound_config::Config, terrain: Option<&str>) -> Result<bound_config::Config> {
    Ok(match terrain {
        Some(t) => cfg.overlaid(&bound_sim::terrain::overlay_from_arg(t)?, "--terrain")?,
        None => cfg,
    })
}

/// The help of every `--terrain`.
pub(crate) const TERRAIN_HELP: &str = "Ground to run on, over [sim.terrain]: KIND[,KEY=VALUE...], e.g. \
`rough,height_m=0.03`, `steps,height_m=0.05`, `slope,angle_deg=-10`, `heightfield,file=F,tile_m=0.1`";

/// `bound teleop`'s options.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct TeleopArgs {
    /// A gamepad: a Linux joystick device (layout in [teleop.gamepad]), or a pipe of its events.
    #[arg(long, value_name = "DEVICE")]
    gamepad: Option<PathBuf>,
    /// Settings over config/bound.toml (only the keys you change).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Use this URDF instead of the bundled model/a1.urdf.
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
}

/// `--config` and `--urdf`, as every process of the stack takes them.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct Setup {
    /// Settings over config/bound.toml (only the keys you change).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Use this URDF instead of the bundled model/a1.urdf.
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Real-time scheduling: SCHED_FIFO at [realtime] priority, locked memory, and the
    /// [realtime] cpu if one is set; what is not permitted is said, with the fix.
    #[arg(long)]
    realtime: bool,
}

impl Setup {
    /// config/bound.toml with the `--config` file laid over it.
    pub(crate) fn config(&self) -> Result<bound_config::Config> {
        Ok(bound_config::Config::load(self.config.as_deref())?)
    }

    pub(crate) fn robot(&self) -> Result<bound_model::Robot> {
        load_robot(self.urdf.as_deref())
    }

    /// With `--realtime`: process `name` asks for real-time scheduling as `[realtime]` says,
    /// and says what it got.
    pub(crate) fn enter_realtime(&self, name: &str, cfg: &bound_config::Config) -> Result<()> {
        if !self.realtime {
            return Ok(());
        }
        let priorities: std::collections::BTreeMap<String, i32> = cfg.key("realtime", "priority")?;
        let cpus: std::collections::BTreeMap<String, i64> = cfg.key("realtime", "cpu")?;
        let Some(&priority) = priorities.get(name) else {
            anyhow::bail!("--realtime: [realtime] priority has no entry for {name}; add one, e.g. {name} = 80");
        };
        let granted =
            bound_bus::realtime::Realtime { priority, cpu: cpus.get(name).and_then(|&c| usize::try_from(c).ok()) }
                .enter();
        for line in granted.lines() {
            eprintln!("{name}: realtime {line}");
        }
        Ok(())
    }
}

/// The robot from `--urdf FILE`, or the bundled A1.
pub(crate) fn load_robot(urdf: Option<&std::path::Path>) -> Result<bound_model::Robot> {
    Ok(match urdf {
        Some(p) => bound_model::Robot::from_urdf_file(p)?,
        None => bound_model::Robot::a1(),
    })
}

fn run(cli: Cli) -> Result<()> {
    let url = cli.lcm_url.as_deref();
    match cli.command {
        Command::Types { extra } => types_cmd::run(&extra),
        Command::Spy(args) => spy::run(url, args),
        Command::Teleop(args) => {
            let cfg = bound_config::Config::load(args.config.as_deref())?;
            let stand_height_m = load_robot(args.urdf.as_deref())?.stand_hip_height_m();
            let t = teleop::Teleop::from_config(&cfg, stand_height_m)?;
            let lcm = bound_bus::Lcm::from_env(url)?;
            teleop::tui::run(&lcm, t, args.gamepad)
        }
        Command::Log { command } => log_cmd::run(url, command),
        Command::View(args) => view::run(url, args),
        Command::Send(args) => send_cmd::run(url, args),
        Command::Model(args) => model_cmd::run(args),
        Command::Sim(args) => sim_cmd::run(url, args),
        Command::Planner(args) => planner_cmd::run(url, args),
        Command::Run(args) => run_cmd::run(args),
        Command::Demo(args) => demo_cmd::run(args),
        Command::Wbc(args) => wbc_cmd::run(url, args),
        Command::Report(args) => report_cmd::run(args),
        Command::Bench { command } => bench_cmd::run(command),
        Command::Experiment { command } => experiment_cmd::run(command),
        Command::Driver(args) => driver_cmd::run_driver(url, args),
        Command::FakeA1(args) => driver_cmd::run_fake(url, args),
        Command::Arm(args) => driver_cmd::run_arm(url, args),
        Command::Status(args) => status_cmd::run(url, args),
        Command::Launch(args) => launch_cmd::run(url, args),
        Command::Swap(args) => launch_cmd::swap(url, args),
    }
}
