//! The newest message of a channel, decoded in place: a subscription that allocates
//! nothing per message once warm, for the 1 kHz loops.
//!
//! The receive side decodes each message into a scratch message (reusing its
//! strings and arrays, [`Message::decode_into`]) and swaps it with the ready one;
//! [`Slot::take`] swaps the ready one into the caller's. A message that arrives
//! before the last one was taken replaces it, and is counted: in polled mode a
//! loop that takes after every datagram ([`crate::Lcm::recv_slot`],
//! [`crate::Lcm::wait_until`]) sees every message, one that pumps first sees the
//! newest.

use lcm_codec::Message;
use std::sync::{Arc, Mutex};

pub(crate) struct SlotInner<T> {
    ready: T,
    scratch: T,
    recv_utime: i64,
    taken: bool,
    /// Messages replaced before they were taken.
    overwritten: u64,
}

impl<T: Message> SlotInner<T> {
    /// Decodes `data` in place; the error is the decoder's.
    pub(crate) fn offer(&mut self, data: &[u8], recv_utime: i64) -> Result<(), lcm_codec::DecodeError> {
        self.scratch.decode_into(data)?;
        std::mem::swap(&mut self.scratch, &mut self.ready);
        self.overwritten += u64::from(!self.taken);
        self.taken = false;
        self.recv_utime = recv_utime;
        Ok(())
    }
}

/// See the module docs.
pub struct Slot<T> {
    pub(crate) inner: Arc<Mutex<SlotInner<T>>>,
}

impl<T: Message + Default> Slot<T> {
    pub(crate) fn new() -> Slot<T> {
        let inner =
            SlotInner { ready: T::default(), scratch: T::default(), recv_utime: 0, taken: true, overwritten: 0 };
        Slot { inner: Arc::new(Mutex::new(inner)) }
    }

    /// Swaps the message that came since the last take, if any, into `out` (whose
    /// old value becomes the slot's scratch); its receive time.
    pub fn take(&self, out: &mut T) -> Option<i64> {
        let mut s = self.inner.lock().expect("slot lock");
        if s.taken {
            return None;
        }
        std::mem::swap(&mut s.ready, out);
        s.taken = true;
        Some(s.recv_utime)
    }

    /// Messages replaced by a newer one before they were taken.
    pub fn overwritten(&self) -> u64 {
        self.inner.lock().expect("slot lock").overwritten
    }
}

/// The messages of one channel in order, decoded, without the channel's name or the
/// receive time (nothing allocated per message for types without strings or
/// variable arrays): for a loop that needs every message, not only the newest.
pub struct Messages<T>(pub(crate) crossbeam_channel::Receiver<T>);

impl<T> Messages<T> {
    /// The next message, if one has arrived.
    pub fn try_recv(&self) -> Option<T> {
        self.0.try_recv().ok()
    }
}
