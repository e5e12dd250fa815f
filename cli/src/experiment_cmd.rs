//! `bound experiment paper`: the paper's experiment (Section III). For each
//! template (CoM driving, LIP, SLIP) one deterministic in-process run in the
//! sim: stand, then the command ramps from 0 to `--top` m/s at `--ramp`
//! m/s², then holds; a run ends at a fall or at the end. The runs are
//! independent and use every core. From each run's log: the top tracked
//! speed, the fall, pitch, hip tracking, peak vertical GRF per leg pair,
//! and the mechanical cost of transport; `summary.json`, `summary.md` and
//! figures like the paper's Figs 3-5 in the output folder.

use crate::report_cmd::{self, Line};
use crate::run_cmd::{self, Metrics, Scenario};
use anyhow::{Context, Result};
use bound_stack::evaluation::*;
use clap::{Args, Subcommand};
use plotters::style::{RGBColor, BLUE, GREEN, MAGENTA, RED};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

const TEMPLATES: [&str; 3] = ["com", "lip", "slip"];

/// A plotted line: (x, y) points.
type Curve = Vec<(f64, f64)>;

/// The paper's figures (Section III, Gazebo): top tracked speed, m/s; pitch oscillation, rad.
const PAPER: [(&str, &str, &str); 3] = [
    ("com", "0.3", "zig-zag, ~0.1 mean deviation"),
    ("lip", "3.0 (then falls)", "~0.15"),
    ("slip", "~3.6 (approaching 4)", "up to 0.3, mean -0.16"),
];

#[derive(Subcommand, Debug)]
pub enum ExperimentCommand {
    /// CoM driving vs LIP vs SLIP from 0 to 4 m/s (the paper's Section III).
    Paper(PaperArgs),
    /// The largest push survived while bounding, forward, backward and sideways, in each engine.
    Push(crate::push_cmd::PushArgs),
    /// Short runs off the tuned path: command steps, turns, terrain, payloads, friction,
    /// motors unlike the planned one, the A1's conditions, pushes; a pass/fail grid.
    Robustness(crate::robustness_cmd::RobustnessArgs),
}

