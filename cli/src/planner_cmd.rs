//! `bound planner`: the planner on the bus.

use anyhow::Result;
use bound_bus::Lcm;
use bound_planner::{Planner, PlannerConfig};
use clap::Args;

#[derive(Args, Debug)]
pub struct PlannerArgs {
    #[command(flatten)]
    setup: crate::Setup,
    /// Stop after this many plans.
    #[arg(long)]
    plans: Option<u64>,
    /// Wait for the user command of each estimate's time before planning (deterministic runs).
    #[arg(long)]
    lockstep: bool,
}

pub fn run(url: Option<&str>, args: PlannerArgs) -> Result<()> {
    let planner = Planner::new(PlannerConfig::from_config(&args.setup.config()?)?, &args.setup.robot()?);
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
