//! `bound run`: the whole stack in one process, stepped in lockstep.
//!
//! The sim, wbc and planner step functions wired directly: the same code the
//! processes run, deterministic, as fast as the machine allows. The robot
//! stands for `--stand` seconds, then bounds with the command ramping to
//! `--speed`. Every message goes to an LCM log with `--log`. With
//! `--over-lcm` the same step functions run as the `sim --lockstep`, `wbc
//! --lockstep` and `planner --lockstep` processes on the bus, supervised
//! from here, and give the same trajectory.

use crate::supervise::{spawn, terminate};
use anyhow::{bail, Context, Result};
use bound_bus::log::LogWriter;
use bound_planner::Planner;
use bound_sim::Sim;
use bound_types::bound::{LegPlan, SimTruth, StateEstimate, UserCommand};
use bound_types::channels;
use bound_wbc::{Wbc, WbcConfig};
use clap::Args;
use lcm_codec::Message;
use nalgebra::{Quaternion, UnitQuaternion};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// A trunk lower than this or tilted more than this has fallen, m / rad.
const FALLEN_HEIGHT_M: f64 = 0.15;
const FALLEN_TILT_RAD: f64 = 1.0;
/// Log time origin: sim time 0 is this utime (2026-01-01), so logs look like logs.
pub(crate) const LOG_EPOCH_UTIME: i64 = 1_767_225_600_000_000;

#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// Hip template: com, lip or slip.
    #[arg(long, default_value = "slip", value_parser = ["com", "lip", "slip"])]
    pub template: String,
    /// Commanded forward speed to ramp to, m/s.
    #[arg(long, default_value_t = 1.0, value_parser = crate::arg_checks::non_negative, allow_negative_numbers = true)]
    pub speed: f64,
    /// Ramp of the commanded speed, m/s².
    #[arg(long, default_value_t = 0.5, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    pub ramp: f64,
    /// Bounding time after standing, s.
    #[arg(long, default_value_t = 10.0, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    pub duration: f64,
    /// Standing time before bounding, s.
    #[arg(long, default_value_t = 2.0, value_parser = crate::arg_checks::non_negative, allow_negative_numbers = true)]
    pub stand: f64,
    /// Settings over config/bound.toml.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Write the figures as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write every message to this LCM log.
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Run sim (lockstep), wbc and planner as separate processes on the bus instead of in one process.
    #[arg(long)]
    pub over_lcm: bool,
    /// Over LCM with the robot's side as `fake-a1 --lockstep` behind `driver --lockstep`: the whole
    /// loop through the A1's UDP protocol on loopback (implies --over-lcm).
    #[arg(long)]
    pub via_driver: bool,
    /// Physics engine (default: [sim] engine, bullet).
    #[arg(long, value_enum)]
    pub engine: Option<crate::EngineArg>,
    /// With --over-lcm: where each process's output goes (default runs/run-<time>).
    #[arg(long, value_name = "DIR")]
    pub run_dir: Option<PathBuf>,
}

pub(crate) fn template_id(name: &str) -> Result<i8> {
    Ok(match name {
        "com" => UserCommand::TEMPLATE_COM,
        "lip" => UserCommand::TEMPLATE_LIP,
        "slip" => UserCommand::TEMPLATE_SLIP,
        other => bail!("unknown template '{other}': use com, lip or slip"),
    })
}

/// The operator's side of a run: the user command of each tick.
#[derive(Debug, Clone)]
pub(crate) struct Scenario {
    pub template: i8,
    pub speed: f64,
    /// Time ramp of the command, m/s² (unless `flights` is set).
    pub ramp: f64,
    pub stand_s: f64,
    pub dt: f64,
    /// The authors' ramp instead of the time ramp: the command grows after every flight.
    pub flights: Option<FlightRamp>,
}

/// The authors' speed ramp (control.md): +0.01 m/s after each of the first 20
/// flights (all four feet off the ground), +0.008 up to the 100th, then +0.006.
#[derive(Debug, Clone, Default)]
pub(crate) struct FlightRamp {
    pub flights: u32,
    pub v_mps: f64,
    /// Ticks the feet have been off the ground so far (0 on the ground).
    airborne_ticks: u32,
}

/// Contact estimate below which a foot counts as off the ground.
const AIRBORNE_CONTACT: f32 = 0.5;
/// A flight counts once all four feet have been off the ground this many ticks: feet
/// bouncing at a touchdown (1-3 ms off) are not flights (the gait's flights last 26 ms).
/// Measured: without it the ramp ran ahead from 2 m/s, when the front feet began to bounce.
const FLIGHT_MIN_TICKS: u32 = 5;