#[derive(Args, Debug, Clone)]
pub struct PaperArgs {
    /// Also write summary.json here.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Output folder (default runs/paper-<time>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Speed the command ramps to, m/s.
    #[arg(long, default_value_t = 4.0, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    top: f64,
    /// Time ramp of the command, m/s²; without it the authors' ramp (control.md: +0.01 m/s after
    /// each of the first 20 flights, +0.008 to the 100th, then +0.006).
    #[arg(long, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    ramp: Option<f64>,
    /// With the authors' ramp: bounding time, s (about 80 s reach 4 m/s when every stride has its flights).
    #[arg(long, default_value_t = 90.0, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    bound_s: f64,
    /// Standing before the ramp, s.
    #[arg(long, default_value_t = 2.0, value_parser = crate::arg_checks::non_negative, allow_negative_numbers = true)]
    stand: f64,
    /// Holding the top command after the ramp, s.
    #[arg(long, default_value_t = 3.0, value_parser = crate::arg_checks::non_negative, allow_negative_numbers = true)]
    hold: f64,
    /// Conditions: "paper" lays config/experiment/paper.toml over config/bound.toml (the
    /// authors' Gazebo actuator, foot friction 0.6, legs colliding, and CoM driving with the
    /// authors' settings for it: +-0.2 m/s velocity clamp, late gains, trunk at 0.318 m, no
    /// compensation or ramp-in); "a1" lays config/experiment/a1.toml (a real A1 as far as
    /// sourced: the linear motor curve, rotor inertia, joint friction, one cycle of latency,
    /// sensor noise, legs colliding); "ours" runs config/bound.toml as it is.
    #[arg(long, value_enum, default_value_t = Conditions::Paper)]
    conditions: Conditions,
    /// Physics engine: bullet, mujoco, or both (side by side: one folder each, and a summary
    /// of the two).
    #[arg(long, value_enum, default_value_t = EngineChoice::Bullet)]
    engine: EngineChoice,
    /// Settings over the conditions.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Run the experiment this many times, each draw starting to bound one tick later than
    /// the one before, and write how far the figures spread (spread.json, spread.md; each
    /// draw in draw-K/). A bound is chaotic: compare settings by their spreads.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    draws: u32,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Conditions {
    Paper,
    A1,
    Ours,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum EngineChoice {
    Bullet,
    Mujoco,
    Both,
}

impl EngineChoice {
    pub(crate) fn engines(self) -> Vec<bound_sim::Engine> {
        match self {
            EngineChoice::Bullet => vec![bound_sim::Engine::Bullet],
            EngineChoice::Mujoco => vec![bound_sim::Engine::Mujoco],
            EngineChoice::Both => bound_sim::Engine::ALL.to_vec(),
        }
    }
}

/// A real A1 as far as sourced (the file beside config/bound.toml).
const A1_CONDITIONS: &str = bound_stack::robustness::A1_CONDITIONS;

/// The authors' conditions (one source: the file beside config/bound.toml).
const PAPER_CONDITIONS: &str = include_str!("../../config/experiment/paper.toml");

/// config/bound.toml, then the conditions, then the user's file.
fn experiment_config(args: &PaperArgs) -> Result<bound_config::Config> {
    conditions_config(args.conditions, args.config.as_deref())
}

/// config/bound.toml, then `conditions`, then the user's file `config`.
pub(crate) fn conditions_config(conditions: Conditions, config: Option<&Path>) -> Result<bound_config::Config> {
    let mut cfg = bound_config::Config::defaults();
    match conditions {
        Conditions::Paper => cfg = cfg.overlaid(PAPER_CONDITIONS, "config/experiment/paper.toml")?,
        Conditions::A1 => cfg = cfg.overlaid(A1_CONDITIONS, "config/experiment/a1.toml")?,
        Conditions::Ours => {}
    }
    if let Some(p) = config {
        let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        cfg = cfg.overlaid(&text, &p.display().to_string())?;
    }
    Ok(cfg)
}

pub fn run(command: ExperimentCommand) -> Result<()> {
    match command {
        ExperimentCommand::Paper(args) => paper(args),
        ExperimentCommand::Push(args) => crate::push_cmd::run(args),
        ExperimentCommand::Robustness(args) => crate::robustness_cmd::run(args),
    }
}

/// One template's run: its metrics while running and its log.
struct TemplateRun {
    name: &'static str,
    log: PathBuf,
    fell_at: Option<f64>,
    /// Steps on which the legs touched each other.
    leg_contact_steps: u64,
}

fn run_template(
    name: &'static str,
    args: &PaperArgs,
    cfg: &bound_config::Config,
    dir: &Path,
    pb: indicatif::ProgressBar,
) -> Result<TemplateRun> {
    let dt = bound_sim::SimConfig::from_config(cfg)?.dt_s;
    let flights = args.ramp.is_none().then(run_cmd::FlightRamp::default);
    let ramp = args.ramp.unwrap_or(0.0);
    let sc = Scenario {
        template: run_cmd::template_id(name)?,
        speed: args.top,
        ramp,
        stand_s: args.stand,
        dt,
        flights,
        ..Default::default()
    };
    let total_s = args.stand + args.ramp.map_or(args.bound_s, |r| args.top / r + args.hold);
    let steps = (total_s / dt).round() as u64;
    let mut m = Metrics::from(total_s);
    let log = dir.join(format!("{name}.lcm"));
    pb.set_length(steps);
    pb.set_prefix(name);
    let (stats, _) = run_cmd::in_process(Some(&log), cfg, &sc, steps, &mut m, &pb, None)?;
    Ok(TemplateRun { name, log, fell_at: m.fell_at, leg_contact_steps: stats.self_contact_steps })
}

fn paper(args: PaperArgs) -> Result<()> {
    let base = experiment_config(&args)?;
    crate::arg_checks::speed_command(&base, "--top", args.top)?;
    let dir =
        args.out.clone().unwrap_or_else(|| PathBuf::from(format!("runs/paper-{}", bound_bus::now_utime() / 1_000_000)));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let summary = if args.draws > 1 { paper_draws(&args, &base, &dir)? } else { paper_engines(&args, &base, &dir)? };
    if let Some(j) = &args.json {
        std::fs::write(j, serde_json::to_string_pretty(&summary)? + "\n")
            .with_context(|| format!("cannot write {}", j.display()))?;
    }
    eprintln!("experiment paper: figures and logs in {}", dir.display());
    Ok(())
}

/// The experiment in each engine asked for, into `dir` (one folder per engine when there
/// are two, and a summary of both); its summary.
fn paper_engines(args: &PaperArgs, base: &bound_config::Config, dir: &Path) -> Result<Value> {
    let engines = args.engine.engines();
    let mut summaries = Vec::new();
    for &engine in &engines {
        let cfg = crate::with_engine(base.clone(), Some(engine))?;
        let edir = if engines.len() > 1 { dir.join(engine.name()) } else { dir.to_path_buf() };
        std::fs::create_dir_all(&edir).with_context(|| format!("cannot create {}", edir.display()))?;
        eprintln!("experiment paper: com, lip, slip in {engine}; {}; in {}", command_text(args), edir.display());
        summaries.push((engine, paper_in(args, &cfg, &edir)?));
    }
    if summaries.len() == 1 {
        return Ok(summaries.pop().expect("one engine").1);
    }
    let both = json!({ "engines": summaries.iter().map(|(e, s)| (e.name().to_string(), s.clone())).collect::<serde_json::Map<_, _>>() });
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&both)? + "\n")?;
    let md = engines_md(&both);
    std::fs::write(dir.join("summary.md"), &md)?;
    print!("{md}");
    Ok(both)
}

/// `--draws N`: the experiment N times into `dir`/draw-K, draw K bounding K ticks later than
/// asked; the spread of the figures over the draws (written to spread.json and spread.md).
fn paper_draws(args: &PaperArgs, base: &bound_config::Config, dir: &Path) -> Result<Value> {
    let tick_s = bound_sim::SimConfig::from_config(base)?.dt_s;
    let mut summaries = Vec::new();
    for k in 0..args.draws {
        let draw = PaperArgs { stand: args.stand + f64::from(k) * tick_s, ..args.clone() };
        let ddir = dir.join(format!("draw-{k}"));
        std::fs::create_dir_all(&ddir).with_context(|| format!("cannot create {}", ddir.display()))?;
        eprintln!("experiment paper: draw {} of {}, bounding from {:.3} s", k + 1, args.draws, draw.stand);
        summaries.push(paper_engines(&draw, base, &ddir)?);
    }
    let spread = spread_json(&summaries, tick_s)?;
    std::fs::write(dir.join("spread.json"), serde_json::to_string_pretty(&spread)? + "\n")?;
    let md = spread_md(&spread);
    std::fs::write(dir.join("spread.md"), &md)?;
    print!("{md}");
    Ok(spread)
}

