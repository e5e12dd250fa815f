//! `bound wbc`: the whole-body controller on the bus.

use anyhow::Result;
use bound_bus::Lcm;
use bound_wbc::{Wbc, WbcConfig};
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Args, Debug)]
pub struct WbcArgs {
    /// Wait for each state's user command and plan before answering (deterministic runs).
    #[arg(long)]
    lockstep: bool,
    /// Settings over config/bound.toml.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Use this URDF instead of the bundled model/a1.urdf.
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
}

pub fn run(url: Option<&str>, args: WbcArgs) -> Result<()> {
    let cfg = WbcConfig::from_config(&bound_config::Config::load(args.config.as_deref())?)?;
    let wbc = Wbc::new(cfg, crate::load_robot(args.urdf.as_deref())?);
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
