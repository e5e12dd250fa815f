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
//! overtaken state is not answered twice. In real time, commands streamed
//! with a deadman (`deadman_ms > 0`, `bound teleop`) that stop coming make wbc
//! stand, or damp on a real robot ([`Wbc::operator_lost`]).
//!
//! Once warm, a tick allocates nothing: the state and the plan arrive in
//! [`Slot`]s (decoded in place), the operator's commands in a queue of
//! [`Messages`] (none of their fields own memory), the outputs are encoded into reused buffers, and the
//! heartbeat is updated in place (`tests/no_alloc.rs`). Only a lost message
//! (a notice) or an operator-facing line allocates.

use crate::Wbc;
use bound_bus::stamped::Stamped;
use bound_bus::{BusError, Lcm, Messages, Received, Slot};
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
    /// Real time: states passed over because a newer one was already there.
    pub skipped_states: u64,
    /// States not answered because one of that tick (or a newer) already was: duplicates, late ones.
    pub repeated_states: u64,
    /// Lockstep: states and plans announced lost on the way.
    pub lost_states: u64,
    pub lost_plans: u64,
}

/// The subscriptions of the loop: the newest state, plan and user command, each
/// decoded in place, and the loss notices (`<CHANNEL>_LOST`, [`bound_bus::faults`])
/// that only lockstep reads.
struct Inputs {
    states: Slot<A1State>,
    plans: Slot<LegPlan>,
    /// Every command, in order: in lockstep the operator sends them ahead.
    commands: Messages<UserCommand>,
    lost_states: Receiver<Received<A1State>>,
    lost_plans: Receiver<Received<LegPlan>>,
    lost_commands: Receiver<Received<UserCommand>>,
}

impl Inputs {
    fn new(lcm: &Lcm) -> Result<Inputs, BusError> {
        Ok(Inputs {
            states: lcm.subscribe_slot(channels::A1_STATE)?,
            plans: lcm.subscribe_slot(channels::LEG_PLAN)?,
            commands: lcm.subscribe_messages(channels::USER_COMMAND, QUEUE)?,
            lost_states: lcm.subscribe_lost(channels::A1_STATE, QUEUE)?,
            lost_plans: lcm.subscribe_lost(channels::LEG_PLAN, QUEUE)?,
            lost_commands: lcm.subscribe_lost(channels::USER_COMMAND, QUEUE)?,
        })
    }
}

/// Queue of each loss-notice subscription.
const QUEUE: usize = 256;
/// How long the loop waits for a state before it looks at its stop flag (and, in
/// real time, at how long the source has been silent) again.
const STATE_POLL: Duration = Duration::from_millis(10);

/// `incoming` if it is newer by tick than `current` (a duplicate or a late plan does
/// not replace a newer one; a source that restarted its ticks does).
fn newer_plan(current: &Option<LegPlan>, incoming: &LegPlan) -> bool {
    match current {
        Some(c) => !(incoming.tick < c.tick && c.tick - incoming.tick < RESTART_TICKS),
        None => true,
    }
}

/// Ticks back beyond which an older tick is a restarted source, not a late message.
const RESTART_TICKS: i64 = 500;

/// What [`WbcLoop::tick`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tick {
    /// A state came and was answered.
    Answered,
    /// A state came and was not answered (a repeat, or announced lost).
    Passed,
    /// No state within the poll period.
    Idle,
}

/// wbc on the bus, one state at a time (the clock is the state source's).
pub struct WbcLoop<'a> {
    wbc: Wbc,
    schedule: PlanSchedule,
    lcm: &'a Lcm,
    lockstep: bool,
    timeout: Duration,
    inputs: Inputs,
    /// The state answered now, and the buffers the inputs are taken into (reused).
    state: A1State,
    incoming_plan: LegPlan,
    plan: Option<LegPlan>,
    user: UserCommand,
    recent: Stamped<UserCommand>,
    /// Real time: the operator's link, on the loop's clock (`started`).
    deadman: bound_planner::Deadman,
    started: Instant,
    /// While the link is lapsed: the command acted on instead.
    fallback: Option<UserCommand>,
    /// Lockstep: the newest plan tick announced lost (the plan before it stays in force).
    lost_plan_tick: i64,
    pub report: RunReport,
    heartbeat: HeartbeatClock,
    status: ProcessStatus,
    source_lost: Duration,
    source_silent: bool,
    /// The longest wait between two states in this heartbeat period (loop jitter), µs.
    last_state_at: Option<Instant>,
    max_gap_us: i64,
}