/// Each engine's summary in a summary of one engine or of both, by engine name.
fn engine_summaries(summary: &Value) -> Vec<(String, &Value)> {
    match summary.get("engines").and_then(Value::as_object) {
        Some(engines) => engines.iter().map(|(e, s)| (e.clone(), s)).collect(),
        None => vec![(summary["settings"]["engine"].as_str().unwrap_or("bullet").to_string(), summary)],
    }
}

fn spread_json(summaries: &[Value], tick_s: f64) -> Result<Value> {
    let per_draw: Vec<Vec<(String, &Value)>> = summaries.iter().map(engine_summaries).collect();
    let mut engines = serde_json::Map::new();
    for (i, (engine, _)) in per_draw[0].iter().enumerate() {
        let draws = per_draw
            .iter()
            .map(|d| d[i].1["templates"].as_object().context("a summary without templates"))
            .collect::<Result<Vec<_>>>()?;
        engines.insert(engine.clone(), Value::Object(bound_stack::spread::of_templates(&draws)));
    }
    Ok(json!({
        "draws": summaries.len(),
        "later_start_per_draw_s": tick_s,
        "command": per_draw[0][0].1["settings"]["command"],
        "engines": engines,
    }))
}

/// The headline figures of `spread.md`: key, column, scale for display.
const SPREAD_COLUMNS: [(&str, &str, f64); 7] = [
    ("top_speed_mps", "tracked m/s", 1.0),
    ("fell_at_s", "fell at s", 1.0),
    ("joint_speed_p999_radps", "p99.9 rad/s", 1.0),
    ("joint_speed_over_limit_share", "over the limit %", 100.0),
    ("hip_rmse_front_m", "hips front cm", 100.0),
    ("hip_rmse_rear_m", "hips rear cm", 100.0),
    ("cot", "CoT", 1.0),
];

fn spread_md(spread: &Value) -> String {
    let n = spread["draws"].as_u64().unwrap_or(0);
    let mut md = format!(
        "# Spread over {n} draws (each bounding one tick later; min / median / max)\n\n| engine | template | {} |\n|{}\n",
        SPREAD_COLUMNS.map(|c| c.1).join(" | "),
        "---|".repeat(SPREAD_COLUMNS.len() + 2)
    );
    for (engine, templates) in spread["engines"].as_object().into_iter().flatten() {
        for (template, fields) in templates.as_object().into_iter().flatten() {
            let cells = SPREAD_COLUMNS.map(|(key, _, scale)| spread_cell(&fields[key], key == "fell_at_s", n, scale));
            md += &format!("| {engine} | {template} | {} |\n", cells.join(" | "));
        }
    }
    md
}

/// "4.05 / 4.06 / 4.07"; for a fall, how many of the draws fell and when.
fn spread_cell(s: &Value, fall: bool, draws: u64, scale: f64) -> String {
    let at = |k: &str| s[k].as_f64().map(|v| v * scale);
    let range = match (at("min"), at("median"), at("max")) {
        (Some(a), Some(m), Some(b)) => format!("{a:.2} / {m:.2} / {b:.2}"),
        _ => "-".into(),
    };
    match (fall, s["count"].as_u64()) {
        (true, Some(0)) => format!("none of {draws}"),
        (true, Some(c)) => format!("{c} of {draws}: {range}"),
        _ => range,
    }
}

/// The three templates in the engine of `cfg`: runs, summary (returned, and written with
/// the figures into `dir`).
fn paper_in(args: &PaperArgs, cfg: &bound_config::Config, dir: &Path) -> Result<Value> {
    let bars = indicatif::MultiProgress::new();
    let style =
        indicatif::ProgressStyle::with_template("{prefix:>5} {bar:40} {percent}% {msg}").expect("valid template");
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).min(TEMPLATES.len());
    let queue = std::sync::Mutex::new(TEMPLATES.to_vec());
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let Some(name) = queue.lock().expect("queue").pop() else { break };
                let pb = bars.add(indicatif::ProgressBar::new(1).with_style(style.clone()));
                let r = run_template(name, args, cfg, dir, pb);
                results.lock().expect("results").push((name, r));
            });
        }
    });
    let mut runs = Vec::new();
    for (name, r) in results.into_inner().expect("results") {
        runs.push(r.with_context(|| format!("the {name} run failed"))?);
    }
    runs.sort_by_key(|r| TEMPLATES.iter().position(|t| *t == r.name));
    let planner_cfg = bound_planner::PlannerConfig::from_config(cfg)?;
    let settings = FigureSettings::from_config(cfg)?;
    let analysed: Vec<(TemplateRun, Series, Figures)> = runs
        .into_iter()
        .map(|r| {
            let s = report_cmd::read_series(&r.log)?;
            let f = figures(&s, r.fell_at, args.stand, &settings);
            Ok((r, s, f))
        })
        .collect::<Result<_>>()?;
    // The highest (stride-averaged) speed every template reached, tracked or not.
    let common = analysed.iter().map(|(_, _, f)| f.reached_mps).fold(f64::INFINITY, f64::min);
    let summary = summary_json(args, cfg, &analysed, common);
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary)? + "\n")?;
    let md = summary_md(&summary);
    std::fs::write(dir.join("summary.md"), &md)?;
    draw(dir, &analysed)?;
    draw_joint_speeds(dir, &analysed, &planner_cfg)?;
    draw_joint_speed_causes(dir, &analysed)?;
    draw_torque_speed(dir, &analysed, settings.actuator)?;
    print!("{md}");
    Ok(summary)
}

