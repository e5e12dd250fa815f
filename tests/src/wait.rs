//! Waiting on events: every wait in the suite waits for the thing it needs (a first
//! heartbeat, a first message, a record in a file, a port that answers), has a deadline,
//! and when the deadline passes says which event never came.
//!
//! The deadlines are generous on purpose: a wait returns as soon as its event comes, so a
//! long deadline costs nothing on a quiet machine and keeps a loaded one from failing a
//! test whose code is right.

use std::time::{Duration, Instant};

/// How long a process may take to start and show itself on the bus (a heartbeat, its
/// first message), s: a release binary starts in milliseconds on an idle machine; this
/// covers one that shares its two cores with a full build or `stress-ng --cpu 2`.
pub const START: Duration = Duration::from_secs(30);

/// How often [`until`] looks again.
const POLL: Duration = Duration::from_millis(5);

/// Polls `poll` until it returns `Some`, at most `within`; panics with "`event` did not
/// happen within ..." after that.
pub fn until<T>(event: &str, within: Duration, mut poll: impl FnMut() -> Option<T>) -> T {
    let end = Instant::now() + within;
    loop {
        if let Some(v) = poll() {
            return v;
        }
        assert!(Instant::now() < end, "waited {:.1} s for {event}: it did not happen", within.as_secs_f64());
        std::thread::sleep(POLL);
    }
}

/// Waits until a TCP port on loopback accepts connections.
pub fn port_answers(addr: &str, within: Duration) {
    until(&format!("{addr} to accept a connection"), within, || std::net::TcpStream::connect(addr).ok());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wait_returns_the_first_value_its_event_gives() {
        let mut n = 0;
        let v = until("the third poll", Duration::from_secs(5), || {
            n += 1;
            (n == 3).then_some(n * 10)
        });
        assert_eq!(v, 30);
    }

    #[test]
    fn a_wait_past_its_deadline_names_the_event() {
        let r = std::panic::catch_unwind(|| until::<()>("a heartbeat from nobody", Duration::from_millis(20), || None));
        let msg = *r.expect_err("it fails").downcast::<String>().unwrap();
        assert!(msg.contains("a heartbeat from nobody") && msg.contains("did not happen"), "{msg}");
    }
}
