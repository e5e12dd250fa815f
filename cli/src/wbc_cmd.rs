//! `bound wbc`: the whole-body controller on the bus.

use anyhow::Result;
use bound_bus::Lcm;
use bound_wbc::{Wbc, WbcConfig};
use clap::Args;
use std::time::Duration;

#[derive(Args, Debug)]
pub struct WbcArgs {
    /// Wait for each state's user command and plan before answering (deterministic runs).
    #[arg(long)]
    lockstep: bool,
    #[command(flatten)]
    setup: crate::Setup,
}

pub fn run(url: Option<&str>, args: WbcArgs) -> Result<()> {
    let wbc = Wbc::new(WbcConfig::from_config(&args.setup.config()?)?, args.setup.robot()?);
    let lcm = Lcm::from_env_polled(url)?;
    let stop = crate::stop_flag()?;
    eprintln!(
        "wbc: answering A1_STATE on {}{} (Ctrl-C to stop)",
        lcm.url(),
        if args.lockstep { " in lockstep" } else { "" }
    );
    let r = bound_wbc::process::run(wbc, &lcm, args.lockstep, Duration::from_secs(1), &stop)?;
    eprintln!("wbc: {} states, {} lockstep timeouts", r.states, r.lockstep_timeouts);
    Ok(())
}