/// The engines side by side: one row per template and engine, then each engine's summary.
fn engines_md(both: &Value) -> String {
    let mut md = String::from("# The paper's experiment in two engines\n\n");
    md += "| template | engine | top tracked m/s (command) | highest m/s | fell at s | pitch amplitude rad | fastest joint rad/s | joint speed p99.9 rad/s | which, and p99.9 swing / stance | leg contact steps | CoT |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    let engines = both["engines"].as_object().cloned().unwrap_or_default();
    for (name, _, _) in PAPER {
        for (engine, s) in &engines {
            let t = &s["templates"][name];
            if t.is_null() {
                continue;
            }
            let tracked = match t["top_speed_mps"].as_f64() {
                Some(v) if v > 0.0 => format!("{} ({})", fmt(&t["top_speed_mps"], 2), fmt(&t["top_command_mps"], 2)),
                _ => "none".to_string(),
            };
            md += &format!(
                "| {name} | {engine} | {tracked} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                fmt(&t["reached_mps"], 2),
                fmt(&t["fell_at_s"], 1),
                fmt(&t["pitch_amp_rad"], 3),
                fmt(&t["max_joint_speed_radps"], 1),
                fmt(&t["joint_speed_p999_radps"], 1),
                fastest_joint_note(t),
                t["leg_contact_steps"],
                fmt(&t["cot"], 2),
            );
        }
    }
    for (engine, s) in &engines {
        md += &format!(
            "\n## {engine}\n\n{}",
            summary_md(s).replacen("# The paper's experiment: CoM driving vs LIP vs SLIP\n\n", "", 1)
        );
    }
    md
}

fn summary_json(
    args: &PaperArgs,
    cfg: &bound_config::Config,
    runs: &[(TemplateRun, Series, Figures)],
    common: f64,
) -> Value {
    let planner = bound_planner::PlannerConfig::from_config(cfg).ok();
    let mut templates = serde_json::Map::new();
    let mut at_common = serde_json::Map::new();
    let mut at_common_smoothed = serde_json::Map::new();
    for (r, s, f) in runs {
        templates.insert(r.name.into(), {
            let mut t = bound_stack::figures_json(f);
            t["leg_contact_steps"] = json!(r.leg_contact_steps);
            t
        });
        let peaks = window_at_speed(s, f, common).map(|w| peak_in(s, w));
        at_common.insert(r.name.into(), json!(peaks.map(|p| p.0)));
        at_common_smoothed.insert(r.name.into(), json!(peaks.map(|p| p.1)));
    }
    // The same comparison at whole speeds below the common one: the ordering may change with speed.
    let mut by_speed = serde_json::Map::new();
    let mut dv_by_speed = serde_json::Map::new();
    for v in (1..).map(f64::from).take_while(|v| *v < common) {
        let mut row = serde_json::Map::new();
        let mut dv_row = serde_json::Map::new();
        for (r, s, f) in runs {
            let w = window_at_speed(s, f, v);
            row.insert(r.name.into(), json!(w.map(|w| peak_in(s, w).1)));
            let dv = w.map(|w| stance_dv(s, w));
            dv_row.insert(r.name.into(), json!(dv.map(|d| json!({"front": d[0], "rear": d[1]}))));
        }
        by_speed.insert(format!("{v:.1}"), Value::Object(row));
        dv_by_speed.insert(format!("{v:.1}"), Value::Object(dv_row));
    }
    let sim = bound_sim::SimConfig::from_config(cfg).ok();
    let wbc = bound_wbc::WbcConfig::from_config(cfg).ok();
    json!({
        "templates": templates,
        "common_speed_mps": common,
        "peak_fz_at_common_speed_n": at_common,
        "peak_fz_at_common_speed_10ms_n": at_common_smoothed,
        "peak_fz_10ms_n_by_speed": by_speed,
        "stance_dv_mps_by_speed": dv_by_speed,
        "settings": {
            "conditions": format!("{:?}", args.conditions).to_lowercase(),
            "engine": sim.as_ref().map(|c| c.engine.name()),
            "actuator": sim.as_ref().map(|c| c.actuator.name()),
            "command": command_text(args),
            "gait_motor": planner.as_ref().and_then(|p| p.gait_motor_model).map(|m| m.name()),
            "gait_falling_torque": planner.as_ref().and_then(|p| p.gait_motor_model).map(bound_planner::config::torque_falls_with_speed),
            "lip_variant": planner.as_ref().map(|p| format!("{:?}", p.lip_variant).to_lowercase()),
            "pitch_reference": planner.as_ref().map(|p| format!("{:?}", p.pitch_reference).to_lowercase()),
            "com_velocity_clamp_mps": planner.as_ref().map(|p| p.com_velocity_clamp_mps),
            "com_stance_gains": planner.as_ref().map(|p| format!("{:?}", p.com_stance_gains).to_lowercase()),
            "com_hip_height_m": planner.as_ref().map(|p| p.com_hip_height_m),
            "com_compensation": wbc.as_ref().map(|w| w.com_compensation),
            "com_force_ramp": wbc.as_ref().map(|w| w.com_force_ramp),
            "tracking": format!("stride-averaged speed within {}% of the command for {} s", TRACKING_TOLERANCE * 100.0, TRACKED_FOR_S),
        },
    })
}

