//! The `wbc` process: [`Wbc`](crate::Wbc) on LCM, driven by `A1_STATE`.
//!
//! On every state it answers with `A1_COMMAND` (tagged with the state's
//! tick) and `STATE_ESTIMATE`. Real time: it uses the latest `LEG_PLAN` and
//! `USER_COMMAND`. Lockstep: before answering tick k it waits (bounded) for
//! the `USER_COMMAND` stamped with the state's utime and for the plan the
//! planner made from the last even tick before k, exactly the data the
//! in-process loop uses, so a lockstep run over LCM equals one in process.
//! A state, plan or command announced lost (`<CHANNEL>_LOST`,
//! [`bound_bus::faults`]) means there what it means in real time: a lost
//! state is not answered (wbc announces its command and estimate lost), a
//! lost plan or command leaves the last one in force. A duplicate or
//! overtaken state is not answered twice.

use crate::Wbc;
use bound_bus::stamped::Stamped;
use bound_bus::{BusError, Lcm, Received, Waited};
use bound_planner::PlanSchedule;
use bound_types::bound::{A1Command, A1State, LegPlan, ProcessStatus, StateEstimate, UserCommand};
use bound_types::{channels, HeartbeatClock};
use crossbeam_channel::Receiver;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What a run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunReport {
    pub states: u64,
    pub lockstep_timeouts: u64,
    /// Real time: states passed over because a newer one was already queued.
    pub skipped_states: u64,
    /// States not answered because one of that tick (or a newer) already was: duplicates, late ones.
    pub repeated_states: u64,
    /// Lockstep: states and plans announced lost on the way.
    pub lost_states: u64,
    pub lost_plans: u64,
}

/// The subscriptions of the loop; the `lost_*` ones are the loss notices
/// (`<CHANNEL>_LOST`, [`bound_bus::faults`]) that only lockstep reads.
struct Inputs {
    states: Receiver<Received<A1State>>,
    plans: Receiver<Received<LegPlan>>,
    commands: Receiver<Received<UserCommand>>,
    lost_states: Receiver<Received<A1State>>,
    lost_plans: Receiver<Received<LegPlan>>,
    lost_commands: Receiver<Received<UserCommand>>,
}

impl Inputs {
    fn new(lcm: &Lcm) -> Result<Inputs, BusError> {
        Ok(Inputs {
            states: lcm.subscribe(channels::A1_STATE, QUEUE)?,
            plans: lcm.subscribe(channels::LEG_PLAN, QUEUE)?,
            commands: lcm.subscribe(channels::USER_COMMAND, QUEUE)?,
            lost_states: lcm.subscribe_lost(channels::A1_STATE, QUEUE)?,
            lost_plans: lcm.subscribe_lost(channels::LEG_PLAN, QUEUE)?,
            lost_commands: lcm.subscribe_lost(channels::USER_COMMAND, QUEUE)?,
        })
    }
}

/// Queue of each subscription.
const QUEUE: usize = 256;
/// How long the loop waits for a state before it looks at its stop flag (and, in
/// real time, at how long the source has been silent) again.
const STATE_POLL: Duration = Duration::from_millis(10);

/// The newest plan by tick among `incoming` and `current` (a duplicate or a
/// late plan does not replace a newer one; a source that restarted its ticks does).
fn newest_plan(current: Option<LegPlan>, incoming: impl Iterator<Item = LegPlan>) -> Option<LegPlan> {
    incoming.fold(current, |cur, p| match &cur {
        Some(c) if p.tick < c.tick && c.tick - p.tick < RESTART_TICKS => cur,
        _ => Some(p),
    })
}

/// Ticks back beyond which an older tick is a restarted source, not a late message.
const RESTART_TICKS: i64 = 500;

