//! The `wbc` process: [`Wbc`](crate::Wbc) on LCM, driven by `A1_STATE`.
//!
//! On every state it answers with `A1_COMMAND` (tagged with the state's
//! tick) and `STATE_ESTIMATE`. Real time: it uses the latest `LEG_PLAN` and
//! `USER_COMMAND`. Lockstep: before answering tick k it waits (bounded) for
//! the `USER_COMMAND` stamped with the state's utime and for the plan the
//! planner made from the last even tick before k, exactly the data the
//! in-process loop uses, so a lockstep run over LCM equals one in process.

use crate::Wbc;
use bound_bus::stamped::Stamped;
use bound_bus::{BusError, Lcm, Received};
use bound_planner::PlanSchedule;
use bound_types::bound::{A1State, LegPlan, ProcessStatus, UserCommand};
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
}

/// Waits until `pick` finds what it wants among the messages of `rx` (keeping
/// the newest in `latest`), or `timeout` passes; returns whether it was found.
fn wait_for<T: Clone>(
    lcm: &Lcm,
    rx: &Receiver<Received<T>>,
    latest: &mut Option<T>,
    timeout: Duration,
    want: impl Fn(&T) -> bool,
) -> bool {
    if latest.as_ref().is_some_and(&want) {
        return true;
    }
    let end = Instant::now() + timeout;
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        match lcm.recv_timeout(rx, left).ok_or(()) {
            Ok(r) => {
                let hit = want(&r.msg);
                *latest = Some(r.msg);
                if hit {
                    return true;
                }
            }
            Err(_) => break,
        }
    }
    false
}

/// Runs the controller on the bus until `stop` is set.
pub fn run(
    mut wbc: Wbc,
    schedule: PlanSchedule,
    lcm: &Lcm,
    lockstep: bool,
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<RunReport, BusError> {
    let states = lcm.subscribe::<A1State>(channels::A1_STATE, 256)?;
    let plans = lcm.subscribe::<LegPlan>(channels::LEG_PLAN, 256)?;
    let commands = lcm.subscribe::<UserCommand>(channels::USER_COMMAND, 256)?;
    let (mut plan, mut user): (Option<LegPlan>, Option<UserCommand>) = (None, None);
    let mut recent = Stamped::new(|c: &UserCommand| c.utime);
    let mut report = RunReport::default();
    let mut heartbeat = HeartbeatClock::new();
    // The longest wait between two states in this heartbeat period (loop jitter), µs.
    let (mut last_state_at, mut max_gap_us) = (None::<Instant>, 0i64);
    while !stop.load(Ordering::Relaxed) {
        let Some(s) = lcm.recv_timeout(&states, Duration::from_millis(50)) else {
            continue;
        };
        let mut s = s.msg;
        let now = Instant::now();
        if let Some(t) = last_state_at.replace(now) {
            max_gap_us = max_gap_us.max((now - t).as_micros() as i64);
        }
        if !lockstep {
            // Behind (the machine stalled): answer the newest state, not a backlog of old ones.
            lcm.pump();
            for newer in states.try_iter() {
                report.skipped_states += 1;
                s = newer.msg;
            }
        }
        report.states += 1;
        if lockstep {
            // The command of this state's time exactly (the operator may send ahead).
            let (found, timed_out) = recent.at(lcm, &commands, s.utime, timeout);
            report.lockstep_timeouts += u64::from(timed_out);
            if found.is_some() {
                user = found;
            }
            if let Some(want) = schedule.plan_for_state(s.tick) {
                if !wait_for(lcm, &plans, &mut plan, timeout, |p| p.tick >= want) {
                    report.lockstep_timeouts += 1;
                }
            }
        } else {
            lcm.pump();
            if let Some(c) = commands.try_iter().last() {
                user = Some(c.msg);
            }
            if let Some(p) = plans.try_iter().last() {
                plan = Some(p.msg);
            }
        }
        let u = user.clone().unwrap_or(UserCommand { mode: UserCommand::MODE_DAMPING, ..Default::default() });
        let (command, estimate) = wbc.step(&s, plan.as_ref(), &u);
        lcm.publish(channels::A1_COMMAND, &command)?;
        lcm.publish(channels::STATE_ESTIMATE, &estimate)?;
        if let Some(loop_hz) = heartbeat.due(report.states) {
            let st = &wbc.stats;
            let counters = [
                ("states", report.states as i64),
                ("lockstep_timeouts", report.lockstep_timeouts as i64),
                ("skipped_states", report.skipped_states as i64),
                ("bad_states", st.bad_states as i64),
                ("stale_plans", st.stale_plans as i64),
                ("source_changes", st.source_changes as i64),
                ("missed_states", st.missed_states as i64),
                ("rejected_commands", st.rejected_commands as i64),
                ("max_state_gap_us", std::mem::take(&mut max_gap_us)),
            ];
            let status = ProcessStatus::heartbeat(
                "wbc",
                ProcessStatus::RUNNING,
                format!("{:?}", wbc.mode()).split([' ', '{']).next().unwrap_or("").to_string(),
                loop_hz,
                0,
                &counters,
            );
            lcm.publish(channels::BOUND_STATUS, &status)?;
        }
    }
    Ok(report)
}