fn command_text(args: &PaperArgs) -> String {
    match args.ramp {
        Some(r) => format!("stand {} s, then 0 -> {} m/s at {r} m/s^2, hold {} s", args.stand, args.top, args.hold),
        None => format!(
            "stand {} s, then the authors' ramp to {} m/s (+0.01 m/s per flight for 20 flights, +0.008 to 100, then +0.006) for {} s",
            args.stand, args.top, args.bound_s
        ),
    }
}

/// "RR_thigh in swing at 71.2 s; 27.1 / 18.0; over the limit 0.9 % (79 % at touchdowns)":
/// which joint was fastest, the p99.9 by phase, and how often and where the limit was passed.
fn fastest_joint_note(t: &serde_json::Value) -> String {
    let j = &t["fastest_joint"];
    let which = match j["joint"].as_str() {
        Some(name) => format!("{name} in {} at {} s", j["leg_in"].as_str().unwrap_or("?"), fmt(&j["t_s"], 1)),
        None => "-".to_string(),
    };
    let pct = |v: &Value| v.as_f64().map_or("-".into(), |x| format!("{:.1} %", 100.0 * x));
    let over = match t["joint_speed_over_limit_at_touchdown_share"].as_f64() {
        Some(_) => format!(
            "; over the limit {} ({} at touchdowns{})",
            pct(&t["joint_speed_over_limit_share"]),
            pct(&t["joint_speed_over_limit_at_touchdown_share"]),
            causes_note(&t["joint_speed_over_limit_causes_radps"]).map_or(String::new(), |c| format!("; {c}"))
        ),
        None => String::new(),
    };
    format!(
        "{which}; {} / {}{over}",
        fmt(&t["joint_speed_p999_swing_radps"], 1),
        fmt(&t["joint_speed_p999_stance_radps"], 1)
    )
}

/// "forward 17.6 + rotation 2.9 + vertical 1.2 + foot -1.9 + lateral 0.0 = 19.8 of 20.9
/// rad/s": what turned the joints past the limit, largest cause first, against the measured.
pub fn causes_note(c: &Value) -> Option<String> {
    let mut causes: Vec<(&str, f64)> =
        bound_model::JointRateCauses::NAMES.iter().filter_map(|&k| c[k].as_f64().map(|x| (k, x))).collect();
    causes.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    let terms: Vec<String> = causes.iter().map(|(k, x)| format!("{k} {x:.1}")).collect();
    Some(format!("{} = {} of {} rad/s", terms.join(" + "), fmt(&c["sum"], 1), fmt(c.get("measured")?, 1)))
        .filter(|_| !causes.is_empty())
}

fn fmt(v: &Value, digits: usize) -> String {
    v.as_f64().map_or("-".into(), |x| format!("{x:.digits$}"))
}

fn on_off(v: &Value) -> &'static str {
    if v.as_bool() == Some(true) {
        "on"
    } else {
        "off"
    }
}

fn fmt_signed(v: &Value) -> String {
    v.as_f64().map_or("-".into(), |x| format!("{x:+.2}"))
}

