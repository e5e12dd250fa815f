//! `bound experiment push`: the largest push survived while bounding, per direction,
//! speed and engine (in process; see `bound_stack::push`).

use anyhow::{Context, Result};
use bound_stack::push::{largest_survived, Direction, PUSH_DURATION_S, WATCH_S};
use clap::Args;
use serde_json::json;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PushArgs {
    /// Physics engine: bullet, mujoco, or both.
    #[arg(long, value_enum, default_value_t = crate::experiment_cmd::EngineChoice::Both)]
    engine: crate::experiment_cmd::EngineChoice,
    /// Bounding speeds to push at, m/s.
    #[arg(long, value_delimiter = ',', default_values_t = [1.0, 2.0], value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    speeds: Vec<f64>,
    /// Impulse step, N s.
    #[arg(long, default_value_t = 2.0, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    step: f64,
    /// Largest impulse tried, N s.
    #[arg(long, default_value_t = 30.0, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    max: f64,
    /// Also write the figures as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

pub fn run(args: PushArgs) -> Result<()> {
    let engines = args.engine.engines();
    let cases: Vec<_> = engines
        .iter()
        .flat_map(|&e| args.speeds.iter().flat_map(move |&v| Direction::ALL.map(|d| (e, v, d))))
        .collect();
    let pb = crate::run_cmd::progress(cases.len() as u64);
    let mut rows = Vec::new();
    for (i, (engine, speed, dir)) in cases.iter().enumerate() {
        pb.set_message(format!("{engine}, {speed} m/s, {}", dir.name()));
        let survived = largest_survived(*engine, *speed, *dir, args.step, args.max);
        rows.push(json!({"engine": engine.name(), "speed_mps": speed, "direction": dir.name(), "largest_survived_ns": survived}));
        pb.set_position(i as u64 + 1);
    }
    pb.finish_and_clear();
    println!(
        "push: SLIP bounding, a {:.1} s push on the trunk, watched {WATCH_S} s for a fall; largest impulse survived, N s (steps of {}, up to {})",
        PUSH_DURATION_S, args.step, args.max
    );
    println!("{:<8} {:>6} {:>9} {:>9} {:>9} {:>9}", "engine", "m/s", "forward", "backward", "left", "right");
    for chunk in rows.chunks(Direction::ALL.len()) {
        let cell = |r: &serde_json::Value| match r["largest_survived_ns"].as_f64() {
            Some(j) if j >= args.max => format!(">={j:.0}"),
            Some(j) => format!("{j:.0}"),
            None => "fell".to_string(),
        };
        println!(
            "{:<8} {:>6.1} {:>9} {:>9} {:>9} {:>9}",
            chunk[0]["engine"].as_str().unwrap_or(""),
            chunk[0]["speed_mps"].as_f64().unwrap_or(0.0),
            cell(&chunk[0]),
            cell(&chunk[1]),
            cell(&chunk[2]),
            cell(&chunk[3])
        );
    }
    let out = json!({"push_duration_s": PUSH_DURATION_S, "watch_s": WATCH_S, "step_ns": args.step, "max_ns": args.max, "results": rows});
    if let Some(f) = &args.json {
        std::fs::write(f, serde_json::to_string_pretty(&out)? + "\n")
            .with_context(|| format!("cannot write {}", f.display()))?;
    }
    Ok(())
}
