//! `bound driver`, `bound fake-a1` and `bound arm`: the real robot's side.

use anyhow::{bail, Context, Result};
use bound_bus::Lcm;
use bound_drivers::arm_auth::{ArmKey, KeyError};
use bound_drivers::arming::ArmingState;
use bound_drivers::driver::{self, Driver, Endpoints};
use bound_drivers::fake::{self, FakeRobot};
use bound_drivers::DriverConfig;
use bound_sim::{Sim, SimConfig, StartPose};
use bound_types::bound::{DriverControl, ProcessStatus};
use bound_types::channels;
use clap::Args;
use std::io::{BufRead, IsTerminal, Write};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct DriverArgs {
    /// The robot's low-level controller (default from [driver] robot_addr: 192.168.123.10:8007).
    #[arg(long, value_name = "ADDR:PORT")]
    robot: Option<SocketAddr>,
    /// Local address to bind (default from [driver] bind_addr: 0.0.0.0:8080).
    #[arg(long, value_name = "ADDR:PORT")]
    bind: Option<SocketAddr>,
    /// Commands per second: 500 or 1000 (default from [driver] rate_hz).
    #[arg(long, value_parser = ["500", "1000"])]
    rate: Option<String>,
    /// Arm at start: servo commands reach the robot (otherwise damping at most until `bound arm`).
    #[arg(long)]
    armed: bool,
    /// Send the next command only once wbc has answered the last state (with `fake-a1 --lockstep`:
    /// simulation runs over the protocol, deterministic; never with a real robot).
    #[arg(long)]
    lockstep: bool,
    #[command(flatten)]
    setup: crate::Setup,
}

fn parse_addr(text: &str, key: &str) -> Result<SocketAddr> {
    text.parse().with_context(|| format!("[driver] {key} = '{text}' is not ADDR:PORT"))
}

pub fn run_driver(url: Option<&str>, args: DriverArgs) -> Result<()> {
    let all = args.setup.config()?;
    args.setup.enter_realtime("a1-driver", &all)?;
    let mut cfg = DriverConfig::from_config(&all)?;
    if let Some(r) = &args.rate {
        cfg.rate_hz = r.parse()?;
    }
    let ends = Endpoints {
        robot: args.robot.map_or_else(|| parse_addr(&cfg.robot_addr, "robot_addr"), Ok)?,
        bind: args.bind.map_or_else(|| parse_addr(&cfg.bind_addr, "bind_addr"), Ok)?,
    };
    let socket = driver::open(&ends).with_context(|| {
        format!(
            "cannot open the robot's UDP socket (bind {}, robot {}): is another driver running, or is {} not an address of this machine?",
            ends.bind, ends.robot, ends.bind.ip()
        )
    })?;
    let lcm = Lcm::from_env(url)?;
    let stop = crate::stop_flag()?;
    let key = match ArmKey::load(&cfg.arm_key_path()) {
        Ok(k) => Some(k),
        Err(KeyError::Missing { path }) => {
            eprintln!("a1-driver: no arm key at {path}: ARM requests will be refused (`bound arm --init` creates one)");
            None
        }
        Err(e) => return Err(e.into()),
    };
    let d = Driver::new(cfg.clone(), &args.setup.robot()?, args.armed).with_arm_key(key);
    eprintln!(
        "a1-driver: robot {} from {}, {} Hz, {}; bus {} (Ctrl-C to stop)",
        ends.robot,
        socket.local_addr()?,
        cfg.rate_hz,
        if args.armed { "ARMED" } else { "not armed: damping at most until `bound arm`" },
        lcm.url()
    );
    let pacing = if args.lockstep {
        driver::Pacing::Lockstep { timeout: crate::lockstep_timeout(&all)? }
    } else {
        driver::Pacing::RealTime
    };
    let c = driver::run(d, &cfg, &socket, &lcm, pacing, &stop)?;
    eprintln!(
        "a1-driver: {} commands sent, {} states, {} lost replies, {} CRC errors, {} wrong-size datagrams, {} overruns",
        c.commands_sent, c.states, c.lost_replies, c.crc_errors, c.bad_length, c.overruns
    );
    Ok(())
}

#[derive(Args, Debug)]
pub struct FakeArgs {
    /// Where the fake robot listens (the driver's --robot).
    #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:8007")]
    bind: SocketAddr,
    /// Start pose: lie (legs folded, as a robot is switched on) or stand.
    #[arg(long, default_value = "lie", value_parser = ["lie", "stand"])]
    pose: String,
    /// Stay off the bus (no heartbeat, no SIM_TRUTH).
    #[arg(long)]
    no_bus: bool,
    /// One physics step per command instead of real time (with `driver --lockstep`).
    #[arg(long)]
    lockstep: bool,
    /// Stop after this many physics steps.
    #[arg(long)]
    steps: Option<u64>,
    /// Physics engine behind the fake robot (default: [sim] engine, bullet).
    #[arg(long, value_enum)]
    engine: Option<crate::EngineArg>,
    #[arg(long, value_name = "KIND[,KEY=VALUE...]", help = crate::TERRAIN_HELP)]
    terrain: Option<String>,
    #[command(flatten)]
    setup: crate::Setup,
}