/// Runs the controller on the bus until `stop` is set.
pub fn run(
    mut wbc: Wbc,
    schedule: PlanSchedule,
    lcm: &Lcm,
    lockstep: bool,
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<RunReport, BusError> {
    let inputs = Inputs::new(lcm)?;
    let (mut plan, mut user): (Option<LegPlan>, Option<UserCommand>) = (None, None);
    let mut recent = Stamped::new(|c: &UserCommand| c.utime);
    // Lockstep: the newest plan tick announced lost (the plan before it stays in force).
    let mut lost_plan_tick = i64::MIN;
    let mut report = RunReport::default();
    let mut heartbeat = HeartbeatClock::new();
    let source_lost = Duration::from_secs_f64(wbc.config().source_lost_ms * 1e-3);
    let mut source_silent = false;
    // The longest wait between two states in this heartbeat period (loop jitter), µs.
    let (mut last_state_at, mut max_gap_us) = (None::<Instant>, 0i64);
    while !stop.load(Ordering::Relaxed) {
        let mut s = if lockstep {
            match lcm.recv_until_or_lost(&inputs.states, &inputs.lost_states, STATE_POLL, |_| true) {
                Waited::Got(s) => s.msg,
                Waited::Lost(s) => {
                    // In real time wbc would not answer: the robot keeps the last command, the planner
                    // gets no estimate. Say so, so neither waits for what will not come.
                    report.lost_states += 1;
                    lcm.publish_lost(
                        channels::A1_COMMAND,
                        &A1Command { utime: s.msg.utime, tick: s.msg.tick, ..Default::default() },
                    )?;
                    lcm.publish_lost(
                        channels::STATE_ESTIMATE,
                        &StateEstimate { utime: s.msg.utime, tick: s.msg.tick, ..Default::default() },
                    )?;
                    continue;
                }
                Waited::TimedOut => continue,
            }
        } else {
            let Some(s) = lcm.recv_timeout(&inputs.states, STATE_POLL) else {
                let silent = last_state_at.is_some_and(|t| t.elapsed() >= source_lost);
                if silent && !source_silent {
                    source_silent = true;
                    wbc.source_lost();
                    eprintln!(
                        "wbc: no A1_STATE for {} ms: damping; bounding again needs a new request",
                        source_lost.as_millis()
                    );
                    // Said at once, not at the next heartbeat: the source may be back before it.
                    publish_status(lcm, &wbc, &report, 0.0, true, max_gap_us)?;
                }
                if let Some(hz) = heartbeat.due(report.states) {
                    publish_status(lcm, &wbc, &report, hz, source_silent, std::mem::take(&mut max_gap_us))?;
                }
                continue;
            };
            source_silent = false;
            s.msg
        };
        let now = Instant::now();
        if let Some(t) = last_state_at.replace(now) {
            max_gap_us = max_gap_us.max((now - t).as_micros() as i64);
        }
        if !lockstep {
            // Behind (the machine stalled): answer the newest state, not a backlog of old ones.
            lcm.pump();
            for newer in inputs.states.try_iter() {
                report.skipped_states += 1;
                s = newer.msg;
            }
        }
        if wbc.is_repeat(&s) {
            // A duplicate, or a late state overtaken by a newer one: already answered.
            report.repeated_states += 1;
            continue;
        }
        report.states += 1;
        if lockstep {
            // The command of this state's time exactly (the operator may send ahead).
            let (found, timed_out) = recent.at(lcm, &inputs.commands, Some(&inputs.lost_commands), s.utime, timeout);
            report.lockstep_timeouts += u64::from(timed_out);
            if found.is_some() {
                user = found;
            }
            if let Some(want) = schedule.plan_for_state(s.tick) {
                // Every plan that arrives is taken (the newest kept); a plan announced lost means, as
                // in real time, going on with the last one (until it is stale).
                let arrived = lcm.wait_until(
                    || {
                        plan = newest_plan(plan.take(), inputs.plans.try_iter().map(|p| p.msg));
                        for l in inputs.lost_plans.try_iter() {
                            report.lost_plans += 1;
                            lost_plan_tick = lost_plan_tick.max(l.msg.tick);
                        }
                        plan.as_ref().is_some_and(|p| p.tick >= want) || lost_plan_tick >= want
                    },
                    timeout,
                );
                report.lockstep_timeouts += u64::from(!arrived);
            }
        } else {
            lcm.pump();
            if let Some(c) = inputs.commands.try_iter().last() {
                user = Some(c.msg);
            }
            plan = newest_plan(plan, inputs.plans.try_iter().map(|p| p.msg));
        }
        let u = user.clone().unwrap_or(UserCommand { mode: UserCommand::MODE_DAMPING, ..Default::default() });
        let (command, estimate) = wbc.step(&s, plan.as_ref(), &u);
        lcm.publish(channels::A1_COMMAND, &command)?;
        lcm.publish(channels::STATE_ESTIMATE, &estimate)?;
        if let Some(loop_hz) = heartbeat.due(report.states) {
            publish_status(lcm, &wbc, &report, loop_hz, false, std::mem::take(&mut max_gap_us))?;
        }
    }
    Ok(report)
}

/// wbc's heartbeat: its mode (or that the source is silent) and its counters.
fn publish_status(
    lcm: &Lcm,
    wbc: &Wbc,
    report: &RunReport,
    loop_hz: f64,
    source_silent: bool,
    max_gap_us: i64,
) -> Result<(), BusError> {
    let st = &wbc.stats;
    let counters = [
        ("states", report.states as i64),
        ("lockstep_timeouts", report.lockstep_timeouts as i64),
        ("skipped_states", report.skipped_states as i64),
        ("repeated_states", report.repeated_states as i64),
        ("lost_states", report.lost_states as i64),
        ("lost_plans", report.lost_plans as i64),
        ("bad_states", st.bad_states as i64),
        ("stale_plans", st.stale_plans as i64),
        ("planner_losses", st.planner_losses as i64),
        ("source_losses", st.source_losses as i64),
        ("source_changes", st.source_changes as i64),
        ("missed_states", st.missed_states as i64),
        ("rejected_commands", st.rejected_commands as i64),
        ("max_state_gap_us", max_gap_us),
    ];
    let mode = format!("{:?}", wbc.mode()).split([' ', '{']).next().unwrap_or("").to_string();
    let detail = match (source_silent, wbc.bound_latched()) {
        (true, _) => format!("{mode}; no A1_STATE"),
        (false, true) => format!("{mode}; bound again on a new request"),
        (false, false) => mode,
    };
    let state = if source_silent { ProcessStatus::DEGRADED } else { ProcessStatus::RUNNING };
    let status = ProcessStatus::heartbeat("wbc", state, detail, loop_hz, 0, &counters);
    lcm.publish(channels::BOUND_STATUS, &status)
}
