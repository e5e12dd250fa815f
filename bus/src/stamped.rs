//! "The message in force at time t", for lockstep loops.
//!
//! An operator may send commands ahead of the loop that uses them. A
//! deterministic loop must use, for the state of time t, exactly the newest
//! message stamped at or before t, once it knows none for t is still to come
//! (one stamped at or after t has arrived). [`Stamped`] keeps the recent
//! messages of a subscription and answers that.

use crate::{Lcm, Received};
use crossbeam_channel::Receiver;
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Messages kept to find the one in force at a time.
const KEPT: usize = 64;

pub struct Stamped<T> {
    recent: VecDeque<T>,
    stamp: fn(&T) -> i64,
}

impl<T: Clone> Stamped<T> {
    /// `stamp` reads a message's time (e.g. its `utime`).
    pub fn new(stamp: fn(&T) -> i64) -> Self {
        Stamped { recent: VecDeque::new(), stamp }
    }

    /// Takes in what has arrived on `rx`, without waiting.
    pub fn take(&mut self, rx: &Receiver<Received<T>>) {
        self.recent.extend(rx.try_iter().map(|r| r.msg));
        self.trim();
    }

    /// The newest message received.
    pub fn latest(&self) -> Option<&T> {
        self.recent.back()
    }

    /// Waits up to `timeout` until a message stamped at or after `at` has
    /// arrived, then gives the newest one stamped at or before `at`. The flag
    /// is true when the wait timed out (the answer is then the best known).
    pub fn at(&mut self, lcm: &Lcm, rx: &Receiver<Received<T>>, at: i64, timeout: Duration) -> (Option<T>, bool) {
        self.take(rx);
        let end = Instant::now() + timeout;
        let mut timed_out = false;
        while !self.recent.iter().any(|m| (self.stamp)(m) >= at) {
            match end.checked_duration_since(Instant::now()).and_then(|left| lcm.recv_timeout(rx, left)) {
                Some(r) => self.recent.push_back(r.msg),
                None => {
                    timed_out = true;
                    break;
                }
            }
        }
        let found = self.recent.iter().filter(|m| (self.stamp)(m) <= at).max_by_key(|m| (self.stamp)(m)).cloned();
        self.trim();
        (found, timed_out)
    }

    fn trim(&mut self) {
        while self.recent.len() > KEPT {
            self.recent.pop_front();
        }
    }
}