impl FlightRamp {
    fn step_mps(&self) -> f64 {
        match self.flights {
            0..20 => 0.01,
            20..100 => 0.008,
            _ => 0.006,
        }
    }

    /// Takes one tick's estimate; counts a flight when all four feet have been off the
    /// ground for FLIGHT_MIN_TICKS.
    pub fn observe(&mut self, contact: &[f32; 4], top_mps: f64) {
        let airborne = contact.iter().all(|c| *c < AIRBORNE_CONTACT);
        self.airborne_ticks = if airborne { self.airborne_ticks + 1 } else { 0 };
        if self.airborne_ticks == FLIGHT_MIN_TICKS {
            self.v_mps = (self.v_mps + self.step_mps()).min(top_mps);
            self.flights += 1;
        }
    }
}

impl Scenario {
    fn user(&self, tick: i64) -> UserCommand {
        let t = tick as f64 * self.dt;
        let bounding = t >= self.stand_s;
        let v = match (&self.flights, bounding) {
            (_, false) => 0.0,
            (Some(f), true) => f.v_mps,
            (None, true) => ((t - self.stand_s) * self.ramp).min(self.speed),
        };
        UserCommand {
            utime: (t * 1e6).round() as i64,
            mode: if bounding { UserCommand::MODE_BOUND } else { UserCommand::MODE_STAND },
            template_id: self.template,
            vx_mps: v as f32,
            ..Default::default()
        }
    }

    /// Follows the run (the flight ramp counts flights from the estimates).
    fn observe(&mut self, tick: i64, estimate: &StateEstimate) {
        let bounding = tick as f64 * self.dt >= self.stand_s;
        if let (Some(f), true) = (&mut self.flights, bounding) {
            f.observe(&estimate.contact, self.speed);
        }
    }
}

/// What a run measured, from the truth and the estimate of each tick.
#[derive(Default)]
pub(crate) struct Metrics {
    pub half_s: f64,
    speeds: Vec<f64>,
    pitches: Vec<f64>,
    est_err: Vec<f64>,
    peak_fz: f64,
    pub fell_at: Option<f64>,
    /// Closest approach of any joint to its URDF limit while bounding, rad, and the joint.
    limit_margin: Option<(f64, usize)>,
    sim_s: f64,
    /// Over LCM: wall time from the first state to the last, s.
    stepping_s: Option<f64>,
}

impl Metrics {
    /// Takes tick `t_s`'s truth and estimate; returns false once the robot has fallen.
    fn observe(&mut self, t_s: f64, truth: &SimTruth, est: &StateEstimate) -> bool {
        self.sim_s = t_s;
        let q = truth.quat;
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
        let (roll, pitch, _) = rot.euler_angles();
        if truth.p_world_m[2] < FALLEN_HEIGHT_M || roll.abs() > FALLEN_TILT_RAD || pitch.abs() > FALLEN_TILT_RAD {
            self.fell_at = Some(t_s);
            return false;
        }
        if t_s >= self.half_s {
            self.speeds.push(truth.v_world_mps[0]);
            self.pitches.push(pitch);
            self.est_err.push(f64::from(est.v_world_mps[0]) - truth.v_world_mps[0]);
            self.peak_fz = truth.f_foot_world_n.iter().map(|f| f64::from(f[2])).fold(self.peak_fz, f64::max);
        }
        true
    }
}

impl Metrics {
    /// Metrics that start counting averages at `half_s`.
    pub fn from(half_s: f64) -> Metrics {
        Metrics { half_s, ..Default::default() }
    }

    fn joint_margins(&mut self, limits: &[(f64, f64)], q: &[f32; 12]) {
        for (i, (lo, hi)) in limits.iter().enumerate() {
            let margin = (f64::from(q[i]) - lo).min(hi - f64::from(q[i]));
            if self.limit_margin.is_none_or(|(m, _)| margin < m) {
                self.limit_margin = Some((margin, i));
            }
        }
    }
}

fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        f64::NAN
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// Sim, wbc and planner wired directly.
pub(crate) fn in_process(
    log_path: Option<&std::path::Path>,
    cfg: &bound_config::Config,
    sc: &Scenario,
    steps: u64,
    m: &mut Metrics,
    pb: &indicatif::ProgressBar,
) -> Result<()> {
    let mut sc = sc.clone();
    let mut sim = Sim::new(bound_sim::SimConfig::from_config(cfg)?, bound_model::Robot::a1())?;
    let mut wbc = Wbc::new(WbcConfig::from_config(cfg)?, bound_model::Robot::a1());
    let mut planner = Planner::new(bound_planner::PlannerConfig::from_config(cfg)?, &bound_model::Robot::a1());
    let mut log = match log_path {
        Some(p) => Some(LogWriter::create(p).with_context(|| format!("cannot create {}", p.display()))?),
        None => None,
    };
    let robot = bound_model::Robot::a1();
    let limits: Vec<(f64, f64)> = bound_model::Leg::ALL.iter().flat_map(|&l| robot.leg_limits(l)).collect();
    let mut state = sim.state();
    let mut plan: Option<LegPlan> = None;
    for k in 0..steps {
        let user = sc.user(state.tick);
        let (command, estimate) = wbc.step(&state, plan.as_ref(), &user);
        sc.observe(state.tick, &estimate);
        let planned = estimate.tick % 2 == 0;
        if planned {
            plan = Some(planner.step(&estimate, &user));
        }
        let truth = sim.truth();
        if let Some(log) = &mut log {
            let at = LOG_EPOCH_UTIME + state.utime;
            log.write(at, channels::A1_STATE, &state.encode()?)?;
            log.write(at, channels::USER_COMMAND, &user.encode()?)?;
            log.write(at, channels::STATE_ESTIMATE, &estimate.encode()?)?;
            log.write(at, channels::A1_COMMAND, &command.encode()?)?;
            log.write(at, channels::SIM_TRUTH, &truth.encode()?)?;
            if planned {
                log.write(at, channels::LEG_PLAN, &plan.as_ref().expect("just planned").encode()?)?;
            }
        }
        if user.mode == UserCommand::MODE_BOUND {
            m.joint_margins(&limits, &state.q);
        }
        if !m.observe(state.tick as f64 * sc.dt, &truth, &estimate) {
            break;
        }
        state = sim.step(&command);
        if k % 200 == 0 {
            pb.set_position(k);
            pb.set_message(format!(
                "t {:.1} s, command {:.2} m/s, speed {:.2} m/s",
                k as f64 * sc.dt,
                user.vx_mps,
                truth.v_world_mps[0]
            ));
        }
    }
    pb.finish_and_clear();
    if let Some(log) = &mut log {
        log.flush()?;
    }
    Ok(())
}

pub(crate) fn progress(steps: u64) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::new(steps);
    pb.set_style(indicatif::ProgressStyle::with_template("{bar:40} {percent}% {msg}").expect("valid template"));
    pb
}

/// A UDP port free on loopback now (for the fake robot).
fn free_udp_port() -> Result<u16> {
    Ok(std::net::UdpSocket::bind("127.0.0.1:0")?.local_addr()?.port())
}

