//! `bound planner`: the planner on the bus.

use anyhow::Result;
use bound_bus::Lcm;
use bound_planner::{Planner, PlannerConfig};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PlannerArgs {
    /// Settings over config/bound.toml (only the keys you change).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Use this URDF instead of the bundled model/a1.urdf.
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Stop after this many plans.
    #[arg(long)]
    plans: Option<u64>,
    /// Wait for the user command of each estimate's time before planning (deterministic runs).
    #[arg(long)]
    lockstep: bool,
}

pub fn load_planner(config: Option<&std::path::Path>, urdf: Option<&std::path::Path>) -> Result<Planner> {
    let cfg = PlannerConfig::from_config(&bound_config::Config::load(config)?)?;
    let robot = crate::load_robot(urdf)?;
    Ok(Planner::new(cfg, &robot))
}

pub fn run(url: Option<&str>, args: PlannerArgs) -> Result<()> {
    let planner = load_planner(args.config.as_deref(), args.urdf.as_deref())?;
    let lcm = Lcm::from_env_polled(url)?;
    let stop = crate::stop_flag()?;
    eprintln!(
        "planner: planning on STATE_ESTIMATE at {} Hz on {} (Ctrl-C to stop)",
        planner.config().rate_hz,
        lcm.url()
    );
    let lockstep = args.lockstep.then_some(std::time::Duration::from_secs(1));
    let r = bound_planner::process::run(planner, &lcm, args.plans, lockstep, &stop)?;
    eprintln!(
        "planner: {} estimates, {} plans, {} infeasible, {} failed QPs, {} lockstep timeouts",
        r.estimates, r.plans, r.qp_infeasible, r.qp_failed, r.lockstep_timeouts
    );
    Ok(())
}
