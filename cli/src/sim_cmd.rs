//! `bound sim`: the simulated A1 on the bus.

use anyhow::Result;
use bound_bus::Lcm;
use bound_sim::process::{self, Clock, RunOptions};
use bound_sim::{Sim, SimConfig};
use clap::Args;

#[derive(Args, Debug)]
pub struct SimArgs {
    /// Step only when the command answering the last state has arrived (deterministic, as fast as the loop allows).
    #[arg(long)]
    lockstep: bool,
    /// Physics engine (default: [sim] engine, bullet).
    #[arg(long, value_enum)]
    engine: Option<crate::EngineArg>,
    #[arg(long, value_name = "KIND[,KEY=VALUE...]", help = crate::TERRAIN_HELP)]
    terrain: Option<String>,
    #[command(flatten)]
    setup: crate::Setup,
    /// Stop after this many steps.
    #[arg(long)]
    steps: Option<u64>,
}

pub fn run(url: Option<&str>, args: SimArgs) -> Result<()> {
    let cfg = crate::with_engine(args.setup.config()?, args.engine.map(crate::EngineArg::engine))?;
    let cfg = crate::with_terrain(cfg, args.terrain.as_deref())?;
    args.setup.enter_realtime("sim", &cfg)?;
    let sim = Sim::new(SimConfig::from_config(&cfg)?, args.setup.robot()?)?;
    let lcm = Lcm::from_env_polled(url)?;
    let stop = crate::stop_flag()?;
    let clock = if args.lockstep { Clock::Lockstep } else { Clock::RealTime };
    eprintln!(
        "sim: {}, {} on {} (Ctrl-C to stop)",
        sim.engine(),
        if args.lockstep { "lockstep" } else { "real time, 1 kHz" },
        lcm.url()
    );
    let report = process::run(sim, &lcm, &RunOptions { clock, max_steps: args.steps }, &stop)?;
    eprintln!(
        "sim: {} steps in {:.3} s ({:.2}x real time), {} overruns losing {:.3} s, {} lockstep timeouts, {} commands",
        report.steps,
        report.wall_s,
        report.steps as f64 * 1e-3 / report.wall_s.max(1e-9),
        report.overruns,
        report.overrun_lost_s,
        report.lockstep_timeouts,
        report.commands
    );
    Ok(())
}
