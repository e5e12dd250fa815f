//! `bound demo`: the whole stack over LCM, SLIP bounding ramping to 3 m/s,
//! in a private network namespace, leaving a run folder with the processes'
//! output, the log, a summary and plots.

use crate::run_cmd::{self, RunArgs};
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Top commanded speed, m/s.
    #[arg(long, default_value_t = 3.0, value_parser = crate::arg_checks::non_negative, allow_negative_numbers = true)]
    speed: f64,
    /// Ramp of the command, m/s².
    #[arg(long, default_value_t = 0.25, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    ramp: f64,
    /// Bounding time after 2 s of standing, s.
    #[arg(long, default_value_t = 14.0, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    duration: f64,
    /// Physics engine (default: [sim] engine, bullet).
    #[arg(long, value_enum)]
    engine: Option<crate::EngineArg>,
    /// The run folder (default runs/demo-<time>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

pub fn run(args: DemoArgs) -> Result<()> {
    crate::arg_checks::speed_command(&bound_config::Config::defaults(), "--speed", args.speed)?;
    let dir = args.out.unwrap_or_else(|| PathBuf::from(format!("runs/demo-{}", bound_bus::now_utime() / 1_000_000)));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (summary, log) = (dir.join("summary.json"), dir.join("run.lcm"));
    eprintln!(
        "demo: sim, wbc and planner over LCM in lockstep, SLIP bounding ramping to {} m/s; run folder {}",
        args.speed,
        dir.display()
    );
    let run = RunArgs {
        template: "slip".into(),
        speed: args.speed,
        ramp: args.ramp,
        duration: args.duration,
        stand: 2.0,
        config: None,
        json: Some(summary.clone()),
        log: Some(log.clone()),
        over_lcm: true,
        via_driver: false,
        engine: args.engine,
        terrain: None,
        yaw_rate: 0.0,
        run_dir: Some(dir.clone()),
        external: Vec::new(),
    };
    run_cmd::run(run)?;
    let plots = crate::report_cmd::plots(&log, &dir)?;
    let figures: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary)?)?;
    let mut md = String::from("# bound demo\n\n| figure | value |\n|---|---|\n");
    for (k, v) in figures.as_object().into_iter().flatten() {
        md.push_str(&format!("| {k} | {v} |\n"));
    }
    md.push('\n');
    for p in &plots {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        md.push_str(&format!("![{name}]({name})\n"));
    }
    std::fs::write(dir.join("summary.md"), md)?;
    eprintln!(
        "demo: wrote {} (summary.json, summary.md, run.lcm, {} plots, one log per process)",
        dir.display(),
        plots.len()
    );
    eprintln!("demo: watch it again in the browser: ./bound view {}", log.display());
    eprintln!(
        "demo: drive it yourself: ./bound launch sim (watch at http://{}/), then ./bound teleop",
        crate::view::DEFAULT_ADDR
    );
    Ok(())
}
