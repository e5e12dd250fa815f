//! The `a1-driver`: `A1_COMMAND` in, the robot's LowCmd out every cycle;
//! each valid LowState back out as `A1_STATE` (source "a1").
//!
//! [`Driver`] is the pure core (datagrams and messages in, datagrams and
//! messages out, time passed in), so every rule is testable without a
//! robot or a socket; [`run`] is the fixed-rate loop around it: at each
//! cycle it takes the newest command, sends one LowCmd, then waits for the
//! reply until the next cycle, publishing each valid state as it arrives.

use crate::config::DriverConfig;
use crate::protocol::{FrameError, LowCmd, LowState, MOTORS};
use crate::safety::{Output, Safety};
use bound_bus::{BusError, Lcm, Waited};
use bound_model::Robot;
use bound_types::bound::{A1Command, A1State, DriverControl, ProcessStatus};
use bound_types::{channels, HeartbeatClock};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `source` of the states the driver publishes.
pub const SOURCE: &str = "a1";
/// Process name on BOUND_STATUS.
pub const NAME: &str = "a1-driver";

/// Counters of the driver (published in its heartbeat).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DriverCounters {
    pub commands_sent: u64,
    pub states: u64,
    pub crc_errors: u64,
    pub bad_length: u64,
    /// Cycles whose command got no reply before the next one was sent.
    pub lost_replies: u64,
    /// Cycles whose newest A1_COMMAND answered a state older than the newest one published.
    pub late_commands: u64,
    /// Lockstep: commands announced lost on the bus (the last one stayed in force).
    pub lost_commands: u64,
    pub overruns: u64,
    pub bus_commands: u64,
    /// Lockstep: states whose answer did not come within the timeout (damped).
    pub lockstep_timeouts: u64,
}

pub use crate::arm_auth::{ArmGate, ArmKey, Verdict};
use crate::arming::{self, ControlResult, ROBOT_SILENT_MS};

/// The request's name for the driver's log.
fn kind_of(c: &DriverControl) -> &'static str {
    if c.command == DriverControl::ARM {
        "ARM"
    } else {
        "DISARM"
    }
}

/// The driver's core.
pub struct Driver {
    pub safety: Safety,
    /// Tick of the next state: states count from 0, +1 per valid reply.
    tick: i64,
    latest: Option<(A1Command, i64)>,
    replied: bool,
    last_output: Output,
    /// States carry the robot's clock (LowState tick, µs) instead of the driver's.
    pub robot_clock: bool,
    pub counters: DriverCounters,
    /// Who may arm it over the bus.
    arm: ArmGate,
    /// When the last valid reply came, on the driver's clock (µs).
    last_reply_us: Option<i64>,
    /// The last DRIVER_CONTROL handled: its utime and what was done with it.
    last_control: Option<(i64, ControlResult)>,
    /// ARM requests refused because the robot was silent.
    refused_no_robot: u64,
}

impl Driver {
    pub fn new(cfg: DriverConfig, robot: &Robot, armed: bool) -> Driver {
        let mut safety = Safety::new(cfg, robot);
        if armed {
            safety.arm();
        }
        Driver {
            safety,
            tick: 0,
            latest: None,
            replied: true,
            last_output: Output::NoCommand,
            robot_clock: false,
            counters: DriverCounters::default(),
            arm: ArmGate::new(None),
            last_reply_us: None,
            last_control: None,
            refused_no_robot: 0,
        }
    }

    /// An `A1_COMMAND` from the bus, received at `now_us`.
    pub fn on_command(&mut self, c: A1Command, now_us: i64) {
        self.counters.bus_commands += 1;
        self.latest = Some((c, now_us));
    }

    /// Forgets the latest command: until a new one comes, damping.
    pub fn forget_command(&mut self) {
        self.latest = None;
    }

    /// This driver taking ARM requests signed with `key` (none: nothing arms it over the bus).
    pub fn with_arm_key(mut self, key: Option<ArmKey>) -> Driver {
        self.arm = ArmGate::new(key);
        self
    }

    /// A `DRIVER_CONTROL` request received when the wall clock read `now_utime` (and the
    /// driver's clock `now_us`): DISARM always; ARM only while the robot replies
    /// ([`crate::arming`]), and only signed and fresh ([`crate::arm_auth`]). What was done
    /// goes into the heartbeat.
    pub fn on_control(&mut self, c: &DriverControl, now_utime: i64, now_us: i64) -> Option<ControlResult> {
        let result = match c.command {
            DriverControl::ARM => match self.robot_silent_ms(now_us) {
                Some(silent_ms) => {
                    self.refused_no_robot += 1;
                    ControlResult::RefusedNoRobot { silent_ms }
                }
                None => match self.arm.check(c, now_utime) {
                    Verdict::Arm => {
                        self.safety.arm();
                        ControlResult::Armed
                    }
                    Verdict::Repeat => ControlResult::Repeat,
                    Verdict::Refuse(why) => ControlResult::from_refusal(why),
                },
            },
            DriverControl::DISARM => {
                self.safety.disarm();
                ControlResult::Disarmed
            }
            _ => return None,
        };
        // A repeat leaves the answer the request got the first time.
        if result != ControlResult::Repeat {
            self.last_control = Some((c.utime, result));
        }
        Some(result)
    }

