//! The `sim` process: [`Sim`](crate::Sim) on LCM.
//!
//! Publishes `A1_STATE` and `SIM_TRUTH` every step and listens to
//! `A1_COMMAND` and `SIM_CONTROL`. Real time: steps follow the wall clock
//! with the latest command, damping when none came within the driver's
//! watchdog (`[driver] watchdog_ms`), as the real robot behind it; a step that starts more than one period late is
//! an overrun (counted, and the clock re-anchored). Lockstep: after
//! publishing the state of tick k the sim waits for the command answering
//! tick k (its `tick` field), up to `lockstep_timeout_s`; on a timeout it
//! goes on with the last command and counts it; a command announced lost
//! (`A1_COMMAND_LOST`, [`bound_bus::faults`]) the same, at once. A heartbeat goes to
//! `BOUND_STATUS` as soon as the sim listens, then twice a second.

use crate::Sim;
use bound_bus::{BusError, Lcm, Waited};
use bound_types::bound::{A1Command, ProcessStatus, SimControl};
use bound_types::{channels, HeartbeatClock};
use crossbeam_channel::Receiver;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Commands queued between the bus and the loop.
const COMMAND_QUEUE: usize = 256;

/// How the sim keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    RealTime,
    Lockstep,
}

/// What a run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunReport {
    pub steps: u64,
    pub overruns: u64,
    /// Real time: wall time lost to overruns (the clock re-anchors after each), s.
    pub overrun_lost_s: f64,
    pub lockstep_timeouts: u64,
    /// Lockstep: commands announced lost on the way (the last one stayed in force).
    pub lost_commands: u64,
    pub commands: u64,
    /// Real time: steps damped because no command came within the watchdog.
    pub watchdog_steps: u64,
    /// Real time: times the watchdog started damping.
    pub watchdog_trips: u64,
    pub wall_s: f64,
}

/// Options of one run of the process loop.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub clock: Clock,
    /// Stop after this many steps (`None`: until `stop` is set).
    pub max_steps: Option<u64>,
}

struct Loop<'a> {
    sim: Sim,
    lcm: &'a Lcm,
    commands: Receiver<bound_bus::Received<A1Command>>,
    lost_commands: Receiver<bound_bus::Received<A1Command>>,
    controls: Receiver<bound_bus::Received<SimControl>>,
    last: A1Command,
    /// Real time: when the last command arrived (the watchdog's clock).
    last_command_at: Instant,
    damping: A1Command,
    watchdog_damping: bool,
    paused: bool,
    report: RunReport,
    heartbeat: HeartbeatClock,
    clock: Clock,
}

impl Loop<'_> {
    fn publish(&mut self) -> Result<(), BusError> {
        let state = self.sim.state();
        self.lcm.publish(channels::A1_STATE, &state)?;
        self.lcm.publish(channels::SIM_TRUTH, &self.sim.truth())
    }

    /// Applies pending SIM_CONTROL messages; a reset republishes the state.
    fn controls(&mut self) -> Result<(), BusError> {
        self.lcm.pump();
        for c in self.controls.try_iter().map(|r| r.msg).collect::<Vec<_>>() {
            match c.command {
                SimControl::PAUSE => self.paused = true,
                SimControl::RESUME => self.paused = false,
                SimControl::RESET_STAND | SimControl::RESET_LIE => {
                    if self.sim.control(&c).is_ok() {
                        self.publish()?;
                    }
                }
                _ => {
                    let _ = self.sim.control(&c);
                }
            }
        }
        Ok(())
    }

    /// The command for the next step.
    fn next_command(&mut self, timeout: Duration) -> A1Command {
        match self.clock {
            Clock::RealTime => {
                if let Some(r) = self.commands.try_iter().last() {
                    self.report.commands += 1;
                    self.last = r.msg;
                    self.last_command_at = Instant::now();
                    self.watchdog_damping = false;
                }
                // As the robot behind the driver: silence from the controller means damping.
                let silent_ms = self.last_command_at.elapsed().as_secs_f64() * 1e3;
                if self.report.commands > 0 && silent_ms > self.sim.config().watchdog_ms {
                    if !self.watchdog_damping {
                        self.watchdog_damping = true;
                        self.report.watchdog_trips += 1;
                        eprintln!("sim: no A1_COMMAND for {silent_ms:.0} ms: damping until commands return");
                    }
                    self.report.watchdog_steps += 1;
                    return self.damping.clone();
                }
            }
            Clock::Lockstep => {
                let want = self.sim.tick();
                // A lost command means what it does in real time: the last one stays.
                match self.lcm.recv_until_or_lost(&self.commands, &self.lost_commands, timeout, |c| c.tick == want) {
                    Waited::Got(r) => {
                        self.report.commands += 1;
                        self.last = r.msg;
                    }
                    Waited::Lost(_) => self.report.lost_commands += 1,
                    Waited::TimedOut => self.report.lockstep_timeouts += 1,
                }
            }
        }
        self.last.clone()
    }

    fn heartbeat(&mut self) -> Result<(), BusError> {
        let Some(hz) = self.heartbeat.due(self.report.steps) else { return Ok(()) };
        let stats = &self.sim.stats;
        let counters = [
            ("steps", self.report.steps as i64),
            ("commands", self.report.commands as i64),
            ("lockstep_timeouts", self.report.lockstep_timeouts as i64),
            ("lost_commands", self.report.lost_commands as i64),
            ("watchdog_steps", self.report.watchdog_steps as i64),
            ("watchdog_trips", self.report.watchdog_trips as i64),
            // Real time: wall time lost to overruns so far, ms (the loop keeps 1 kHz apart from it).
            ("overrun_lost_ms", (self.report.overrun_lost_s * 1e3).round() as i64),
            ("bad_commands", stats.bad_commands as i64),
            ("clamped_torques", stats.clamped_torques as i64),
            (
                "command_decode_errors",
                self.lcm.stats().channels.get(channels::A1_COMMAND).map_or(0, |c| c.decode_errors as i64),
            ),
        ];
        let detail = format!(
            "{}{}",
            if self.clock == Clock::Lockstep { "lockstep" } else { "real time" },
            if self.paused { ", paused" } else { "" }
        );
        let state = if self.paused { ProcessStatus::DEGRADED } else { ProcessStatus::RUNNING };
        let status = ProcessStatus::heartbeat("sim", state, detail, hz, self.report.overruns as i64, &counters);
        self.lcm.publish(channels::BOUND_STATUS, &status)
    }
}

