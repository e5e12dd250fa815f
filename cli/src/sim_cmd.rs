//! `bound sim`: the simulated A1 on the bus.

use anyhow::Result;
use bound_bus::Lcm;
use bound_sim::process::{self, Clock, RunOptions};
use bound_sim::{Sim, SimConfig};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SimArgs {
    /// Step only when the command answering the last state has arrived (deterministic, as fast as the loop allows).
    #[arg(long)]
    lockstep: bool,
    /// Settings over config/bound.toml (only the keys you change).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Use this URDF instead of the bundled model/a1.urdf.
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Stop after this many steps.
    #[arg(long)]
    steps: Option<u64>,
}

/// Loads `[sim]` of the merged configuration and the robot.
pub fn load_sim(config: Option<&std::path::Path>, urdf: Option<&std::path::Path>) -> Result<Sim> {
    let cfg = SimConfig::from_config(&bound_config::Config::load(config)?)?;
    let robot = crate::load_robot(urdf)?;
    Ok(Sim::new(cfg, robot)?)
}

pub fn run(url: Option<&str>, args: SimArgs) -> Result<()> {
    let sim = load_sim(args.config.as_deref(), args.urdf.as_deref())?;
    let lcm = Lcm::from_env_polled(url)?;
    let stop = crate::stop_flag()?;
    let clock = if args.lockstep { Clock::Lockstep } else { Clock::RealTime };
    eprintln!("sim: {} on {} (Ctrl-C to stop)", if args.lockstep { "lockstep" } else { "real time, 1 kHz" }, lcm.url());
    let report = process::run(sim, &lcm, &RunOptions { clock, max_steps: args.steps }, &stop)?;
    eprintln!(
        "sim: {} steps in {:.2} s ({:.2}x real time), {} overruns, {} lockstep timeouts, {} commands",
        report.steps,
        report.wall_s,
        report.steps as f64 * 1e-3 / report.wall_s.max(1e-9),
        report.overruns,
        report.lockstep_timeouts,
        report.commands
    );
    Ok(())
}