/// The processes on the bus, supervised from here.
fn over_lcm(args: &RunArgs, sc: &Scenario, steps: u64, m: &mut Metrics) -> Result<PathBuf> {
    use bound_types::bound::A1State;
    let dir = args
        .run_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/run-{}", bound_bus::now_utime() / 1_000_000)));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let lcm = bound_bus::Lcm::from_env_polled(None)?;
    let states = lcm.subscribe::<A1State>(channels::A1_STATE, 65_536)?;
    let truths = lcm.subscribe::<SimTruth>(channels::SIM_TRUTH, 65_536)?;
    let estimates = lcm.subscribe::<StateEstimate>(channels::STATE_ESTIMATE, 65_536)?;
    let raw = match args.log {
        Some(_) => Some(lcm.subscribe_raw(".*", 262_144)?),
        None => None,
    };
    let mut log = match &args.log {
        Some(p) => Some(LogWriter::create(p).with_context(|| format!("cannot create {}", p.display()))?),
        None => None,
    };
    let config: Vec<String> =
        args.config.iter().flat_map(|c| ["--config".to_string(), c.display().to_string()]).collect();
    let engine: Vec<String> =
        args.engine.iter().flat_map(|e| ["--engine".to_string(), e.engine().name().to_string()]).collect();
    let with = |base: &[&str]| base.iter().map(|s| s.to_string()).chain(config.iter().cloned()).collect::<Vec<_>>();
    let mut children = vec![
        spawn(&dir, "planner", None, &with(&["planner", "--lockstep"]))?,
        spawn(&dir, "wbc", None, &with(&["wbc", "--lockstep"]))?,
    ];
    std::thread::sleep(std::time::Duration::from_millis(500));
    // The operator's commands go one tick ahead, so no process waits for them.
    lcm.publish(channels::USER_COMMAND, &sc.user(0))?;
    let steps_arg = steps.to_string();
    if args.via_driver {
        let robot = free_udp_port()?;
        let addr = format!("127.0.0.1:{robot}");
        children.push(spawn(
            &dir,
            "a1-driver",
            None,
            &with(&["driver", "--lockstep", "--armed", "--robot", &addr, "--bind", "127.0.0.1:0"]),
        )?);
        children.push(spawn(
            &dir,
            "a1-fake",
            None,
            &with(&["fake-a1", "--lockstep", "--pose", "stand", "--bind", &addr, "--steps", &steps_arg])
                .into_iter()
                .chain(engine.iter().cloned())
                .collect::<Vec<_>>(),
        )?);
    } else {
        let sim_args: Vec<String> =
            with(&["sim", "--lockstep", "--steps", &steps_arg]).into_iter().chain(engine.iter().cloned()).collect();
        children.push(spawn(&dir, "sim", None, &sim_args)?);
    }
    let stop = crate::stop_flag()?;
    let pb = progress(steps);
    let mut pending_truth: std::collections::BTreeMap<i64, SimTruth> = Default::default();
    let mut failure = None;
    let mut observing = true;
    let (mut stepping, mut last_state): (Option<Instant>, Option<Instant>) = (None, None);
    // Takes in what has arrived: truths paired with the estimates of their tick, and the log.
    let drain = |pending: &mut std::collections::BTreeMap<i64, SimTruth>,
                 observing: &mut bool,
                 m: &mut Metrics,
                 log: &mut Option<LogWriter<std::io::BufWriter<std::fs::File>>>|
     -> Result<()> {
        lcm.pump();
        for t in truths.try_iter() {
            pending.insert(t.msg.tick, t.msg);
        }
        for e in estimates.try_iter() {
            if let Some(t) = pending.remove(&e.msg.tick) {
                if *observing && !m.observe(e.msg.tick as f64 * sc.dt, &t, &e.msg) {
                    *observing = false;
                }
            }
        }
        if let (Some(log), Some(raw)) = (log.as_mut(), &raw) {
            for r in raw.try_iter() {
                log.write(r.recv_utime, &r.channel, &r.data)?;
            }
        }
        Ok(())
    };
    loop {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            failure = Some("stopped by Ctrl-C".to_string());
            break;
        }
        if let Some(s) = lcm.recv_timeout(&states, std::time::Duration::from_millis(20)) {
            lcm.publish(channels::USER_COMMAND, &sc.user(s.msg.tick + 1))?;
            let now = Instant::now();
            stepping.get_or_insert(now);
            last_state = Some(now);
            if s.msg.tick % 200 == 0 {
                pb.set_position(s.msg.tick as u64);
            }
        }
        drain(&mut pending_truth, &mut observing, m, &mut log)?;
        let sim_done = children.last_mut().and_then(|c| c.child.try_wait().ok().flatten());
        if let Some(status) = sim_done {
            if !status.success() {
                failure = Some(format!("{} exited with {status}", children.last().expect("the source").name));
            }
            break;
        }
        let others = children.len() - 1;
        if let Some(c) = children.iter_mut().take(others).find_map(|c| c.exited().map(|s| (c.name.clone(), s))) {
            failure = Some(format!("{} exited early with {}", c.0, c.1));
            break;
        }
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    drain(&mut pending_truth, &mut observing, m, &mut log)?;
    if let Some(log) = &mut log {
        log.flush()?;
    }
    terminate(&mut children);
    pb.finish_and_clear();
    if let Some(f) = failure {
        bail!("{f}; each process's output is in {}", dir.display());
    }
    m.stepping_s = match (stepping, last_state) {
        (Some(a), Some(b)) => Some((b - a).as_secs_f64()),
        _ => None,
    };
    Ok(dir)
}

