//! The `planner` process: [`Planner`](crate::Planner) on LCM.
//!
//! Driven by `STATE_ESTIMATE` (1 kHz from wbc): it plans on the estimates the
//! [`PlanSchedule`] names (every second one at the authors' 500 Hz on a
//! 1 kHz tick) and publishes `LEG_PLAN`, using the latest
//! `USER_COMMAND` (damping until one arrives). Because it follows ticks, not
//! the wall clock, the same estimates give the same plans, in real time or
//! in lockstep. In lockstep an estimate announced lost (`STATE_ESTIMATE_LOST`,
//! [`bound_bus::faults`]) gives no plan, as in real time, and the planner
//! announces that plan lost so wbc goes on with the last one at once. In
//! real time a command streamed with a deadman (`deadman_ms > 0`, `bound
//! teleop`) that stops coming makes it plan standing ([`Deadman`]). A
//! heartbeat goes to `BOUND_STATUS` as soon as it listens, then twice a second.

use crate::{Deadman, Fallback, PlanSchedule, Planner};
use bound_bus::stamped::Stamped;
use bound_bus::{BusError, Lcm, Received, Waited};
use bound_types::bound::{LegPlan, ProcessStatus, StateEstimate, UserCommand};
use bound_types::{channels, HeartbeatClock};
use crossbeam_channel::Receiver;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const QUEUE: usize = 256;
/// How long the loop waits for an estimate before it looks at its stop flag again.
const POLL: Duration = Duration::from_millis(50);

/// What a run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunReport {
    pub estimates: u64,
    pub plans: u64,
    pub qp_infeasible: u64,
    pub qp_failed: u64,
    pub lockstep_timeouts: u64,
    /// Lockstep: estimates announced lost on the way (no plan from them, as in real time).
    pub lost_estimates: u64,
    /// Estimates not planned from because one of that time (or newer) already was.
    pub repeated_estimates: u64,
    /// Real time: times the operator's streamed commands stopped for their `deadman_ms`.
    pub deadman_trips: u64,
}

/// Real time: takes the commands that came into `cmd`, telling the deadman when.
fn take_live(commands: &Receiver<Received<UserCommand>>, cmd: &mut UserCommand, deadman: &mut Deadman, now_us: i64) {
    for c in commands.try_iter() {
        *cmd = c.msg;
        deadman.heard(cmd, now_us);
    }
}

/// Plans on the bus until `stop` is set (or `max_plans` are sent). In
/// lockstep it waits (up to `timeout`) for the `USER_COMMAND` stamped with
/// the estimate's utime before planning, so the plan does not depend on
/// which message happened to arrive first.
pub fn run(
    mut planner: Planner,
    schedule: PlanSchedule,
    lcm: &Lcm,
    max_plans: Option<u64>,
    lockstep: Option<Duration>,
    stop: &AtomicBool,
) -> Result<RunReport, BusError> {
    let estimates = lcm.subscribe::<StateEstimate>(channels::STATE_ESTIMATE, QUEUE)?;
    let commands = lcm.subscribe::<UserCommand>(channels::USER_COMMAND, 16)?;
    let lost_estimates = lcm.subscribe_lost::<StateEstimate>(channels::STATE_ESTIMATE, QUEUE)?;
    let lost_commands = lcm.subscribe_lost::<UserCommand>(channels::USER_COMMAND, 16)?;
    let mut cmd = UserCommand { mode: UserCommand::MODE_DAMPING, ..Default::default() };
    let mut report = RunReport::default();
    let mut recent = Stamped::new(|c: &UserCommand| c.utime);
    let mut heartbeat = HeartbeatClock::due_now();
    let mut deadman = Deadman::new();
    let started = Instant::now();
    let now_us = || started.elapsed().as_micros() as i64;
    while !stop.load(Ordering::Relaxed) && max_plans.is_none_or(|m| report.plans < m) {
        if lockstep.is_none() {
            lcm.pump();
            take_live(&commands, &mut cmd, &mut deadman, now_us());
        }
        let e = match lockstep {
            Some(_) => match lcm.recv_until_or_lost(&estimates, &lost_estimates, POLL, |_| true) {
                Waited::Got(e) => Some(e),
                Waited::Lost(e) => {
                    // In real time there would be no plan from it: say so, so wbc goes on with the last.
                    report.lost_estimates += 1;
                    if schedule.plans_at(e.msg.tick) && planner.is_repeat(&e.msg) {
                        // A duplicate, or one overtaken by a newer estimate: planned from already.
                        report.repeated_estimates += 1;
                    } else if schedule.plans_at(e.msg.tick) {
                        let none = LegPlan { utime: e.msg.utime, tick: e.msg.tick, ..Default::default() };
                        lcm.publish_lost(channels::LEG_PLAN, &none)?;
                    }
                    None
                }
                Waited::TimedOut => None,
            },
            None => lcm.recv_timeout(&estimates, POLL),
        };
        if let Some(e) = e {
            report.estimates += 1;
            if schedule.plans_at(e.msg.tick) && planner.is_repeat(&e.msg) {
                // A duplicate, or one overtaken by a newer estimate: planned from already.
                report.repeated_estimates += 1;
            } else if schedule.plans_at(e.msg.tick) {
                // A command sent just before this estimate must apply to it; in lockstep,
                // exactly the one of this estimate's time (a newer one may have arrived).
                match lockstep {
                    Some(timeout) => {
                        let (found, timed_out) = recent.at(lcm, &commands, Some(&lost_commands), e.msg.utime, timeout);
                        report.lockstep_timeouts += u64::from(timed_out);
                        if let Some(c) = found {
                            cmd = c;
                        }
                    }
                    None => take_live(&commands, &mut cmd, &mut deadman, now_us()),
                }
                let plan = if lockstep.is_none() && deadman.lapsed(now_us()) {
                    planner.step(&e.msg, &Deadman::fallback(&cmd, Fallback::Stand))
                } else {
                    planner.step(&e.msg, &cmd)
                };
                lcm.publish(channels::LEG_PLAN, &plan)?;
                report.plans += 1;
            }
        }
        if let Some(hz) = heartbeat.due(report.plans) {
            let s = &planner.stats;
            let counters = [
                ("plans", report.plans as i64),
                ("qp_infeasible", s.qp_infeasible as i64),
                ("qp_failed", s.qp_failed as i64),
                ("bad_estimates", s.bad_estimates as i64),
                ("rejected_commands", s.rejected_commands as i64),
                ("governed_steps", s.governed_steps as i64),
                ("lost_estimates", report.lost_estimates as i64),
                ("repeated_estimates", report.repeated_estimates as i64),
                ("deadman_trips", deadman.trips as i64),
                (
                    "estimate_decode_errors",
                    lcm.stats().channels.get(channels::STATE_ESTIMATE).map_or(0, |c| c.decode_errors as i64),
                ),
            ];
            let status = ProcessStatus::heartbeat(
                "planner",
                if s.qp_failed > 0 { ProcessStatus::DEGRADED } else { ProcessStatus::RUNNING },
                if deadman.is_lapsed() { "operator lost (deadman): standing".into() } else { String::new() },
                hz,
                0,
                &counters,
            );
            lcm.publish(channels::BOUND_STATUS, &status)?;
        }
    }
    report.deadman_trips = deadman.trips;
    report.qp_infeasible = planner.stats.qp_infeasible;
    report.qp_failed = planner.stats.qp_failed;
    Ok(report)
}