fn summary_md(s: &Value) -> String {
    let mut md = String::from("# The paper's experiment: CoM driving vs LIP vs SLIP\n\n");
    let set = &s["settings"];
    md += &format!(
        "Conditions: {} (engine {}, actuator {}, gait for the {} motor{}, pitch reference {}, LIP variant {}; CoM driving: velocity clamp {} m/s, {} gains, hip height {} m, compensation {}, ramp-in {}). {}. Tracking: {}.\n\n",
        set["conditions"].as_str().unwrap_or("?"),
        set["engine"].as_str().unwrap_or("?"),
        set["actuator"].as_str().unwrap_or("?"),
        set["gait_motor"].as_str().unwrap_or("?"),
        if set["gait_falling_torque"].as_bool() == Some(true) { " ([planner.falling_torque])" } else { "" },
        set["pitch_reference"].as_str().unwrap_or("?"),
        set["lip_variant"].as_str().unwrap_or("?"),
        fmt(&set["com_velocity_clamp_mps"][0], 1),
        set["com_stance_gains"].as_str().unwrap_or("?"),
        fmt(&set["com_hip_height_m"], 3),
        on_off(&set["com_compensation"]),
        on_off(&set["com_force_ramp"]),
        set["command"].as_str().unwrap_or(""),
        set["tracking"].as_str().unwrap_or("")
    );
    md += "| template | top tracked speed m/s (command) | paper (Gazebo) | highest speed m/s | fell at s | pitch amplitude rad | pitch mean rad | paper pitch | peak Fz front / rear N (10 ms mean) | fastest joint rad/s (p99.9) | which, and p99.9 swing / stance | leg contact steps | CoT |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (name, paper_speed, paper_pitch) in PAPER {
        let t = &s["templates"][name];
        if t.is_null() {
            continue;
        }
        md += &format!(
            "| {name} | {} ({}) | {paper_speed} | {} | {} | {} | {} | {paper_pitch} | {} / {} ({} / {}) | {} ({}) | {} | {} | {} |\n",
            fmt(&t["top_speed_mps"], 2),
            fmt(&t["top_command_mps"], 2),
            fmt(&t["reached_mps"], 2),
            fmt(&t["fell_at_s"], 1),
            fmt(&t["pitch_amp_rad"], 3),
            fmt(&t["pitch_mean_rad"], 3),
            fmt(&t["peak_fz_front_n"], 0),
            fmt(&t["peak_fz_rear_n"], 0),
            fmt(&t["peak_fz_front_10ms_n"], 0),
            fmt(&t["peak_fz_rear_10ms_n"], 0),
            fmt(&t["max_joint_speed_radps"], 1),
            fmt(&t["joint_speed_p999_radps"], 1),
            fastest_joint_note(t),
            t["leg_contact_steps"],
            fmt(&t["cot"], 2),
        );
    }
    md += "\n| template | hip RMSE front / rear cm | GRF against the template's m (g + z̈) front / rear: RMSE N, mean ratio | touchdown foot speed front / rear m/s | load per stride front / rear ms | landings per foot and stride front / rear |\n|---|---|---|---|---|---|\n";
    for (name, _, _) in PAPER {
        let t = &s["templates"][name];
        if t.is_null() {
            continue;
        }
        let cm = |v: &Value| v.as_f64().map_or("-".into(), |x| format!("{:.1}", 100.0 * x));
        let ms = |v: &Value| v.as_f64().map_or("-".into(), |x| format!("{:.0}", 1000.0 * x));
        md += &format!(
            "| {name} | {} / {} | {} / {} N, {} / {} | {} / {} | {} / {} | {} / {} |\n",
            cm(&t["hip_rmse_front_m"]),
            cm(&t["hip_rmse_rear_m"]),
            fmt(&t["grf_template_rmse_front_n"], 0),
            fmt(&t["grf_template_rmse_rear_n"], 0),
            fmt(&t["grf_over_template_front"], 2),
            fmt(&t["grf_over_template_rear"], 2),
            fmt(&t["touchdown_foot_speed_front_mps"], 2),
            fmt(&t["touchdown_foot_speed_rear_mps"], 2),
            ms(&t["stance_loaded_front_s"]),
            ms(&t["stance_loaded_rear_s"]),
            fmt(&t["touchdowns_per_stride_front"], 1),
            fmt(&t["touchdowns_per_stride_rear"], 1),
        );
    }
    md += &format!(
        "\nPeak vertical GRF of a leg pair at {} m/s, the highest speed all three reached: com {} N, lip {} N, slip {} N; over a 10 ms mean: com {} N, lip {} N, slip {} N (the paper: largest for CoM driving, lowest for SLIP).\n",
        fmt(&s["common_speed_mps"], 2),
        fmt(&s["peak_fz_at_common_speed_n"]["com"], 0),
        fmt(&s["peak_fz_at_common_speed_n"]["lip"], 0),
        fmt(&s["peak_fz_at_common_speed_n"]["slip"], 0),
        fmt(&s["peak_fz_at_common_speed_10ms_n"]["com"], 0),
        fmt(&s["peak_fz_at_common_speed_10ms_n"]["lip"], 0),
        fmt(&s["peak_fz_at_common_speed_10ms_n"]["slip"], 0),
    );
    if let Some(rows) = s["peak_fz_10ms_n_by_speed"].as_object().filter(|r| !r.is_empty()) {
        md += "\n| speed m/s | peak Fz (10 ms mean) com N | lip N | slip N |\n|---|---|---|---|\n";
        for (v, row) in rows {
            md += &format!("| {v} | {} | {} | {} |\n", fmt(&row["com"], 0), fmt(&row["lip"], 0), fmt(&row["slip"], 0));
        }
    }
    if let Some(rows) = s["stance_dv_mps_by_speed"].as_object().filter(|r| !r.is_empty()) {
        md += "\nForward speed gained over a front / rear stance (mean over the second around the speed, m/s; the paper's CoM driving speeds up in front stance and slows down in rear stance):\n\n| speed m/s | com | lip | slip |\n|---|---|---|---|\n";
        let cell = |d: &Value| format!("{} / {}", fmt_signed(&d["front"]), fmt_signed(&d["rear"]));
        for (v, row) in rows {
            md += &format!("| {v} | {} | {} | {} |\n", cell(&row["com"]), cell(&row["lip"]), cell(&row["slip"]));
        }
    }
    md
}

const COLORS: [RGBColor; 3] = [RED, BLUE, GREEN];
/// Lighter shades of COLORS for each run's command.
const COMMAND_COLORS: [RGBColor; 3] = [RGBColor(255, 160, 160), RGBColor(150, 170, 255), RGBColor(140, 220, 140)];

fn clip(series: &[(f64, f64)], w: (f64, f64)) -> Vec<(f64, f64)> {
    in_window_pairs(series, w).collect()
}

