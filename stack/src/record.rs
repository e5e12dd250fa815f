//! A tick of the stack as LCM log events: the messages the processes would
//! have published over LCM, stamped with simulated time.

use crate::{Tick, LOG_EPOCH_UTIME};
use bound_bus::log::LogWriter;
use bound_types::channels;
use lcm_codec::Message;
use std::io::Write;

fn put<W: Write, M: Message>(log: &mut LogWriter<W>, at: i64, channel: &str, m: &M) -> std::io::Result<()> {
    let data = m.encode().map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()))?;
    log.write(at, channel, &data)
}

/// Writes every message of `tick` to `log`.
pub fn record_tick<W: Write>(log: &mut LogWriter<W>, tick: &Tick) -> std::io::Result<()> {
    let at = LOG_EPOCH_UTIME + tick.state.utime;
    put(log, at, channels::A1_STATE, &tick.state)?;
    put(log, at, channels::USER_COMMAND, &tick.user)?;
    put(log, at, channels::STATE_ESTIMATE, &tick.estimate)?;
    put(log, at, channels::A1_COMMAND, &tick.command)?;
    put(log, at, channels::SIM_TRUTH, &tick.truth)?;
    if let Some(plan) = &tick.plan {
        put(log, at, channels::LEG_PLAN, plan)?;
    }
    Ok(())
}
