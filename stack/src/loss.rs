//! Lost messages between the stack's processes, in process, seeded.
//!
//! In the running system each hop is a multicast datagram that can be lost.
//! The in-process loop loses them with the bus's own fault injector
//! ([`bound_bus::faults`]), drawing once per message on each channel as
//! the processes' publishers do, so `bound --faults drop=P run` in process
//! and over LCM (in lockstep) lose the same messages and move the robot
//! alike (tested). What a loss means is what the processes do in real time
//! when a message does not come:
//! - a state lost: wbc does not answer that tick; the robot (the sim) keeps
//!   acting on the last command, the planner gets no estimate;
//! - a command lost on the way to the robot: the robot keeps the last one;
//! - an estimate lost on the way to the planner: no plan from it;
//! - a plan lost on the way to wbc: wbc goes on with the last plan (until it
//!   is too old: `[wbc] plan_stale_ms`);
//! - a user command lost: nobody hears it (multicast), each process keeps the last.

use bound_bus::faults::{Fate, FaultSpec, Injector};
use bound_types::channels;
use std::collections::BTreeMap;

/// A spec the in-process loop cannot play: it has no wire to duplicate, delay or reorder on.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("in process only `drop` faults happen ({channel} has dup, reorder or a delay); run over the bus (--over-lcm) for those")]
pub struct NotInProcess {
    pub channel: String,
}

/// The channels between the stack's processes.
const HOPS: [&str; 5] =
    [channels::A1_STATE, channels::A1_COMMAND, channels::STATE_ESTIMATE, channels::LEG_PLAN, channels::USER_COMMAND];

/// Loses messages of the stack's hops as a drop-only [`FaultSpec`] says.
#[derive(Debug, Clone)]
pub struct Loss {
    injector: Injector,
}

impl Loss {
    pub fn new(spec: FaultSpec) -> Result<Loss, NotInProcess> {
        for channel in HOPS {
            let f = spec.of(channel);
            if f.dup > 0.0 || f.reorder > 0.0 || f.delay_ms > 0.0 || f.jitter_ms > 0.0 {
                return Err(NotInProcess { channel: channel.to_string() });
            }
        }
        Ok(Loss { injector: Injector::new(spec) })
    }

    /// Every hop lost with probability `p`, seeded.
    pub fn every_channel(p: f64, seed: u64) -> Loss {
        let spec = format!("drop={p},seed={seed}").parse().expect("a probability and a seed make a spec");
        Loss::new(spec).expect("drop only")
    }

    /// Whether the next message on `channel` is lost.
    pub(crate) fn lost(&mut self, channel: &str) -> bool {
        self.injector.fate(channel) == Fate::Drop
    }

    /// Messages lost so far, per channel.
    pub fn lost_per_channel(&self) -> BTreeMap<String, u64> {
        self.injector.counts.iter().map(|(c, n)| (c.clone(), n.dropped)).collect()
    }
}
