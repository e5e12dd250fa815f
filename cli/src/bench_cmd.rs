//! `bound bench`: figures from runs on this machine, side by side.

use anyhow::{Context, Result};
use bound_sim::Sim;
use clap::Subcommand;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

/// The pybullet side of `bench sim` (sim/bench/pybullet_stand.py).
const PYBULLET_SCRIPT: &str = include_str!("../../sim/bench/pybullet_stand.py");
/// Joint PD of the standing benchmark (the same in the pybullet script).
const BENCH_KP: f32 = 200.0;
const BENCH_KD: f32 = 4.0;
const WARMUP_STEPS: usize = 1000;

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// The stance-force QP on instances drawn from bounding: clarabel (the planner's) and OSQP, same instances, same run.
    Qp {
        #[arg(long, default_value_t = 10_000, value_parser = crate::arg_checks::count)]
        instances: usize,
        /// Also write the figures as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// The A1 standing under a joint PD at 1 kHz: per-step time in Bullet and MuJoCo, against pybullet when installed.
    Sim {
        #[arg(long, default_value_t = 10_000, value_parser = crate::arg_checks::count)]
        steps: usize,
        /// Also write the figures as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
        /// Skip the pybullet comparison.
        #[arg(long)]
        no_pybullet: bool,
        /// Only this engine (default: Bullet and MuJoCo, side by side).
        #[arg(long, value_enum)]
        engine: Option<crate::EngineArg>,
    },
    /// Every parser of outside input (message decoders, LCM datagrams and reassembly, the A1's LowState and LowCmd, config and launch files) on seeded random and mutated input: cases, accepted, panics.
    Fuzz {
        /// Cases per target (text files: at most 20 000).
        #[arg(long, default_value_t = 100_000, value_parser = crate::arg_checks::count)]
        cases: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also write the figures as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// A1_STATE -> A1_COMMAND through wbc and the planner (bounding) in real time, beside a C echo on liblcm: p50, p99, max, unanswered, ratio. Needs --isolated.
    Latency {
        /// States measured on each side.
        #[arg(long, default_value_t = 10_000, value_parser = crate::arg_checks::count)]
        states: usize,
        /// Without real-time scheduling (by default both sides run as with --realtime).
        #[arg(long)]
        no_realtime: bool,
        /// Also write the figures as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((q * sorted.len() as f64) as usize).min(sorted.len() - 1)]
}

/// Python with pybullet: $BOUND_PYBULLET_PYTHON (./bound sets it), else python3.
fn pybullet(steps: usize) -> Result<Value, String> {
    let python = std::env::var("BOUND_PYBULLET_PYTHON").unwrap_or_else(|_| "python3".into());
    let dir = std::env::temp_dir().join(format!("bound-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let script = dir.join("pybullet_stand.py");
    std::fs::write(&script, PYBULLET_SCRIPT).map_err(|e| e.to_string())?;
    let out = Command::new(&python).arg(&script).arg(steps.to_string()).output();
    let _ = std::fs::remove_dir_all(&dir);
    let out = out.map_err(|e| format!("cannot run {python}: {e}"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let why = if err.contains("No module named 'pybullet'") {
            "pybullet is not installed (pip install pybullet)".to_string()
        } else {
            err.lines().last().unwrap_or("").to_string()
        };
        return Err(why);
    }
    let line = String::from_utf8_lossy(&out.stdout).lines().last().unwrap_or("").to_string();
    serde_json::from_str(&line).map_err(|e| format!("unexpected pybullet output ({e}): {line}"))
}

/// Per-step times of `steps` steps standing under a joint PD in `engine`: p50, p99 (µs),
/// the real-time factor and the base height.
fn time_engine(engine: bound_sim::Engine, steps: usize) -> Result<Value> {
    let mut cfg = bound_sim::SimConfig::defaults();
    cfg.engine = engine;
    let mut sim = Sim::new(cfg, bound_model::Robot::a1())?;
    let cmd = Sim::hold_command(&bound_model::stand_q_all(), BENCH_KP, BENCH_KD);
    for _ in 0..WARMUP_STEPS {
        sim.step(&cmd);
    }
    let pb = indicatif::ProgressBar::new(steps as u64);
    pb.set_message(engine.name());
    let mut times = Vec::with_capacity(steps);
    let start = Instant::now();
    for k in 0..steps {
        let t = Instant::now();
        std::hint::black_box(sim.step(&cmd));
        times.push(t.elapsed().as_secs_f64() * 1e6);
        if k % 1000 == 0 {
            pb.set_position(k as u64);
        }
    }
    let wall = start.elapsed().as_secs_f64();
    pb.finish_and_clear();
    times.sort_by(f64::total_cmp);
    let (p50, p99) = (percentile(&times, 0.5), percentile(&times, 0.99));
    let rtf = steps as f64 * sim.config().dt_s / wall;
    println!("{engine}: {steps} steps standing under joint PD: p50 {p50:.1} us, p99 {p99:.1} us per step, {rtf:.1}x real time");
    Ok(
        json!({"step_us_p50": p50, "step_us_p99": p99, "realtime_factor": rtf, "base_z_m": sim.trunk_pose().translation.z}),
    )
}

fn bench_sim(engines: &[bound_sim::Engine], steps: usize, json_file: Option<PathBuf>, no_pybullet: bool) -> Result<()> {
    let mut out = json!({"steps": steps});
    for &engine in engines {
        out[engine.name()] = time_engine(engine, steps)?;
    }
    let p50_of = |out: &Value, e: &str| out[e]["step_us_p50"].as_f64().unwrap_or(f64::NAN);
    let (bullet, mujoco) = (p50_of(&out, "bullet"), p50_of(&out, "mujoco"));
    if engines.len() > 1 {
        out["ratio_p50_mujoco_vs_bullet"] = json!(mujoco / bullet);
        println!("mujoco/bullet per step (p50) = {:.2}", mujoco / bullet);
    }
    if !no_pybullet {
        eprintln!("running the same work in pybullet...");
        match pybullet(steps) {
            Ok(pb) => {
                let their = pb["loop_us_p50"].as_f64().unwrap_or(f64::NAN);
                let ratios: Vec<String> = engines
                    .iter()
                    .map(|e| format!("bound {e}/pybullet = {:.2}", p50_of(&out, e.name()) / their))
                    .collect();
                println!(
                    "pybullet {}: p50 {:.1} us per loop (stepSimulation alone {:.1} us), p99 {:.1} us; {}",
                    pb["pybullet_version"],
                    their,
                    pb["step_us_p50"].as_f64().unwrap_or(f64::NAN),
                    pb["loop_us_p99"].as_f64().unwrap_or(f64::NAN),
                    ratios.join(", ")
                );
                out["pybullet"] = pb;
                for (name, ours) in [("bullet", bullet), ("mujoco", mujoco)] {
                    if ours.is_finite() {
                        out[format!("ratio_p50_{name}_vs_pybullet")] = json!(ours / their);
                    }
                }
            }
            Err(why) => {
                println!("pybullet comparison skipped: {why}");
                out["pybullet"] = Value::Null;
            }
        }
    }
    if let Some(f) = json_file {
        std::fs::write(&f, serde_json::to_string_pretty(&out)? + "\n")
            .with_context(|| format!("cannot write {}", f.display()))?;
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}

/// Solve times of one QP set, µs (clarabel as the planner solves, OSQP fresh), the largest
/// force difference between them, N, and the instances either left unsolved.
struct QpTimes {
    ours: Vec<f64>,
    theirs: Vec<f64>,
    max_diff_n: f64,
    unsolved: usize,
}

impl QpTimes {
    fn json(&self) -> serde_json::Value {
        json!({
            "clarabel_p50_us": percentile(&self.ours, 0.5), "clarabel_p99_us": percentile(&self.ours, 0.99),
            "osqp_p50_us": percentile(&self.theirs, 0.5), "osqp_p99_us": percentile(&self.theirs, 0.99),
            "max_force_diff_n": self.max_diff_n, "unsolved": self.unsolved,
        })
    }

    fn line(&self, what: &str) -> String {
        format!(
            "{what}: clarabel p50 {:.1} us, p99 {:.1} us; OSQP (eps 1e-9, polished) p50 {:.1} us, p99 {:.1} us; largest force difference {:.2e} N; {} unsolved",
            percentile(&self.ours, 0.5),
            percentile(&self.ours, 0.99),
            percentile(&self.theirs, 0.5),
            percentile(&self.theirs, 0.99),
            self.max_diff_n,
            self.unsolved
        )
    }
}

fn bench_qp(instances: usize, json_file: Option<PathBuf>) -> Result<()> {
    use bound_planner::qp::{instances::*, Qp, QpOutcome, QpSolver};
    let planner = bound_planner::Planner::a1_default();
    let robot = bound_model::Robot::a1();
    let weights = planner.weights();
    let mut rng = Rng(2024);
    let pb = indicatif::ProgressBar::new(instances as u64);
    // The force QP as the planner solves it by default, and with torque rows
    // (`[planner] qp_torque_curve`), interleaved so both see the same machine load.
    let mut sets: [QpTimes; 2] =
        std::array::from_fn(|_| QpTimes { ours: Vec::new(), theirs: Vec::new(), max_diff_n: 0.0, unsolved: 0 });
    // As the planner solves: one solver kept per stance set and pattern, data updated in place.
    let mut solvers = [QpSolver::default(), QpSolver::default()];
    for k in 0..instances {
        let plain = request(planner.model(), &mut rng, STANCE_SETS[k % 3]);
        let torques = with_torque_rows(plain.clone(), &robot, &mut rng);
        for (set, (req, solver)) in sets.iter_mut().zip([plain, torques].iter().zip(solvers.iter_mut())) {
            let qp = Qp::build(req, &weights);
            let t = Instant::now();
            let sol = std::hint::black_box(solver.solve(&qp));
            set.ours.push(t.elapsed().as_secs_f64() * 1e6);
            let t = Instant::now();
            let reference = std::hint::black_box(qp.solve_osqp());
            set.theirs.push(t.elapsed().as_secs_f64() * 1e6);
            match (sol.outcome, reference) {
                (QpOutcome::Solved, Ok(f)) => {
                    for i in 0..4 {
                        set.max_diff_n = set.max_diff_n.max((sol.f[i] - f[i]).amax());
                    }
                }
                _ => set.unsolved += 1,
            }
        }
        if k % 500 == 0 {
            pb.set_position(k as u64);
        }
    }
    pb.finish_and_clear();
    for set in &mut sets {
        set.ours.sort_by(f64::total_cmp);
        set.theirs.sort_by(f64::total_cmp);
    }
    let mut out = sets[0].json();
    out["instances"] = json!(instances);
    out["with_torque_rows"] = sets[1].json();
    println!("{} (goal p99 <= 50 us)", sets[0].line(&format!("QP on {instances} bounding instances")));
    println!("{}", sets[1].line("the same with torque rows (linear motor, joints at up to 15 rad/s)"));
    if let Some(f) = json_file {
        std::fs::write(&f, serde_json::to_string_pretty(&out)? + "\n")
            .with_context(|| format!("cannot write {}", f.display()))?;
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}

pub fn run(cmd: BenchCommand) -> Result<()> {
    match cmd {
        BenchCommand::Qp { instances, json } => bench_qp(instances.max(10), json),
        BenchCommand::Fuzz { cases, seed, json } => crate::fuzz_cmd::run(cases as u64, seed, json),
        BenchCommand::Latency { states, no_realtime, json } => crate::bench_latency::bench(states, !no_realtime, json),
        BenchCommand::Sim { steps, json, no_pybullet, engine } => {
            let engines = match engine {
                Some(e) => vec![e.engine()],
                None => bound_sim::Engine::ALL.to_vec(),
            };
            bench_sim(&engines, steps.max(100), json, no_pybullet)
        }
    }
}