    /// `None` while the robot replies (a valid reply within [`ROBOT_SILENT_MS`] of
    /// `now_us`); else how long it has been silent, ms (-1: it never replied).
    pub fn robot_silent_ms(&self, now_us: i64) -> Option<i64> {
        match self.last_reply_us {
            None => Some(-1),
            Some(t) if (now_us - t) as f64 * 1e-3 > ROBOT_SILENT_MS => Some((now_us - t) / 1000),
            Some(_) => None,
        }
    }

    /// ARM requests refused (unsigned, wrong key, no key here) and replayed (old or stale).
    pub fn arm_refusals(&self) -> (u64, u64) {
        (self.arm.refused, self.arm.replayed)
    }

    /// A datagram from the robot at `now_us`: the state to publish, or why it was dropped.
    pub fn on_datagram(&mut self, bytes: &[u8], now_us: i64) -> Result<A1State, FrameError> {
        let low = LowState::decode(bytes).inspect_err(|e| match e {
            FrameError::Length { .. } => self.counters.bad_length += 1,
            FrameError::Crc { .. } => self.counters.crc_errors += 1,
        })?;
        self.safety.observe(&low);
        self.replied = true;
        self.last_reply_us = Some(now_us);
        self.counters.states += 1;
        let utime = if self.robot_clock { i64::from(low.tick_us) } else { now_us };
        let state = a1_state(&low, self.tick, utime);
        self.tick += 1;
        Ok(state)
    }

    /// The LowCmd datagram of the cycle starting at `now_us`.
    pub fn cycle(&mut self, now_us: i64) -> [u8; crate::protocol::cmd::LEN] {
        if !self.replied {
            self.counters.lost_replies += 1;
        }
        if let Some((c, _)) = &self.latest {
            if self.counters.states > 0 && c.tick < self.tick - 1 {
                self.counters.late_commands += 1;
            }
        }
        let (motors, why) = self.safety.output(now_us, self.latest.as_ref().map(|(c, t)| (c, *t)));
        self.last_output = why;
        self.replied = false;
        self.counters.commands_sent += 1;
        LowCmd { motors, ..Default::default() }.encode()
    }

    /// The LowCmd a stopping driver leaves the robot with: damping, armed or not
    /// (what the robot does when commands stop is undocumented, so the last
    /// command it gets must be a safe one).
    pub fn farewell(&mut self) -> [u8; crate::protocol::cmd::LEN] {
        self.counters.commands_sent += 1;
        LowCmd { motors: self.safety.damping_motors(), ..Default::default() }.encode()
    }

    /// What the motors got in the last cycle.
    pub fn last_output(&self) -> Output {
        self.last_output
    }

    /// One line for the heartbeat's `detail`.
    pub fn detail(&self) -> String {
        let arming = match (self.safety.armed(), self.safety.trip()) {
            (true, _) => "armed".to_string(),
            (false, Some(t)) => format!("disarmed after {t}"),
            (false, None) if self.arm.has_key() => "disarmed (bound arm to arm)".to_string(),
            (false, None) => "disarmed (no arm key: `bound arm --init`, then restart the driver)".to_string(),
        };
        format!("{arming}; output {:?}", self.last_output)
    }

