//! `bound wbc`: the whole-body controller on the bus.

use anyhow::Result;
use bound_bus::Lcm;
use bound_wbc::{Wbc, WbcConfig};
use clap::Args;

#[derive(Args, Debug)]
pub struct WbcArgs {
    /// Wait for each state's user command and plan before answering (deterministic runs).
    #[arg(long)]
    lockstep: bool,
    #[command(flatten)]
    setup: crate::Setup,
}

pub fn run(url: Option<&str>, args: WbcArgs) -> Result<()> {
    let cfg = args.setup.config()?;
    args.setup.enter_realtime("wbc", &cfg)?;
    let wbc = Wbc::new(WbcConfig::from_config(&cfg)?, args.setup.robot()?);
    let schedule = bound_planner::PlanSchedule::from_config(&cfg)?;
    let lcm = Lcm::from_env_polled(url)?;
    let stop = crate::stop_flag()?;
    eprintln!(
        "wbc: answering A1_STATE on {}{} (Ctrl-C to stop)",
        lcm.url(),
        if args.lockstep { " in lockstep" } else { "" }
    );
    let r = bound_wbc::process::run(wbc, schedule, &lcm, args.lockstep, crate::lockstep_timeout(&cfg)?, &stop)?;
    eprintln!("wbc: {} states, {} lockstep timeouts", r.states, r.lockstep_timeouts);
    Ok(())
}
