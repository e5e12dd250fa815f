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
use bound_bus::Waited;
use bound_stack::Stack;
pub(crate) use bound_stack::{FlightRamp, Metrics, Scenario};
use bound_types::bound::{SimTruth, StateEstimate, UserCommand};
use bound_types::channels;
use clap::Args;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// Hip template: com, lip or slip.
    #[arg(long, default_value = "slip", value_parser = ["com", "lip", "slip"])]
    pub template: String,
    /// Commanded forward speed to ramp to, m/s.
    #[arg(long, default_value_t = 1.0, value_parser = crate::arg_checks::non_negative, allow_negative_numbers = true)]
    pub speed: f64,
    /// Yaw rate at the top speed, rad/s (positive: to the left); it ramps in with the speed.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub yaw_rate: f64,
    #[arg(long, value_name = "KIND[,KEY=VALUE...]", help = crate::TERRAIN_HELP)]
    pub terrain: Option<String>,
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
    /// With --over-lcm: do not start these (planner, wbc); they run elsewhere on the bus, in
    /// lockstep, e.g. on another computer (`--lcm-url 'udpm://...?ttl=1'`).
    #[arg(long, value_enum, value_delimiter = ',', value_name = "PROCESS")]
    pub external: Vec<External>,
}

pub(crate) fn template_id(name: &str) -> Result<i8> {
    Ok(match name {
        "com" => UserCommand::TEMPLATE_COM,
        "lip" => UserCommand::TEMPLATE_LIP,
        "slip" => UserCommand::TEMPLATE_SLIP,
        other => bail!("unknown template '{other}': use com, lip or slip"),
    })
}

/// The stack in this process (sim, wbc and planner wired directly), under `sc`.
pub(crate) fn in_process(
    log_path: Option<&std::path::Path>,
    cfg: &bound_config::Config,
    sc: &Scenario,
    steps: u64,
    m: &mut Metrics,
    pb: &indicatif::ProgressBar,
    loss: Option<bound_stack::Loss>,
) -> Result<(bound_sim::SimStats, std::collections::BTreeMap<String, u64>)> {
    let mut sc = sc.clone();
    let robot = bound_model::Robot::a1();
    let mut stack = Stack::from_config(cfg, &robot)?;
    if let Some(l) = loss {
        stack = stack.with_loss(l);
    }
    let mut log = match log_path {
        Some(p) => Some(LogWriter::create(p).with_context(|| format!("cannot create {}", p.display()))?),
        None => None,
    };
    let limits: Vec<(f64, f64)> = bound_model::Leg::ALL.iter().flat_map(|&l| robot.leg_limits(l)).collect();
    for k in 0..steps {
        let user = sc.user(stack.state().tick);
        let t = stack.step(&user);
        sc.observe(t.state.tick, &t.estimate);
        if let Some(log) = &mut log {
            bound_stack::record_tick(log, &t)?;
        }
        if user.mode == UserCommand::MODE_BOUND {
            m.joint_margins(&limits, &t.state.q);
        }
        if !m.observe(t.state.tick as f64 * sc.dt, &t.truth, &t.estimate) {
            break;
        }
        if k % 200 == 0 {
            pb.set_position(k);
            pb.set_message(format!(
                "t {:.1} s, command {:.2} m/s, speed {:.2} m/s",
                k as f64 * sc.dt,
                user.vx_mps,
                t.truth.v_world_mps[0]
            ));
        }
    }
    pb.finish_and_clear();
    if let Some(log) = &mut log {
        log.flush()?;
    }
    Ok((stack.sim.stats.clone(), stack.lost()))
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

/// Truths and estimates waiting for their partner of the same tick: either may come
/// first (wbc can answer a state before the sim has sent the truth of its step).
#[derive(Default)]
struct Pairing {
    truths: std::collections::BTreeMap<i64, SimTruth>,
    estimates: std::collections::BTreeMap<i64, StateEstimate>,
}

impl Pairing {
    /// The pairs complete now, in tick order; an estimate whose truth can no longer come
    /// (a newer truth is here) is dropped, as are truths older than every estimate left.
    fn ready(&mut self) -> Vec<(i64, SimTruth, StateEstimate)> {
        let mut out = Vec::new();
        while let Some((&k, _)) = self.estimates.first_key_value() {
            if let Some(t) = self.truths.remove(&k) {
                let e = self.estimates.remove(&k).expect("first key");
                out.push((k, t, e));
            } else if self.truths.last_key_value().is_some_and(|(&kt, _)| kt > k) {
                self.estimates.remove(&k);
            } else {
                break;
            }
        }
        if let Some((&k, _)) = self.estimates.first_key_value() {
            self.truths.retain(|&kt, _| kt >= k);
        }
        out
    }
}

/// A controller process a run over LCM leaves to someone else.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum External {
    Planner,
    Wbc,
}