    /// The heartbeat at `now_us` (the driver's clock).
    pub fn status(&self, loop_hz: f64, now_us: i64) -> ProcessStatus {
        let silent_ms = self.robot_silent_ms(now_us);
        let (c, s) = (&self.counters, &self.safety.counters);
        let counters = [
            ("commands_sent", c.commands_sent as i64),
            ("states", c.states as i64),
            ("crc_errors", c.crc_errors as i64),
            ("bad_length", c.bad_length as i64),
            ("lost_replies", c.lost_replies as i64),
            ("late_commands", c.late_commands as i64),
            ("lost_commands", c.lost_commands as i64),
            ("bus_commands", c.bus_commands as i64),
            ("lockstep_timeouts", c.lockstep_timeouts as i64),
            ("watchdog_cycles", s.watchdog_cycles as i64),
            ("clamped_torques", s.clamped_torques as i64),
            ("clamped_positions", s.clamped_positions as i64),
            ("bad_commands", s.bad_commands as i64),
            ("trips", s.trips as i64),
            ("refused_arms", self.arm.refused as i64),
            ("replayed_arms", self.arm.replayed as i64),
            (arming::REFUSED_NO_ROBOT, self.refused_no_robot as i64),
            (arming::ARMED, i64::from(self.safety.armed())),
            (arming::ROBOT_LINK, i64::from(silent_ms.is_none())),
            (arming::CONTROL_UTIME, self.last_control.map_or(0, |(u, _)| u)),
            (arming::CONTROL_RESULT, self.last_control.map_or(0, |(_, r)| r.code())),
        ];
        let silent = silent_ms.is_some();
        let state =
            if silent || self.safety.trip().is_some() { ProcessStatus::DEGRADED } else { ProcessStatus::RUNNING };
        let mut detail = self.detail();
        match silent_ms {
            Some(-1) => detail = format!("no reply from the robot yet; {detail}"),
            Some(ms) => detail = format!("no reply from the robot for {ms} ms; {detail}"),
            None => {}
        }
        ProcessStatus::heartbeat(NAME, state, detail, loop_hz, c.overruns as i64, &counters)
    }
}

/// The bus message of a robot state.
pub fn a1_state(low: &LowState, tick: i64, utime: i64) -> A1State {
    let m = &low.motors;
    A1State {
        utime,
        tick,
        source: SOURCE.to_string(),
        q: std::array::from_fn(|i| m[i].q_rad),
        dq: std::array::from_fn(|i| m[i].dq_radps),
        tau_est: std::array::from_fn(|i| m[i].tau_est_nm),
        quat: low.imu.quaternion,
        gyro: low.imu.gyroscope_radps,
        accel: low.imu.accelerometer_mps2,
        foot_force: low.foot_force,
    }
}

const _: () = assert!(MOTORS == bound_model::NUM_JOINTS);

/// Tells the operator (on stderr, the driver's log) when the output changes
/// for a safety reason, and when it comes back.
fn report_change(driver: &Driver, before: Output, now_us: i64) {
    let now = driver.last_output();
    let t = now_us as f64 * 1e-6;
    match (before, now) {
        (a, b) if a == b => {}
        (_, Output::Watchdog) => eprintln!("a1-driver: {t:.3} s: no A1_COMMAND for the watchdog time: damping"),
        (_, Output::Tripped) => eprintln!("a1-driver: {t:.3} s: {}: damping, disarmed", driver.detail()),
        (_, Output::BadCommand) => {
            eprintln!("a1-driver: {t:.3} s: bad A1_COMMAND (non-finite or unknown mode): damping")
        }
        (Output::Watchdog, b) => eprintln!("a1-driver: {t:.3} s: commands are back ({b:?})"),
        _ => {}
    }
}

/// Lockstep: waits for the `A1_COMMAND` answering `tick`; false on a timeout.
/// A command announced lost (`A1_COMMAND_LOST`) leaves the last one in
/// force, as in real time.
fn wait_for_answer(
    driver: &mut Driver,
    lcm: &Lcm,
    commands: &Commands,
    tick: i64,
    robot_us: i64,
    timeout: Duration,
) -> bool {
    match lcm.recv_until_or_lost(&commands.0, &commands.1, timeout, |c| c.tick == tick) {
        Waited::Got(c) => driver.on_command(c.msg, robot_us),
        Waited::Lost(_) => driver.counters.lost_commands += 1,
        Waited::TimedOut => return false,
    }
    true
}

/// The `A1_COMMAND` subscription and its loss notices.
type Commands = (
    crossbeam_channel::Receiver<bound_bus::Received<A1Command>>,
    crossbeam_channel::Receiver<bound_bus::Received<A1Command>>,
);