/// Fig 3: speeds against the command; Fig 4: pitch and hip heights per
/// template at its top speed; Fig 5: the GRF profiles at each top speed.
fn draw(dir: &Path, runs: &[(TemplateRun, Series, Figures)]) -> Result<()> {
    let names: Vec<String> = runs.iter().map(|(r, _, _)| format!("{} (stride mean)", r.name)).collect();
    // Each run has its own command: the authors' ramp counts that run's flights.
    let commands: Vec<String> = runs.iter().map(|(r, _, _)| format!("{} command", r.name)).collect();
    let mut lines: Vec<Line> = Vec::new();
    for (i, (_, s, f)) in runs.iter().enumerate() {
        lines.push((&commands[i], &s.t_cmd, COMMAND_COLORS[i % 3], false));
        lines.push((&names[i], &f.stride_speed, COLORS[i % 3], false));
    }
    report_cmd::panels(
        &dir.join("fig3_speed.png"),
        (960, 480),
        &[("Forward speed against the command", "m/s", &lines)],
    )?;
    for (r, s, f) in runs {
        let w = (f.top_window_s.1 - FIGURE_WINDOW_S, f.top_window_s.1);
        let (pitch, hf, hr, rf, rr) = (
            clip(&s.pitch, w),
            clip(&s.hip_front, w),
            clip(&s.hip_rear, w),
            clip(&s.hip_ref_front, w),
            clip(&s.hip_ref_rear, w),
        );
        let title_p = format!("{}: trunk pitch, mean speed {:.2} m/s", r.name, mean(in_window(&s.speed, w)));
        let title_h = format!("{}: hip height against the reference (stance)", r.name);
        report_cmd::panels(
            &dir.join(format!("fig4_{}.png", r.name)),
            (960, 720),
            &[
                (&title_p, "rad", &[("pitch", &pitch, BLUE, false)]),
                (
                    &title_h,
                    "m",
                    &[
                        ("front hips", &hf, BLUE, false),
                        ("rear hips", &hr, GREEN, false),
                        ("front reference", &rf, RED, true),
                        ("rear reference", &rr, MAGENTA, true),
                    ],
                ),
            ],
        )?;
    }
    type Pairs = [Vec<(f64, f64)>; 2];
    let grf: Vec<(String, Pairs, Pairs)> = runs
        .iter()
        .map(|(r, s, f)| {
            let w = (f.top_window_s.1 - FIGURE_WINDOW_S, f.top_window_s.1);
            let v = mean(in_window(&s.speed, w));
            let what = if f.top_speed_mps > 0.0 { "at its top tracked speed" } else { "at the end (nothing tracked)" };
            let templates = [clip(&f.grf_template_n[0], w), clip(&f.grf_template_n[1], w)];
            (format!("{} {what}: mean {v:.2} m/s", r.name), [clip(&s.grf_front, w), clip(&s.grf_rear, w)], templates)
        })
        .collect();
    let grf_lines: Vec<[Line; 4]> = grf
        .iter()
        .map(|(_, [f, r], [tf, tr])| {
            [
                ("front pair", f.as_slice(), BLUE, false),
                ("rear pair", r.as_slice(), GREEN, false),
                ("front template m (g + z''), planned stance", tf.as_slice(), RED, true),
                ("rear template", tr.as_slice(), MAGENTA, true),
            ]
        })
        .collect();
    let grf_panels: Vec<(&str, &str, &[Line])> =
        grf.iter().zip(&grf_lines).map(|((t, _, _), l)| (t.as_str(), "vertical GRF (N)", l.as_slice())).collect();
    report_cmd::panels(&dir.join("fig5_grf.png"), (960, 900), &grf_panels)
}

/// `fig7_torque_speed.png`: per template, each joint sample that drove in the top speed's
/// window, |τ| against |dq|, beside the motor's driving limit in these conditions
/// (`[sim] actuator`, bound_sim::actuator).
fn draw_torque_speed(
    dir: &Path,
    runs: &[(TemplateRun, Series, Figures)],
    model: bound_sim::actuator::ActuatorModel,
) -> Result<()> {
    let robot = bound_model::Robot::a1();
    let joint = &robot.joints[robot.leg(bound_model::Leg::FR).joints[2]];
    let (effort, velocity) = (joint.effort_nm, joint.velocity_radps);
    let curve: Vec<(f64, f64)> = (0..=60)
        .map(|i| {
            let dq = i as f64 * velocity * 1.5 / 60.0;
            (dq, bound_sim::actuator::driving_limit_nm(model, dq, effort, velocity))
        })
        .collect();
    let rows: Vec<(String, Vec<(f64, f64)>)> = runs
        .iter()
        .map(|(r, s, f)| {
            let (w0, w1) = f.top_window_s;
            let points = s.driving.iter().filter(|p| p.0 >= w0 && p.0 <= w1).map(|p| (f64::from(p.1), f64::from(p.2)));
            let title = format!("{}: driving torque against joint speed, {w0:.0}-{w1:.0} s (its window)", r.name);
            (title, points.collect())
        })
        .collect();
    let label = format!("motor limit ({model:?})");
    let lines: Vec<[Line; 2]> = rows
        .iter()
        .map(|(_, pts)| [("joint samples", pts.as_slice(), BLUE, true), (label.as_str(), curve.as_slice(), RED, false)])
        .collect();
    let panels: Vec<(&str, &str, &[Line])> =
        rows.iter().zip(&lines).map(|((t, _), l)| (t.as_str(), "|torque| (N m)", l.as_slice())).collect();
    report_cmd::panels_against(&dir.join("fig7_torque_speed.png"), (960, 900), "|joint speed| (rad/s)", &panels)
}