impl<'a> WbcLoop<'a> {
    pub fn new(
        wbc: Wbc,
        schedule: PlanSchedule,
        lcm: &'a Lcm,
        lockstep: bool,
        timeout: Duration,
    ) -> Result<Self, BusError> {
        let source_lost = Duration::from_secs_f64(wbc.config().source_lost_ms * 1e-3);
        Ok(WbcLoop {
            wbc,
            schedule,
            lcm,
            lockstep,
            timeout,
            inputs: Inputs::new(lcm)?,
            state: A1State::default(),
            incoming_plan: LegPlan::default(),
            plan: None,
            // Until the operator is heard: damping.
            user: UserCommand { mode: UserCommand::MODE_DAMPING, ..Default::default() },
            recent: Stamped::new(|c: &UserCommand| c.utime),
            deadman: bound_planner::Deadman::new(),
            started: Instant::now(),
            fallback: None,
            lost_plan_tick: i64::MIN,
            report: RunReport::default(),
            heartbeat: HeartbeatClock::due_now(),
            status: ProcessStatus::heartbeat(
                "wbc",
                ProcessStatus::RUNNING,
                String::with_capacity(64),
                0.0,
                0,
                &COUNTERS.map(|n| (n, 0)),
            ),
            source_lost,
            source_silent: false,
            last_state_at: None,
            max_gap_us: 0,
        })
    }

    /// The controller.
    pub fn wbc(&self) -> &Wbc {
        &self.wbc
    }

    /// Waits up to a poll period for a state and answers it.
    pub fn tick(&mut self) -> Result<Tick, BusError> {
        if !self.next_state()? {
            return Ok(Tick::Idle);
        }
        let now = Instant::now();
        if let Some(t) = self.last_state_at.replace(now) {
            self.max_gap_us = self.max_gap_us.max((now - t).as_micros() as i64);
        }
        if self.wbc.is_repeat(&self.state) {
            // A duplicate, or a late state overtaken by a newer one: already answered.
            self.report.repeated_states += 1;
            return Ok(Tick::Passed);
        }
        self.report.states += 1;
        if self.lockstep {
            self.lockstep_inputs();
        } else {
            self.lcm.pump();
            self.take_live_commands();
            self.take_plan();
        }
        let user = self.fallback.as_ref().unwrap_or(&self.user);
        let (command, estimate) = self.wbc.step(&self.state, self.plan.as_ref(), user);
        self.lcm.publish(channels::A1_COMMAND, &command)?;
        self.lcm.publish(channels::STATE_ESTIMATE, &estimate)?;
        if let Some(loop_hz) = self.heartbeat.due(self.report.states) {
            self.publish_status(loop_hz)?;
        }
        Ok(Tick::Answered)
    }

    /// Real time: the operator's commands that came, and whether the link lapsed.
    fn take_live_commands(&mut self) {
        let now_us = self.started.elapsed().as_micros() as i64;
        while let Some(c) = self.inputs.commands.try_recv() {
            self.user = c;
            self.deadman.heard(&self.user, now_us);
            self.fallback = None;
        }
        let was_lapsed = self.deadman.is_lapsed();
        if self.deadman.lapsed(now_us) && !was_lapsed {
            let to = self.wbc.operator_lost(&self.state.source);
            self.fallback = Some(bound_planner::Deadman::fallback(&self.user, to));
            eprintln!(
                "wbc: no USER_COMMAND for {} ms (deadman): {}; bounding again needs a new request",
                self.user.deadman_ms,
                if to == bound_planner::Fallback::Stand { "standing" } else { "damping" }
            );
        }
    }

    /// Takes the next state into `self.state`; false when there is none to answer.
    fn next_state(&mut self) -> Result<bool, BusError> {
        if self.lockstep {
            let (states, lost) = (&self.inputs.states, &self.inputs.lost_states);
            let (state, mut lost_state) = (&mut self.state, None);
            let got = self.lcm.wait_until(
                || {
                    if states.take(state).is_some() {
                        return true;
                    }
                    lost_state = lost.try_recv().ok();
                    lost_state.is_some()
                },
                STATE_POLL,
            );
            if let Some(s) = lost_state {
                // In real time wbc would not answer: the robot keeps the last command, the planner
                // gets no estimate. Say so, so neither waits for what will not come.
                self.report.lost_states += 1;
                let (utime, tick) = (s.msg.utime, s.msg.tick);
                self.lcm.publish_lost(channels::A1_COMMAND, &A1Command { utime, tick, ..Default::default() })?;
                self.lcm
                    .publish_lost(channels::STATE_ESTIMATE, &StateEstimate { utime, tick, ..Default::default() })?;
                return Ok(false);
            }
            return Ok(got);
        }
        if self.lcm.recv_slot(&self.inputs.states, &mut self.state, STATE_POLL).is_none() {
            self.on_silence()?;
            return Ok(false);
        }
        self.source_silent = false;
        // Behind (the machine stalled): answer the newest state, not a backlog of old ones.
        let before = self.inputs.states.overwritten();
        self.lcm.pump();
        let newer = self.inputs.states.take(&mut self.state).is_some();
        self.report.skipped_states += self.inputs.states.overwritten() - before + u64::from(newer);
        Ok(true)
    }

