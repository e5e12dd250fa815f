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
    let cfg = args.setup.config()?;
    args.setup.enter_realtime("planner", &cfg)?;
    let planner = Planner::new(PlannerConfig::from_config(&cfg)?, &args.setup.robot()?);
    let schedule = bound_planner::PlanSchedule::from_config(&cfg)?;
    let lcm = Lcm::from_env_polled(url)?;
    let stop = crate::stop_flag()?;
    eprintln!(
        "planner: planning on STATE_ESTIMATE at {} Hz on {} (Ctrl-C to stop)",
        planner.config().rate_hz,
        lcm.url()
    );
    let lockstep = args.lockstep.then_some(crate::lockstep_timeout(&cfg)?);
    let r = bound_planner::process::run(planner, schedule, &lcm, args.plans, lockstep, &stop)?;
    eprintln!(
        "planner: {} estimates, {} plans, {} infeasible, {} failed QPs, {} lockstep timeouts",
        r.estimates, r.plans, r.qp_infeasible, r.qp_failed, r.lockstep_timeouts
    );
    Ok(())
}