/// `fig6_joint_speed.png`: per template, the 99.9th percentile of the fastest joint among
/// the legs in swing and among those in stance, against the stride-averaged speed, beside
/// the joints' velocity limit (URDF), and the slowest an ideal level stance of the gait's
/// stance time can turn them (bound_planner::joint_speed, `bound model stance`).
fn draw_joint_speeds(
    dir: &Path,
    runs: &[(TemplateRun, Series, Figures)],
    planner: &bound_planner::PlannerConfig,
) -> Result<()> {
    let robot = bound_model::Robot::a1();
    let limit = robot.velocity_limit_radps();
    let rows: Vec<(String, [Curve; 4])> = runs
        .iter()
        .map(|(r, s, f)| {
            // The template's own stride: its period may follow the speed (`period_templates`).
            use bound_planner::{gait::Gait, templates::Template};
            let gait =
                Template::from_name(r.name).map_or_else(|| Gait::bounding(planner), |t| Gait::for_template(planner, t));
            let by = |series: &[(f64, f64)]| {
                bound_stack::evaluation::quantile_by_speed(
                    series,
                    &f.stride_speed,
                    0.0,
                    SPEED_BIN_MPS,
                    0.999,
                    MIN_BIN_SAMPLES,
                )
            };
            let (swing, stance) = (by(&s.joint_speed_swing), by(&s.joint_speed_stance));
            let ends = [swing.first(), swing.last()].map(|p| p.map_or(0.0, |p| p.0));
            let ideal: Vec<(f64, f64)> = stance
                .iter()
                .filter_map(|&(v, _)| {
                    let leg = bound_model::Leg::RR;
                    bound_planner::joint_speed::slowest_level_stance(
                        &robot,
                        leg,
                        v,
                        gait.stance_s_at(bound_planner::gait::pair_of(leg.index()), v),
                        planner.body_height_range_m,
                    )
                    .map(|(_, peak)| (v, peak))
                })
                .collect();
            let title = format!("{}: fastest joint, 99.9th percentile per {SPEED_BIN_MPS} m/s of speed", r.name);
            (title, [swing, stance, vec![(ends[0], limit), (ends[1], limit)], ideal])
        })
        .collect();
    let lines: Vec<[Line; 4]> = rows
        .iter()
        .map(|(_, [sw, st, lim, ideal])| {
            [
                ("legs in swing", sw.as_slice(), BLUE, false),
                ("legs in stance", st.as_slice(), GREEN, false),
                ("velocity limit (URDF)", lim.as_slice(), RED, false),
                ("slowest ideal level stance (bound model stance)", ideal.as_slice(), MAGENTA, false),
            ]
        })
        .collect();
    let panels: Vec<(&str, &str, &[Line])> =
        rows.iter().zip(&lines).map(|((t, _), l)| (t.as_str(), "|dq| (rad/s)", l.as_slice())).collect();
    report_cmd::panels_against(
        &dir.join("fig6_joint_speed.png"),
        (960, 900),
        "stride-averaged forward speed (m/s)",
        &panels,
    )
}

/// `fig8_joint_speed_causes.png`: per template, what turns the fastest joint in its fastest
/// moments (each speed bin's top 1 % of samples) against the stride-averaged speed: the
/// trunk's forward, vertical and lateral speed, its turning, and the foot's own motion
/// (bound_model::JointRateCauses, bound_stack::joint_speed_causes), their sum beside the
/// measured speed, and the velocity limit (URDF).
fn draw_joint_speed_causes(dir: &Path, runs: &[(TemplateRun, Series, Figures)]) -> Result<()> {
    let limit = bound_model::Robot::a1().velocity_limit_radps();
    let names = bound_model::JointRateCauses::NAMES;
    // Per template: one line per cause, then the sum, the measured and the limit.
    let rows: Vec<(String, Vec<Curve>)> = runs
        .iter()
        .map(|(r, _, f)| {
            let bins = &f.fast_tail_causes_by_speed;
            let line = |y: &dyn Fn(&bound_stack::joint_speed_causes::MeanCauses) -> f64| {
                bins.iter().map(|(v, m)| (*v, y(m))).collect::<Vec<_>>()
            };
            let mut lines: Vec<Vec<(f64, f64)>> = (0..names.len()).map(|k| line(&|m| m.by_cause_radps[k].1)).collect();
            lines.push(line(&|m| m.sum_radps()));
            lines.push(line(&|m| m.measured_radps));
            let ends = [bins.first(), bins.last()].map(|b| b.map_or(0.0, |b| b.0));
            lines.push(vec![(ends[0], limit), (ends[1], limit)]);
            (format!("{}: what turns the fastest joint, top 1 % per {SPEED_BIN_MPS} m/s", r.name), lines)
        })
        .collect();
    const CYAN: RGBColor = RGBColor(0, 170, 190);
    const ORANGE: RGBColor = RGBColor(230, 130, 0);
    const GREY: RGBColor = RGBColor(120, 120, 120);
    const BLACK: RGBColor = RGBColor(0, 0, 0);
    let labels = [
        "trunk forward",
        "trunk lateral",
        "trunk vertical",
        "trunk turning",
        "foot moving",
        "sum",
        "measured |dq|",
        "velocity limit (URDF)",
    ];
    let colours = [BLUE, GREY, MAGENTA, GREEN, ORANGE, BLACK, CYAN, RED];
    let lines: Vec<Vec<Line>> = rows
        .iter()
        .map(|(_, ls)| {
            ls.iter()
                .zip(labels.iter().zip(colours))
                .map(|(l, (label, colour))| (*label, l.as_slice(), colour, false))
                .collect()
        })
        .collect();
    let panels: Vec<(&str, &str, &[Line])> =
        rows.iter().zip(&lines).map(|((t, _), l)| (t.as_str(), "rad/s", l.as_slice())).collect();
    report_cmd::panels_against(
        &dir.join("fig8_joint_speed_causes.png"),
        (960, 900),
        "stride-averaged forward speed (m/s)",
        &panels,
    )
}
