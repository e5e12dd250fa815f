//! `bound run`: the whole stack in one process, stepped in lockstep.
//!
//! The sim, wbc and planner step functions wired directly: the same code the
//! processes run, deterministic, as fast as the machine allows. The robot
//! stands for `--stand` seconds, then bounds with the command ramping to
//! `--speed`. Every message goes to an LCM log with `--log`.

use anyhow::{bail, Context, Result};
use bound_bus::log::LogWriter;
use bound_model::Leg;
use bound_planner::Planner;
use bound_sim::Sim;
use bound_types::bound::{LegPlan, UserCommand};
use bound_types::channels;
use bound_wbc::{Wbc, WbcConfig};
use clap::Args;
use lcm_codec::Message;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// A trunk lower than this or tilted more than this has fallen, m / rad.
const FALLEN_HEIGHT_M: f64 = 0.15;
const FALLEN_TILT_RAD: f64 = 1.0;
/// Log time origin: sim time 0 is this utime (2026-01-01), so logs look like logs.
const LOG_EPOCH_UTIME: i64 = 1_767_225_600_000_000;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Hip template: com, lip or slip.
    #[arg(long, default_value = "slip")]
    template: String,
    /// Commanded forward speed to ramp to, m/s.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Ramp of the commanded speed, m/s².
    #[arg(long, default_value_t = 0.5)]
    ramp: f64,
    /// Bounding time after standing, s.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Standing time before bounding, s.
    #[arg(long, default_value_t = 2.0)]
    stand: f64,
    /// Settings over config/bound.toml.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Write the figures as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write every message to this LCM log.
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
}

fn template_id(name: &str) -> Result<i8> {
    Ok(match name {
        "com" => UserCommand::TEMPLATE_COM,
        "lip" => UserCommand::TEMPLATE_LIP,
        "slip" => UserCommand::TEMPLATE_SLIP,
        other => bail!("unknown template '{other}': use com, lip or slip"),
    })
}

pub fn run(args: RunArgs) -> Result<()> {
    let template = template_id(&args.template)?;
    let cfg = bound_config::Config::load(args.config.as_deref())?;
    let mut sim = Sim::new(bound_sim::SimConfig::from_config(&cfg)?, bound_model::Robot::a1())?;
    let mut wbc = Wbc::new(WbcConfig::from_config(&cfg)?, bound_model::Robot::a1());
    let mut planner = Planner::new(bound_planner::PlannerConfig::from_config(&cfg)?, &bound_model::Robot::a1());
    let mut log = match &args.log {
        Some(p) => Some(LogWriter::create(p).with_context(|| format!("cannot create {}", p.display()))?),
        None => None,
    };
    let dt = sim.config().dt_s;
    let steps = ((args.stand + args.duration) / dt).round() as u64;
    let pb = indicatif::ProgressBar::new(steps);
    pb.set_style(indicatif::ProgressStyle::with_template("{bar:40} {percent}% {msg}").expect("valid template"));
    let started = Instant::now();
    let mut state = sim.state();
    let mut plan: Option<LegPlan> = None;
    let (mut speeds, mut pitches, mut peak_fz, mut fell_at) = (Vec::new(), Vec::new(), 0.0f64, None);
    let (mut est_sq_err, mut est_err) = (Vec::new(), Vec::new());
    let half = args.stand + args.duration / 2.0;
    for k in 0..steps {
        let t = k as f64 * dt;
        let bounding = t >= args.stand;
        let v = if bounding { ((t - args.stand) * args.ramp).min(args.speed) } else { 0.0 };
        let user = UserCommand {
            utime: (t * 1e6) as i64,
            mode: if bounding { UserCommand::MODE_BOUND } else { UserCommand::MODE_STAND },
            template_id: template,
            vx_mps: v as f32,
            ..Default::default()
        };
        let (command, estimate) = wbc.step(&state, plan.as_ref(), &user);
        let planned = estimate.tick % 2 == 0;
        if planned {
            plan = Some(planner.step(&estimate, &user));
        }
        if let Some(log) = &mut log {
            let at = LOG_EPOCH_UTIME + state.utime;
            log.write(at, channels::A1_STATE, &state.encode()?)?;
            log.write(at, channels::STATE_ESTIMATE, &estimate.encode()?)?;
            log.write(at, channels::A1_COMMAND, &command.encode()?)?;
            log.write(at, channels::SIM_TRUTH, &sim.truth().encode()?)?;
            if planned {
                log.write(at, channels::LEG_PLAN, &plan.as_ref().expect("just planned").encode()?)?;
            }
            if k % 100 == 0 {
                log.write(at, channels::USER_COMMAND, &user.encode()?)?;
            }
        }
        if t >= half {
            let e = f64::from(estimate.v_world_mps[0]) - sim.truth().v_world_mps[0];
            est_sq_err.push(e * e);
            est_err.push(e);
        }
        state = sim.step(&command);
        let truth = sim.truth();
        let (roll, pitch, _) = sim.trunk_pose().rotation.euler_angles();
        if truth.p_world_m[2] < FALLEN_HEIGHT_M || roll.abs() > FALLEN_TILT_RAD || pitch.abs() > FALLEN_TILT_RAD {
            fell_at = Some(t);
            break;
        }
        if t >= half {
            speeds.push(truth.v_world_mps[0]);
            pitches.push(pitch);
            peak_fz = Leg::ALL.iter().map(|&l| sim.foot_force_world(l).z).fold(peak_fz, f64::max);
        }
        if k % 200 == 0 {
            pb.set_position(k);
            pb.set_message(format!("t {t:.1} s, command {v:.2} m/s, speed {:.2} m/s", truth.v_world_mps[0]));
        }
    }
    pb.finish_and_clear();
    if let Some(log) = &mut log {
        log.flush()?;
    }
    let wall = started.elapsed().as_secs_f64();
    let mean = |x: &[f64]| if x.is_empty() { f64::NAN } else { x.iter().sum::<f64>() / x.len() as f64 };
    let amp = if pitches.is_empty() {
        f64::NAN
    } else {
        (pitches.iter().cloned().fold(f64::MIN, f64::max) - pitches.iter().cloned().fold(f64::MAX, f64::min)) / 2.0
    };
    let out = json!({
        "template": args.template,
        "cmd_speed_mps": args.speed,
        "ramp_mps2": args.ramp,
        "mean_speed_mps": mean(&speeds),
        "fell": fell_at.is_some(),
        "fell_at_s": fell_at,
        "pitch_amp_rad": amp,
        "peak_fz_n": peak_fz,
        "estimator_vx_rmse_mps": mean(&est_sq_err).sqrt(),
        "estimator_vx_bias_mps": mean(&est_err),
        "rtf": sim.time_s() / wall,
        "log": args.log.as_ref().map(|p| p.display().to_string()),
    });
    println!(
        "{}: commanded {:.2} m/s, held {:.2} m/s over the last half, {}; pitch amplitude {:.3} rad, peak foot force {:.0} N; estimator vx RMSE {:.3} m/s; {:.1}x real time",
        args.template,
        args.speed,
        mean(&speeds),
        match fell_at { Some(t) => format!("fell at {t:.2} s"), None => "did not fall".into() },
        amp,
        peak_fz,
        mean(&est_sq_err).sqrt(),
        sim.time_s() / wall
    );
    if let Some(f) = &args.json {
        std::fs::write(f, serde_json::to_string_pretty(&out)? + "\n")
            .with_context(|| format!("cannot write {}", f.display()))?;
    }
    Ok(())
}