    /// Real time without a state: damp once the source has been silent `source_lost_ms`.
    fn on_silence(&mut self) -> Result<(), BusError> {
        let silent = self.last_state_at.is_some_and(|t| t.elapsed() >= self.source_lost);
        if silent && !self.source_silent {
            self.source_silent = true;
            self.wbc.source_lost();
            eprintln!(
                "wbc: no A1_STATE for {} ms: damping; bounding again needs a new request",
                self.source_lost.as_millis()
            );
            // Said at once, not at the next heartbeat: the source may be back before it.
            self.publish_status(0.0)?;
        }
        if let Some(hz) = self.heartbeat.due(self.report.states) {
            self.publish_status(hz)?;
        }
        Ok(())
    }

    /// Lockstep: the user command of this state's time exactly (the operator may send
    /// ahead), and the plan the planner made from the last even tick before it.
    fn lockstep_inputs(&mut self) {
        let (lcm, timeout) = (self.lcm, self.timeout);
        let (found, timed_out) =
            self.recent.at(lcm, &self.inputs.commands, Some(&self.inputs.lost_commands), self.state.utime, timeout);
        self.report.lockstep_timeouts += u64::from(timed_out);
        if let Some(c) = found {
            self.user = c;
        }
        let Some(want) = self.schedule.plan_for_state(self.state.tick) else { return };
        // Every plan that arrives is taken (the newest kept); a plan announced lost means, as
        // in real time, going on with the last one (until it is stale).
        let arrived = lcm.wait_until(
            || {
                self.take_plan();
                for l in self.inputs.lost_plans.try_iter() {
                    self.report.lost_plans += 1;
                    self.lost_plan_tick = self.lost_plan_tick.max(l.msg.tick);
                }
                self.plan.as_ref().is_some_and(|p| p.tick >= want) || self.lost_plan_tick >= want
            },
            timeout,
        );
        self.report.lockstep_timeouts += u64::from(!arrived);
    }

    /// Takes a plan that came, if it is newer than the one in force.
    fn take_plan(&mut self) {
        if self.inputs.plans.take(&mut self.incoming_plan).is_some() && newer_plan(&self.plan, &self.incoming_plan) {
            match &mut self.plan {
                Some(p) => p.clone_from(&self.incoming_plan),
                None => self.plan = Some(self.incoming_plan.clone()),
            }
        }
    }

    /// wbc's heartbeat: its mode (or that the source is silent) and its counters,
    /// updated in place.
    fn publish_status(&mut self, loop_hz: f64) -> Result<(), BusError> {
        let (st, r) = (&self.wbc.stats, &self.report);
        let values = [
            r.states as i64,
            r.lockstep_timeouts as i64,
            r.skipped_states as i64,
            r.repeated_states as i64,
            r.lost_states as i64,
            r.lost_plans as i64,
            st.bad_states as i64,
            st.stale_plans as i64,
            st.planner_losses as i64,
            st.source_losses as i64,
            st.source_changes as i64,
            st.missed_states as i64,
            st.rejected_commands as i64,
            st.operator_losses as i64,
            st.unloaded_stance_ticks as i64,
            std::mem::take(&mut self.max_gap_us),
        ];
        let status = &mut self.status;
        status.counter_values.copy_from_slice(&values);
        status.utime = bound_bus::now_utime();
        status.loop_hz = loop_hz as f32;
        status.detail.clear();
        status.detail.push_str(self.wbc.mode().name());
        if self.source_silent {
            status.detail.push_str("; no A1_STATE");
        } else if let Some(hold) = self.wbc.get_up_hold() {
            status.detail.push_str(&format!("; {hold}"));
        } else if self.fallback.is_some() {
            status.detail.push_str("; operator lost (deadman)");
        } else if self.wbc.bound_latched() {
            status.detail.push_str("; bound again on a new request");
        }
        status.state = if self.source_silent { ProcessStatus::DEGRADED } else { ProcessStatus::RUNNING };
        self.lcm.publish(channels::BOUND_STATUS, status)
    }
}

/// The heartbeat's counters, in order.
const COUNTERS: [&str; 16] = [
    "states",
    "lockstep_timeouts",
    "skipped_states",
    "repeated_states",
    "lost_states",
    "lost_plans",
    "bad_states",
    "stale_plans",
    "planner_losses",
    "source_losses",
    "source_changes",
    "missed_states",
    "rejected_commands",
    "operator_losses",
    "unloaded_stance_ticks",
    "max_state_gap_us",
];

/// Runs the controller on the bus until `stop` is set.
pub fn run(
    wbc: Wbc,
    schedule: PlanSchedule,
    lcm: &Lcm,
    lockstep: bool,
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<RunReport, BusError> {
    let mut l = WbcLoop::new(wbc, schedule, lcm, lockstep, timeout)?;
    while !stop.load(Ordering::Relaxed) {
        l.tick()?;
    }
    Ok(l.report)
}
