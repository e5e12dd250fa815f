//! `bound experiment robustness`: the suite of bound_stack::robustness, its table and grid.

use crate::experiment_cmd::{conditions_config, Conditions, EngineChoice};
use anyhow::{bail, Context, Result};
use bound_stack::robustness::{self, CellResult, Summary};
use clap::Args;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

#[derive(Args, Debug, Clone)]
pub struct RobustnessArgs {
    /// Physics engine: bullet, mujoco, or both (one column each).
    #[arg(long, value_enum, default_value_t = EngineChoice::Both)]
    engine: EngineChoice,
    /// Conditions under every cell: "ours" (config/bound.toml), "paper" or "a1" (as for
    /// `experiment paper`).
    #[arg(long, value_enum, default_value_t = Conditions::Ours)]
    conditions: Conditions,
    /// Settings over the conditions.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Run each cell this many times: draw K starts to bound K ticks later and lays other tiles.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    draws: u32,
    /// Only these groups (command, turn, rough, steps, slope, payload, friction, motor, a1, push).
    #[arg(long, value_delimiter = ',', value_name = "GROUP")]
    groups: Vec<String>,
    /// Only cells whose name contains this text (e.g. "3 m/s").
    #[arg(long, value_name = "TEXT")]
    only: Option<String>,
    /// Runs at once (default: every core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    jobs: Option<u32>,
    /// Output folder (default runs/robustness-<time>): summary.json, summary.md, grid.png.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Also write summary.json here.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

fn conditions_name(c: Conditions) -> &'static str {
    match c {
        Conditions::Paper => "paper",
        Conditions::A1 => "a1",
        Conditions::Ours => "ours",
    }
}

pub fn run(args: RobustnessArgs) -> Result<()> {
    let base = conditions_config(args.conditions, args.config.as_deref())?;
    let engines = args.engine.engines();
    let planner = bound_planner::PlannerConfig::from_config(&base)?;
    let known: Vec<&str> = robustness::cells(0, &planner).iter().map(|c| c.group).collect();
    if let Some(g) = args.groups.iter().find(|g| !known.contains(&g.as_str())) {
        bail!("--groups: '{g}' is not a group of the suite; the groups are {}", dedup(&known).join(", "));
    }
    let chosen = |c: &robustness::Cell| {
        (args.groups.is_empty() || args.groups.iter().any(|g| g == c.group))
            && args.only.as_ref().is_none_or(|t| c.name.contains(t.as_str()))
    };
    let cells: Vec<(robustness::Cell, u32)> = (0..args.draws)
        .flat_map(|d| robustness::cells(d, &planner).into_iter().filter(chosen).map(move |c| (c, d)))
        .collect();
    if cells.is_empty() {
        bail!("no cell matches --groups and --only");
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/robustness-{}", bound_bus::now_utime() / 1_000_000)));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let workers = args.jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
    let total = cells.len() * engines.len();
    eprintln!(
        "experiment robustness: {total} runs ({} cells x {} engines), {} conditions, {workers} at once; into {}",
        cells.len(),
        engines.len(),
        conditions_name(args.conditions),
        dir.display()
    );
    let pb = indicatif::ProgressBar::new(total as u64);
    pb.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {eta} {msg}").expect("valid template"));
    let done = |r: &CellResult| {
        pb.inc(1);
        pb.set_message(format!("{} ({}): {}", r.name, r.engine, if r.passed { "pass" } else { "fail" }));
    };
    let results = robustness::run_all(&cells, &engines, &base, workers, &done)?;
    pb.finish_and_clear();
    let summary = Summary::new(conditions_name(args.conditions), &engines, args.draws, results);
    let json = serde_json::to_string_pretty(&summary)? + "\n";
    std::fs::write(dir.join("summary.json"), &json)?;
    if let Some(j) = &args.json {
        std::fs::write(j, &json).with_context(|| format!("cannot write {}", j.display()))?;
    }
    let md = summary.markdown();
    std::fs::write(dir.join("summary.md"), &md)?;
    draw_grid(&dir.join("grid.png"), &summary)?;
    print!("{md}");
    eprintln!(
        "experiment robustness: {} of {} pass; table, grid and summary.json in {}",
        summary.passed,
        summary.total,
        dir.display()
    );
    Ok(())
}

fn dedup<'a>(names: &[&'a str]) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for n in names {
        if !out.contains(n) {
            out.push(n);
        }
    }
    out
}

/// Pixel sizes of the grid figure.
const ROW_PX: u32 = 18;
const NAME_PX: u32 = 330;
const COLUMN_PX: u32 = 90;

/// One row per cell and draw, one column per engine: green passed, orange held up but off
/// the speed, red fell.
fn draw_grid(path: &Path, s: &Summary) -> Result<()> {
    let rows = s.rows();
    crate::report_cmd::register_font()?;
    let (w, h) = (NAME_PX + COLUMN_PX * s.engines.len() as u32 + 10, ROW_PX * (rows.len() as u32 + 2));
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let font = ("sans-serif", 13).into_font();
    for (k, e) in s.engines.iter().enumerate() {
        let x = (NAME_PX + COLUMN_PX * k as u32) as i32;
        root.draw(&Text::new(e.clone(), (x + 8, 2), font.clone()))?;
    }
    for (r, (name, draw)) in rows.iter().enumerate() {
        let y = (ROW_PX * (r as u32 + 1)) as i32;
        let label = if s.draws > 1 { format!("{name} (draw {draw})") } else { name.to_string() };
        root.draw(&Text::new(label, (4, y + 2), font.clone()))?;
        for (k, e) in s.engines.iter().enumerate() {
            let Some(c) = s.cells.iter().find(|c| &c.name == name && c.draw == *draw && &c.engine == e) else {
                continue;
            };
            let color = match (c.passed, c.fell) {
                (true, _) => RGBColor(60, 170, 80),
                (false, false) => RGBColor(240, 160, 40),
                (false, true) => RGBColor(210, 50, 50),
            };
            let x = (NAME_PX + COLUMN_PX * k as u32) as i32;
            root.draw(&Rectangle::new(
                [(x + 2, y + 1), (x + COLUMN_PX as i32 - 2, y + ROW_PX as i32 - 1)],
                color.filled(),
            ))?;
        }
    }
    root.present().with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