pub fn run(args: RunArgs) -> Result<()> {
    let template = template_id(&args.template)?;
    let cfg = crate::with_engine(
        bound_config::Config::load(args.config.as_deref())?,
        args.engine.map(crate::EngineArg::engine),
    )?;
    crate::arg_checks::speed_command(&cfg, "--speed", args.speed)?;
    let dt = bound_sim::SimConfig::from_config(&cfg)?.dt_s;
    let sc = Scenario { template, speed: args.speed, ramp: args.ramp, stand_s: args.stand, dt, flights: None };
    let steps = ((args.stand + args.duration) / dt).round() as u64;
    let mut m = Metrics { half_s: args.stand + args.duration / 2.0, ..Default::default() };
    let started = Instant::now();
    let run_dir = if args.over_lcm || args.via_driver {
        Some(over_lcm(&args, &sc, steps, &mut m)?)
    } else {
        let pb = progress(steps);
        in_process(args.log.as_deref(), &cfg, &sc, steps, &mut m, &pb)?;
        None
    };
    let wall = started.elapsed().as_secs_f64();
    let amp = if m.pitches.is_empty() {
        f64::NAN
    } else {
        (m.pitches.iter().cloned().fold(f64::MIN, f64::max) - m.pitches.iter().cloned().fold(f64::MAX, f64::min)) / 2.0
    };
    let rmse = mean(&m.est_err.iter().map(|e| e * e).collect::<Vec<_>>()).sqrt();
    // Simulated seconds per wall second while stepping (over LCM, without the processes' start-up).
    let rtf = m.sim_s / m.stepping_s.unwrap_or(wall);
    let out = json!({
        "template": args.template,
        "engine": bound_sim::SimConfig::from_config(&cfg)?.engine.name(),
        "cmd_speed_mps": args.speed,
        "ramp_mps2": args.ramp,
        "mean_speed_mps": mean(&m.speeds),
        "fell": m.fell_at.is_some(),
        "fell_at_s": m.fell_at,
        "pitch_amp_rad": amp,
        "peak_fz_n": m.peak_fz,
        "min_joint_limit_margin_rad": m.limit_margin.map(|(v, _)| v),
        "min_joint_limit_margin_joint": m.limit_margin.map(|(_, i)| bound_model::Leg::ALL[i / 3].joint_name(i % 3)),
        "estimator_vx_rmse_mps": rmse,
        "estimator_vx_bias_mps": mean(&m.est_err),
        "rtf": rtf,
        "wall_s": wall,
        "over_lcm": args.over_lcm || args.via_driver,
        "via_driver": args.via_driver,
        "run_dir": run_dir.as_ref().map(|d| d.display().to_string()),
        "log": args.log.as_ref().map(|p| p.display().to_string()),
    });
    println!(
        "{} ({}): commanded {:.2} m/s, held {:.2} m/s over the last half, {}; pitch amplitude {:.3} rad, peak foot force {:.0} N; estimator vx RMSE {:.3} m/s; {:.1}x real time{}",
        args.template,
        out["engine"].as_str().unwrap_or("?"),
        args.speed,
        mean(&m.speeds),
        match m.fell_at { Some(t) => format!("fell at {t:.2} s"), None => "did not fall".into() },
        amp,
        m.peak_fz,
        rmse,
        rtf,
        if args.via_driver {
            " (over LCM and the A1 protocol)"
        } else if args.over_lcm {
            " (over LCM)"
        } else {
            ""
        }
    );
    if let Some(f) = &args.json {
        std::fs::write(f, serde_json::to_string_pretty(&out)? + "\n")
            .with_context(|| format!("cannot write {}", f.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flight_ramp_counts_real_flights_not_bounces() {
        let (air, ground) = ([0.0f32; 4], [1.0f32, 1.0, 0.0, 0.0]);
        let mut ramp = FlightRamp::default();
        let feed = |ramp: &mut FlightRamp, contact: &[f32; 4], ticks: usize| {
            for _ in 0..ticks {
                ramp.observe(contact, 4.0);
            }
        };
        // A touchdown bounce: 3 ticks off, then down again.
        feed(&mut ramp, &air, 3);
        feed(&mut ramp, &ground, 50);
        assert_eq!(ramp.flights, 0, "a bounce is not a flight");
        // 25 strides' flights of 26 ticks each.
        for _ in 0..25 {
            feed(&mut ramp, &air, 26);
            feed(&mut ramp, &ground, 104);
        }
        assert_eq!(ramp.flights, 25, "one count per flight");
        assert!((ramp.v_mps - (20.0 * 0.01 + 5.0 * 0.008)).abs() < 1e-12, "authors' steps: {}", ramp.v_mps);
    }
}
