//! LCM transport for bound.
//!
//! bound speaks LCM's UDP multicast protocol itself rather than linking
//! Debian's liblcm through FFI. The protocol is small and documented
//! (`shared/design/lcm.md`), and owning it gives what liblcm does not:
//! per-channel counters of messages, bytes and decode failures, typed
//! crossbeam channels without C callbacks or `unsafe`, a clear error for a
//! missing multicast route, and framing code that property tests can feed
//! random bytes. Interoperability with liblcm, lcm-java and lcm-python is
//! tested against the real programs (`tests/`).
//!
//! - [`Lcm`]: publish and subscribe on a `udpm://` URL ([`LcmUrl`]).
//! - [`wire`]: the LC02/LC03 datagram framing and fragment reassembly.
//! - [`log`]: the LCM log file format of `lcm-logger` and `lcm-logplayer`.
//! - [`stamped`]: the message in force at a time, for lockstep loops.
//! - [`slot`]: the newest message of a channel, decoded in place (no allocation).
//! - [`faults`]: seeded transport faults (loss, duplicates, delay, reordering).
//! - [`realtime`]: SCHED_FIFO, locked memory and a CPU for the 1 kHz loops.
//! - [`isolation`]: private network namespaces, so multicast never leaves
//!   a test or demo.

pub mod alloc_count;
pub mod faults;
pub mod isolation;
pub mod log;
pub mod realtime;
pub mod slot;
pub mod stamped;
mod udpm;
mod url;
pub mod wire;

pub use slot::{Messages, Slot};
pub use udpm::{BusStats, ChannelStats, Lcm, RawMessage, Received, Waited};
pub use url::{LcmUrl, DEFAULT_URL, URL_ENV};

use thiserror::Error;

/// What can go wrong on the bus.
#[derive(Debug, Error)]
pub enum BusError {
    #[error("bad LCM URL '{url}': {why}")]
    BadUrl { url: String, why: String },
    #[error(
        "LCM needs a multicast route and this network has none for {group}.\n\
         Fix: add a host-local route with `ip route add 224.0.0.0/4 dev lo` (as root),\n\
         or run this command with --isolated to use a private network namespace."
    )]
    NoMulticastRoute { group: std::net::Ipv4Addr },
    #[error("cannot open the LCM socket on {url}: {cause}")]
    Socket { url: String, cause: std::io::Error },
    #[error("cannot send on channel {channel}: {cause}")]
    Send { channel: String, cause: std::io::Error },
    #[error("channel name '{0}' is longer than LCM's 63 bytes or contains a NUL")]
    BadChannel(String),
    #[error("message on {channel} is {len} bytes, above the {max}-byte limit")]
    TooLarge { channel: String, len: usize, max: usize },
    #[error("bad channel pattern '{pattern}': {cause}")]
    BadPattern { pattern: String, cause: regex::Error },
    #[error(transparent)]
    Encode(#[from] lcm_codec::EncodeError),
    #[error("{0}; set $BOUND_FAULTS to a valid spec or unset it")]
    Faults(crate::faults::FaultSpecError),
}

/// Microseconds since the Unix epoch, LCM's `utime`.
pub fn now_utime() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_micros() as i64).unwrap_or(0)
}