pub fn run_fake(url: Option<&str>, args: FakeArgs) -> Result<()> {
    let all = crate::with_engine(args.setup.config()?, args.engine.map(crate::EngineArg::engine))?;
    let all = crate::with_terrain(all, args.terrain.as_deref())?;
    args.setup.enter_realtime("a1-fake", &all)?;
    let mut cfg = SimConfig::from_config(&all)?;
    cfg.start_pose = if args.pose == "stand" { StartPose::Stand } else { StartPose::Lie };
    let robot = FakeRobot::new(Sim::new(cfg, args.setup.robot()?)?);
    let socket = UdpSocket::bind(args.bind).with_context(|| format!("cannot bind the fake robot to {}", args.bind))?;
    let lcm = if args.no_bus { None } else { Some(Lcm::from_env(url)?) };
    let stop = crate::stop_flag()?;
    eprintln!(
        "a1-fake: the A1's low-level protocol on {} backed by the {} sim{} (Ctrl-C to stop)",
        socket.local_addr()?,
        robot.sim().engine(),
        if lcm.is_some() { ", truth on SIM_TRUTH" } else { "" }
    );
    let clock = if args.lockstep { fake::Clock::Lockstep } else { fake::Clock::RealTime };
    let c = fake::run(robot, &socket, lcm.as_ref(), clock, args.steps, &stop)?;
    eprintln!(
        "a1-fake: {} commands answered, {} physics steps, {} CRC errors, {} wrong-size, {} not low level, {} overruns",
        c.replies, c.steps, c.crc_errors, c.bad_length, c.not_low_level, c.overruns
    );
    Ok(())
}

#[derive(Args, Debug)]
pub struct ArmArgs {
    /// Disarm instead: the driver sends damping at most (needs no key).
    #[arg(long)]
    disarm: bool,
    /// Create the arm key ([driver] arm_key_file, readable by you only) and exit; copy it to
    /// the driver's computer, then restart the driver.
    #[arg(long)]
    init: bool,
    /// With --init: replace an existing key.
    #[arg(long, requires = "init")]
    force: bool,
    #[command(flatten)]
    setup: crate::Setup,
    /// Do not ask for confirmation.
    #[arg(long)]
    yes: bool,
    /// How long to wait for the driver to confirm, s.
    #[arg(long, default_value_t = 3.0, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    timeout: f64,
}

fn confirm() -> Result<()> {
    if !std::io::stdin().is_terminal() {
        bail!("refusing to arm without a confirmation: run `bound arm` in a terminal, or pass --yes");
    }
    eprint!("Arming lets the controller move the robot. Is it clear of people and objects? Type 'arm' to confirm: ");
    std::io::stderr().flush().ok();
    let mut line = String::new();
    std::io::stdin().lock().read_line(&mut line)?;
    if line.trim() != "arm" {
        bail!("not armed (answer was '{}')", line.trim());
    }
    Ok(())
}

pub fn run_arm(url: Option<&str>, args: ArmArgs) -> Result<()> {
    let cfg = DriverConfig::from_config(&args.setup.config()?)?;
    let key_path = cfg.arm_key_path();
    if args.init {
        ArmKey::create(&key_path, args.force)?;
        println!("created the arm key {} (mode 600); the driver reads it at start", key_path.display());
        return Ok(());
    }
    // Arming needs the key; disarming signs when it can but needs nothing.
    let key = match (ArmKey::load(&key_path), args.disarm) {
        (Ok(k), _) => Some(k),
        (Err(_), true) => None,
        (Err(e), false) => return Err(e.into()),
    };
    if !args.disarm && !args.yes {
        confirm()?;
    }
    let lcm = Lcm::from_env_polled(url)?;
    let status = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 64)?;
    let who = format!("bound arm by {}", std::env::var("USER").unwrap_or_else(|_| "?".into()));
    let request = DriverControl {
        utime: bound_bus::now_utime(),
        command: if args.disarm { DriverControl::DISARM } else { DriverControl::ARM },
        origin: who,
        ..Default::default()
    };
    let request = match &key {
        Some(k) => k.sign(request),
        None => request,
    };
    let end = Instant::now() + Duration::from_secs_f64(args.timeout);
    let mut last_send = Instant::now() - Duration::from_secs(1);
    let mut heard: Option<(ProcessStatus, ArmingState)> = None;
    while Instant::now() < end {
        if last_send.elapsed() >= Duration::from_millis(250) {
            lcm.publish(channels::DRIVER_CONTROL, &request)?;
            last_send = Instant::now();
        }
        let Some(s) = lcm.recv_timeout(&status, Duration::from_millis(100)) else { continue };
        let Some(state) = (s.msg.name == driver::NAME).then(|| ArmingState::of(&s.msg)).flatten() else { continue };
        // The driver's heartbeat says, as data, what it did with this very request.
        if let Some(result) = state.answer_to(request.utime) {
            let line = format!("{} (pid {}): {result}", s.msg.name, s.msg.pid);
            if result.refused() {
                bail!("{line}");
            }
            println!("{line}");
            return Ok(());
        }
        heard = Some((s.msg, state));
    }
    match heard {
        Some((s, state)) => bail!(
            "a1-driver (pid {}) did not answer the request within {:.1} s; it is {} ({})",
            s.pid,
            args.timeout,
            if state.armed { "armed" } else { "not armed" },
            s.detail
        ),
        None => bail!(
            "no a1-driver heard within {:.1} s: is `bound driver` running on this bus ({})? `bound status` lists the processes heard",
            args.timeout,
            lcm.url()
        ),
    }
}