/// Takes the robot's replies until `until` (or the first valid one when
/// `first_only`), publishing each valid state; returns the last one's tick
/// and utime.
fn receive(
    driver: &mut Driver,
    socket: &UdpSocket,
    lcm: &Lcm,
    buf: &mut [u8],
    until: Instant,
    first_only: bool,
    now_us: &dyn Fn() -> i64,
) -> Result<Option<(i64, i64)>, BusError> {
    let mut published = None;
    while let Some(left) = until.checked_duration_since(Instant::now()).filter(|d| !d.is_zero()) {
        if !crate::wait::readable(socket, left) {
            break;
        }
        match socket.recv(buf) {
            Ok(n) => {
                if let Ok(state) = driver.on_datagram(&buf[..n], now_us()) {
                    lcm.publish(channels::A1_STATE, &state)?;
                    published = Some((state.tick, state.utime));
                    if first_only {
                        break;
                    }
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => continue,
            // ECONNREFUSED from an earlier send to a closed port: nothing to read yet.
            Err(_) => std::thread::sleep(left.min(Duration::from_micros(200))),
        }
    }
    Ok(published)
}

/// Where the driver talks to the robot.
#[derive(Debug, Clone)]
pub struct Endpoints {
    pub robot: SocketAddr,
    pub bind: SocketAddr,
}

/// Opens the socket: bound to `bind`, connected to the robot (as the SDK does).
pub fn open(e: &Endpoints) -> std::io::Result<UdpSocket> {
    let s = UdpSocket::bind(e.bind)?;
    s.connect(e.robot)?;
    s.set_nonblocking(true)?;
    Ok(s)
}

/// How the driver paces its cycles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// A command every `1 / rate_hz` s by the wall clock (the robot's way).
    RealTime,
    /// For simulation runs over the protocol (with `a1-fake --lockstep`): the
    /// next command goes out once the `A1_COMMAND` answering the last state
    /// has come (or `timeout` passed: then the watchdog damps), and states
    /// carry the robot's own clock (LowState tick) as utime.
    Lockstep { timeout: Duration },
}

/// Runs the driver until `stop` is set; `max_cycles` bounds it for tests.
pub fn run(
    mut driver: Driver,
    cfg: &DriverConfig,
    socket: &UdpSocket,
    lcm: &Lcm,
    pacing: Pacing,
    stop: &AtomicBool,
) -> Result<DriverCounters, BusError> {
    let commands: Commands = (
        lcm.subscribe::<A1Command>(channels::A1_COMMAND, 64)?,
        lcm.subscribe_lost::<A1Command>(channels::A1_COMMAND, 64)?,
    );
    let controls = lcm.subscribe::<DriverControl>(channels::DRIVER_CONTROL, 16)?;
    let period = Duration::from_secs_f64(1.0 / cfg.rate_hz);
    let clock = Instant::now();
    let now_us = || clock.elapsed().as_micros() as i64;
    let mut deadline = clock;
    let mut heartbeat = HeartbeatClock::due_now();
    let mut buf = [0u8; 2048];
    let lockstep = matches!(pacing, Pacing::Lockstep { .. });
    driver.robot_clock = lockstep;
    // Lockstep keeps the safety layer on the robot's clock (a stall of this
    // machine is not silence of the controller); a command that does not come
    // within the lockstep timeout is forgotten, which damps.
    let mut robot_us = 0i64;
    while !stop.load(Ordering::Relaxed) {
        lcm.pump();
        for c in controls.try_iter() {
            match driver.on_control(&c.msg, bound_bus::now_utime(), now_us()) {
                Some(r @ ControlResult::Armed) => eprintln!("a1-driver: {r} by '{}'", c.msg.origin),
                Some(ControlResult::Repeat) | None => {}
                Some(r) => eprintln!("a1-driver: {} from '{}': {r}", kind_of(&c.msg), c.msg.origin),
            }
        }
        if let Some(c) = commands.0.try_iter().last() {
            driver.on_command(c.msg, if lockstep { robot_us } else { now_us() });
        }
        let before = driver.last_output();
        let t = if lockstep { robot_us } else { now_us() };
        // A failed send (robot unreachable) shows as lost replies; the loop goes on.
        let _ = socket.send(&driver.cycle(t));
        report_change(&driver, before, t);
        let reply_by = match pacing {
            Pacing::RealTime => {
                deadline += period;
                let now = Instant::now();
                if now > deadline + period {
                    driver.counters.overruns += 1;
                    deadline = now;
                }
                deadline
            }
            Pacing::Lockstep { timeout } => Instant::now() + timeout,
        };
        let published = receive(&mut driver, socket, lcm, &mut buf, reply_by, lockstep, &now_us)?;
        if let (Pacing::Lockstep { timeout }, Some((tick, utime))) = (pacing, published) {
            robot_us = utime;
            if !wait_for_answer(&mut driver, lcm, &commands, tick, robot_us, timeout) {
                driver.counters.lockstep_timeouts += 1;
                driver.forget_command();
            }
        }
        if let Some(hz) = heartbeat.due(driver.counters.states) {
            lcm.publish(channels::BOUND_STATUS, &driver.status(hz, now_us()))?;
        }
    }
    // Leave the robot damping: a few cycles of it, so it is not lost with one datagram.
    for _ in 0..FAREWELL_CYCLES {
        let _ = socket.send(&driver.farewell());
        std::thread::sleep(period);
    }
    Ok(driver.counters)
}

/// Damping commands a stopping driver sends (at its rate) before it exits.
pub const FAREWELL_CYCLES: usize = 20;