/// The real-time clock of the loop: one step per `period` of wall time. A step that ends
/// more than one period past its deadline is an overrun: it is counted, the time lost is
/// added up, and the clock re-anchors at now instead of catching up in a burst of steps.
#[derive(Debug, Clone, Copy)]
struct Pacer {
    period: Duration,
    /// When the step just taken was due to end.
    deadline: Instant,
}

impl Pacer {
    /// After a step that ended at `now`: how long to sleep before the next, if at all.
    fn after_step(&mut self, now: Instant, report: &mut RunReport) -> Option<Duration> {
        self.deadline += self.period;
        if now > self.deadline + self.period {
            report.overruns += 1;
            report.overrun_lost_s += (now - self.deadline).as_secs_f64();
            self.deadline = now;
            return None;
        }
        self.deadline.checked_duration_since(now)
    }
}

/// Runs the sim on the bus until `stop` is set or `max_steps` are done.
pub fn run(sim: Sim, lcm: &Lcm, options: &RunOptions, stop: &AtomicBool) -> Result<RunReport, BusError> {
    let dt = Duration::from_secs_f64(sim.config().dt_s);
    let timeout = Duration::from_secs_f64(sim.config().lockstep_timeout_s);
    let mut l = Loop {
        commands: lcm.subscribe::<A1Command>(channels::A1_COMMAND, COMMAND_QUEUE)?,
        lost_commands: lcm.subscribe_lost::<A1Command>(channels::A1_COMMAND, COMMAND_QUEUE)?,
        controls: lcm.subscribe::<SimControl>(channels::SIM_CONTROL, 64)?,
        sim,
        lcm,
        last: A1Command { mode: A1Command::MODE_DAMPING, ..Default::default() },
        last_command_at: Instant::now(),
        damping: A1Command { mode: A1Command::MODE_DAMPING, ..Default::default() },
        watchdog_damping: false,
        paused: false,
        report: RunReport::default(),
        heartbeat: HeartbeatClock::due_now(),
        clock: options.clock,
    };
    let start = Instant::now();
    let mut pacer = Pacer { period: dt, deadline: start };
    l.publish()?;
    while !stop.load(Ordering::Relaxed) && options.max_steps.is_none_or(|m| l.report.steps < m) {
        l.controls()?;
        l.heartbeat()?;
        if l.paused {
            std::thread::sleep(Duration::from_millis(1));
            pacer.deadline = Instant::now();
            continue;
        }
        let cmd = l.next_command(timeout);
        l.sim.step(&cmd);
        l.report.steps += 1;
        l.publish()?;
        if l.clock == Clock::RealTime {
            if let Some(wait) = pacer.after_step(Instant::now(), &mut l.report) {
                std::thread::sleep(wait);
            }
        }
    }
    l.report.wall_s = start.elapsed().as_secs_f64();
    Ok(l.report)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    #[test]
    fn on_time_steps_sleep_to_their_deadline_and_count_nothing() {
        let t0 = Instant::now();
        let mut p = Pacer { period: MS, deadline: t0 };
        let mut r = RunReport::default();
        assert_eq!(p.after_step(t0 + MS / 4, &mut r), Some(MS * 3 / 4));
        // A step a little late (under one period) sleeps less, and the clock keeps its grid.
        assert_eq!(p.after_step(t0 + MS * 2 + MS / 2, &mut r), None);
        assert_eq!(p.after_step(t0 + MS * 2 + MS / 2, &mut r), Some(MS / 2));
        assert_eq!((r.overruns, r.overrun_lost_s), (0, 0.0));
    }

    #[test]
    fn a_stalled_step_is_an_overrun_that_re_anchors_the_clock() {
        let t0 = Instant::now();
        let mut p = Pacer { period: MS, deadline: t0 };
        let mut r = RunReport::default();
        // The step due at 1 ms ends at 31 ms: 30 ms lost, no burst of catch-up steps after it.
        assert_eq!(p.after_step(t0 + MS * 31, &mut r), None);
        assert_eq!(r.overruns, 1);
        assert!((r.overrun_lost_s - 0.030).abs() < 1e-9, "{r:?}");
        assert_eq!(p.after_step(t0 + MS * 31, &mut r), Some(MS));
        // Two stalls add up.
        assert_eq!(p.after_step(t0 + MS * 40, &mut r), None);
        assert_eq!(r.overruns, 2);
        assert!((r.overrun_lost_s - 0.037).abs() < 1e-9, "{r:?}");
    }
}