/// What a run over LCM saw besides the metrics.
struct OverLcm {
    dir: PathBuf,
    /// Wall time from the first state to the last, s.
    stepping_s: Option<f64>,
    /// Loss notices seen per channel (injected faults, `--faults`).
    lost: std::collections::BTreeMap<String, u64>,
    /// Lockstep timeouts in each process's last heartbeat, summed.
    lockstep_timeouts: i64,
}

/// The processes on the bus, supervised from here.
fn over_lcm(args: &RunArgs, sc: &Scenario, steps: u64, m: &mut Metrics) -> Result<OverLcm> {
    use bound_types::bound::A1State;
    let dir = args
        .run_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/run-{}", bound_bus::now_utime() / 1_000_000)));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let lcm = bound_bus::Lcm::from_env_polled(None)?;
    let states = lcm.subscribe::<A1State>(channels::A1_STATE, 65_536)?;
    let lost_states = lcm.subscribe_lost::<A1State>(channels::A1_STATE, 65_536)?;
    let notices = lcm.subscribe_raw(&format!(".*{}", bound_bus::faults::LOST_SUFFIX), 262_144)?;
    let statuses = lcm.subscribe::<bound_types::bound::ProcessStatus>(channels::BOUND_STATUS, 4096)?;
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
    // The simulated world: the engine and the ground, for the sim or the fake robot.
    let world_args: Vec<String> = args
        .engine
        .iter()
        .flat_map(|e| ["--engine".to_string(), e.engine().name().to_string()])
        .chain(args.terrain.iter().flat_map(|t| ["--terrain".to_string(), t.clone()]))
        .collect();
    let with = |base: &[&str]| base.iter().map(|s| s.to_string()).chain(config.iter().cloned()).collect::<Vec<_>>();
    let mut children = Vec::new();
    if !args.external.contains(&External::Planner) {
        children.push(spawn(&dir, "planner", None, &with(&["planner", "--lockstep"]))?);
    }
    if !args.external.contains(&External::Wbc) {
        children.push(spawn(&dir, "wbc", None, &with(&["wbc", "--lockstep"]))?);
    }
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
                .chain(world_args.iter().cloned())
                .collect::<Vec<_>>(),
        )?);
    } else {
        let sim_args: Vec<String> =
            with(&["sim", "--lockstep", "--steps", &steps_arg]).into_iter().chain(world_args.iter().cloned()).collect();
        children.push(spawn(&dir, "sim", None, &sim_args)?);
    }
    let stop = crate::stop_flag()?;
    let pb = progress(steps);
    let mut pending = Pairing::default();
    let mut failure = None;
    let mut observing = true;
    let (mut stepping, mut last_state): (Option<Instant>, Option<Instant>) = (None, None);
    // Takes in what has arrived: truths paired with the estimates of their tick, and the log.
    let drain = |pending: &mut Pairing,
                 observing: &mut bool,
                 m: &mut Metrics,
                 log: &mut Option<LogWriter<std::io::BufWriter<std::fs::File>>>|
     -> Result<()> {
        lcm.pump();
        pending.truths.extend(truths.try_iter().map(|t| (t.msg.tick, t.msg)));
        pending.estimates.extend(estimates.try_iter().map(|e| (e.msg.tick, e.msg)));
        // The ticks the in-process loop observes: the sim also publishes the state after its last step.
        for (tick, t, e) in pending.ready().into_iter().filter(|(tick, ..)| (*tick as u64) < steps) {
            if *observing && !m.observe(tick as f64 * sc.dt, &t, &e) {
                *observing = false;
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
        // A state lost on the way (injected faults) still moves the operator's clock on. The
        // commands go out in tick order, whichever queue a tick came in: their order decides
        // which of them the fault injector loses.
        if let Waited::Got(s) | Waited::Lost(s) =
            lcm.recv_until_or_lost(&states, &lost_states, std::time::Duration::from_millis(20), |_| true)
        {
            let mut ticks: Vec<i64> = std::iter::once(s.msg.tick)
                .chain(states.try_iter().chain(lost_states.try_iter()).map(|r| r.msg.tick))
                .collect();
            ticks.sort_unstable();
            for tick in ticks {
                lcm.publish(channels::USER_COMMAND, &sc.user(tick + 1))?;
                if tick % 200 == 0 {
                    pb.set_position(tick as u64);
                }
            }
            let now = Instant::now();
            stepping.get_or_insert(now);
            last_state = Some(now);
        }
        drain(&mut pending, &mut observing, m, &mut log)?;
        let sim_done = children.last_mut().and_then(|c| c.child.try_wait().ok().flatten());
        if let Some(status) = sim_done {
            if !status.success() {
                failure = Some(format!("{} exited with {status}", children.last().expect("the source").name));
            }
            // The states still queued (the last ones the sim sent) get their operator
            // commands too, so wbc does not wait out a lockstep timeout for them.
            lcm.pump();
            for s in states.try_iter().chain(lost_states.try_iter()) {
                lcm.publish(channels::USER_COMMAND, &sc.user(s.msg.tick + 1))?;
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
    drain(&mut pending, &mut observing, m, &mut log)?;
    if let Some(log) = &mut log {
        log.flush()?;
    }
    terminate(&mut children);
    pb.finish_and_clear();
    if let Some(f) = failure {
        bail!("{f}; each process's output is in {}", dir.display());
    }
    let stepping_s = match (stepping, last_state) {
        (Some(a), Some(b)) => Some((b - a).as_secs_f64()),
        _ => None,
    };
    let mut lost = std::collections::BTreeMap::new();
    for n in notices.try_iter() {
        let channel = n.channel.trim_end_matches(bound_bus::faults::LOST_SUFFIX).to_string();
        *lost.entry(channel).or_insert(0) += 1;
    }
    let mut last_status = std::collections::BTreeMap::new();
    for st in statuses.try_iter() {
        last_status.insert(st.msg.name.clone(), st.msg);
    }
    let lockstep_timeouts = last_status.values().map(|st| st.counter("lockstep_timeouts").unwrap_or(0)).sum();
    Ok(OverLcm { dir, stepping_s, lost, lockstep_timeouts })
}

pub fn run(args: RunArgs) -> Result<()> {
    let template = template_id(&args.template)?;
    let cfg = crate::with_engine(
        bound_config::Config::load(args.config.as_deref())?,
        args.engine.map(crate::EngineArg::engine),
    )?;
    let cfg = crate::with_terrain(cfg, args.terrain.as_deref())?;
    crate::arg_checks::speed_command(&cfg, "--speed", args.speed)?;
    let dt = bound_sim::SimConfig::from_config(&cfg)?.dt_s;
    let sc = Scenario {
        template,
        speed: args.speed,
        ramp: args.ramp,
        stand_s: args.stand,
        dt,
        yaw_rate: args.yaw_rate,
        ..Default::default()
    };
    let steps = ((args.stand + args.duration) / dt).round() as u64;
    let mut m = Metrics::from(args.stand + args.duration / 2.0);
    let started = Instant::now();
    // --faults (global): over LCM each process's publisher injects them; in process the loop
    // loses the same messages (drop only).
    let faults = bound_bus::faults::FaultSpec::from_env()?;
    let over = args.over_lcm || args.via_driver;
    if !args.external.is_empty() && !over {
        bail!("--external leaves processes to the bus: it needs --over-lcm");
    }
    let loss = match (&faults, over) {
        (Some(spec), false) => Some(bound_stack::Loss::new(spec.clone())?),
        _ => None,
    };
    let mut lost = None;
    let mut bus = None;
    let (run_dir, stepping_s) = if args.over_lcm || args.via_driver {
        let o = over_lcm(&args, &sc, steps, &mut m)?;
        let r = (Some(o.dir.clone()), o.stepping_s);
        bus = Some(o);
        r
    } else {
        let pb = progress(steps);
        lost = Some(in_process(args.log.as_deref(), &cfg, &sc, steps, &mut m, &pb, loss)?.1);
        (None, None)
    };
    let wall = started.elapsed().as_secs_f64();
    let (amp, rmse) = (m.pitch_amplitude_rad(), m.estimator_vx_rmse_mps());
    // Simulated seconds per wall second while stepping (over LCM, without the processes' start-up).
    let rtf = m.sim_s / stepping_s.unwrap_or(wall);
    let out = json!({
        "template": args.template,
        "engine": bound_sim::SimConfig::from_config(&cfg)?.engine.name(),
        "faults": std::env::var(bound_bus::faults::FAULTS_ENV).ok(),
        "lost": lost,
        "lost_on_bus": bus.as_ref().map(|b| &b.lost),
        "lockstep_timeouts": bus.as_ref().map(|b| b.lockstep_timeouts),
        "cmd_speed_mps": args.speed,
        "ramp_mps2": args.ramp,
        "cmd_yaw_rate_radps": args.yaw_rate,
        "terrain": args.terrain,
        "mean_speed_mps": m.mean_speed_mps(),
        "mean_yaw_rate_radps": m.mean_yaw_rate_radps(),
        "fell": m.fell_at.is_some(),
        "fell_at_s": m.fell_at,
        "pitch_amp_rad": amp,
        "peak_fz_n": m.peak_fz_n(),
        "min_joint_limit_margin_rad": m.limit_margin.map(|(v, _)| v),
        "min_joint_limit_margin_joint": m.limit_margin.map(|(_, i)| bound_model::Leg::ALL[i / 3].joint_name(i % 3)),
        "estimator_vx_rmse_mps": rmse,
        "estimator_vx_bias_mps": m.estimator_vx_bias_mps(),
        "rtf": rtf,
        "wall_s": wall,
        "over_lcm": args.over_lcm || args.via_driver,
        "via_driver": args.via_driver,
        "run_dir": run_dir.as_ref().map(|d| d.display().to_string()),
        "log": args.log.as_ref().map(|p| p.display().to_string()),
    });
    println!(
        "{} ({}): commanded {:.2} m/s, held {:.2} m/s over the last half{}, {}; pitch amplitude {:.3} rad, peak foot force {:.0} N; estimator vx RMSE {:.3} m/s; {:.1}x real time{}",
        args.template,
        out["engine"].as_str().unwrap_or("?"),
        args.speed,
        m.mean_speed_mps(),
        if args.yaw_rate != 0.0 {
            format!(" turning at {:.2} rad/s (commanded {:.2})", m.mean_yaw_rate_radps(), args.yaw_rate)
        } else {
            String::new()
        },
        match m.fell_at { Some(t) => format!("fell at {t:.2} s"), None => "did not fall".into() },
        amp,
        m.peak_fz_n(),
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
