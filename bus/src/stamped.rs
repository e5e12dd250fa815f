//! "The message in force at time t", for lockstep loops.
//!
//! An operator may send commands ahead of the loop that uses them. A
//! deterministic loop must use, for the state of time t, exactly the newest
//! message stamped at or before t, once it knows none for t is still to come
//! (one stamped at or after t has arrived). [`Stamped`] keeps the recent
//! messages of a subscription and answers that.

use crate::{Lcm, Messages, Received, Slot};
use crossbeam_channel::Receiver;
use lcm_codec::Message;
use std::collections::VecDeque;
use std::time::Duration;

/// Whether a message of `tick` repeats one already taken, the newest of which
/// had `last`: at that tick or up to `window` ticks before it (a duplicated or
/// overtaken datagram). Further back is a source that restarted its ticks.
pub fn is_repeat(last: Option<i64>, tick: i64, window: i64) -> bool {
    last.is_some_and(|t| tick <= t && t - tick <= window)
}

/// Where a [`Stamped`] takes its messages from: a subscription's queue or a [`Slot`].
pub trait Inbox<T> {
    /// Appends what has arrived, oldest first.
    fn drain_into(&self, into: &mut VecDeque<T>);
}

impl<T> Inbox<T> for Receiver<Received<T>> {
    fn drain_into(&self, into: &mut VecDeque<T>) {
        into.extend(self.try_iter().map(|r| r.msg));
    }
}

impl<T> Inbox<T> for Messages<T> {
    fn drain_into(&self, into: &mut VecDeque<T>) {
        into.extend(self.0.try_iter());
    }
}

impl<T: Message + Default> Inbox<T> for Slot<T> {
    fn drain_into(&self, into: &mut VecDeque<T>) {
        let mut m = T::default();
        if self.take(&mut m).is_some() {
            into.push_back(m);
        }
    }
}

/// Messages kept to find the one in force at a time.
const KEPT: usize = 64;

pub struct Stamped<T> {
    recent: VecDeque<T>,
    stamp: fn(&T) -> i64,
    /// The latest stamp of a message announced lost (see [`crate::faults`]).
    lost_up_to: i64,
}

impl<T: Clone> Stamped<T> {
    /// `stamp` reads a message's time (e.g. its `utime`).
    pub fn new(stamp: fn(&T) -> i64) -> Self {
        Stamped { recent: VecDeque::new(), stamp, lost_up_to: i64::MIN }
    }

    /// Takes in what has arrived on `rx`, without waiting.
    pub fn take(&mut self, rx: &impl Inbox<T>) {
        rx.drain_into(&mut self.recent);
        self.trim();
    }

    /// The newest message received.
    pub fn latest(&self) -> Option<&T> {
        self.recent.back()
    }

    /// Waits up to `timeout` until a message stamped at or after `at` has
    /// arrived (or, with `lost` from [`Lcm::subscribe_lost`], was announced
    /// lost), then gives the newest one stamped at or before `at`. The flag
    /// is true when the wait timed out (the answer is then the best known).
    pub fn at(
        &mut self,
        lcm: &Lcm,
        rx: &impl Inbox<T>,
        lost: Option<&Receiver<Received<T>>>,
        at: i64,
        timeout: Duration,
    ) -> (Option<T>, bool) {
        let stamp = self.stamp;
        let arrived = lcm.wait_until(
            || {
                rx.drain_into(&mut self.recent);
                if let Some(l) = lost {
                    self.lost_up_to = l.try_iter().map(|r| stamp(&r.msg)).fold(self.lost_up_to, i64::max);
                }
                self.lost_up_to >= at || self.recent.iter().any(|m| stamp(m) >= at)
            },
            timeout,
        );
        let found = self.recent.iter().filter(|m| stamp(m) <= at).max_by_key(|m| stamp(m)).cloned();
        self.trim();
        (found, !arrived)
    }

    fn trim(&mut self) {
        while self.recent.len() > KEPT {
            self.recent.pop_front();
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn repeats_are_recent_ticks_not_restarts() {
        use super::is_repeat;
        assert!(!is_repeat(None, 5, 20), "the first message is new");
        assert!(is_repeat(Some(100), 100, 20), "a duplicate");
        assert!(is_repeat(Some(100), 85, 20), "an overtaken one");
        assert!(!is_repeat(Some(100), 101, 20), "the next one");
        assert!(!is_repeat(Some(100), 0, 20), "a restart from 0");
    }
}
