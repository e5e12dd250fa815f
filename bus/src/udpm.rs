//! The `udpm` provider: LCM over UDP multicast, with typed subscriptions.

use crate::faults::{self, Fate, FaultCounts, FaultSpec, Injector};
use crate::slot::{Messages, Slot};
use crate::wire::{self, Datagram, Reassembler};
use crate::{now_utime, BusError, LcmUrl};
use crossbeam_channel::{Receiver, Sender, TrySendError};
use lcm_codec::Message;
use regex::Regex;
use socket2::{Domain, Protocol, Socket, Type};
use std::collections::BTreeMap;
use std::net::{Ipv4Addr, SocketAddrV4, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often the receive thread wakes to see whether it should stop.
const RECV_POLL: Duration = Duration::from_millis(50);
/// Receive buffer asked for when the URL names none: upstream LCM's
/// recommended `rmem_default`, room for a burst of large fragments.
const DEFAULT_RECV_BUF: usize = 2 << 20;
/// Largest UDP datagram.
const DATAGRAM_MAX: usize = 65_536;

/// A decoded message with where and when it arrived.
#[derive(Debug, Clone, PartialEq)]
pub struct Received<T> {
    pub channel: String,
    /// Receive time, microseconds since the epoch.
    pub recv_utime: i64,
    pub msg: T,
}

/// An undecoded message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    pub channel: String,
    pub recv_utime: i64,
    pub data: Vec<u8>,
}

/// Traffic counters of one channel.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ChannelStats {
    /// Complete messages received.
    pub messages: u64,
    /// Payload bytes received.
    pub bytes: u64,
    /// Messages a typed subscription could not decode (dropped).
    pub decode_errors: u64,
    /// Messages dropped because a subscriber's queue was full (oldest first).
    pub dropped: u64,
    /// The most recent decode error, for the operator.
    pub last_error: Option<String>,
}

/// Counters of the whole bus connection.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BusStats {
    pub channels: BTreeMap<String, ChannelStats>,
    /// Datagrams that were not valid LCM framing.
    pub malformed_datagrams: u64,
    /// Fragmented messages never completed.
    pub incomplete_messages: u64,
    /// Fragmented messages refused for claiming more than the URL's `max_message_bytes`.
    pub oversized_messages: u64,
    /// Fragmented messages skipped because nobody here subscribes to their channel.
    pub unwanted_messages: u64,
}

enum Delivery {
    Delivered,
    Dropped,
    DecodeFailed(String),
    Closed,
}

type Handler = Box<dyn FnMut(&str, i64, &[u8]) -> Delivery + Send>;

struct Subscription {
    pattern: Regex,
    handler: Handler,
}

struct Shared {
    subs: Mutex<Vec<Subscription>>,
    stats: Mutex<BusStats>,
    stop: AtomicBool,
}

/// A connection to an LCM bus. Publishing is synchronous; received messages
/// are decoded on a background thread and handed to crossbeam channels.
pub struct Lcm {
    url: LcmUrl,
    send: UdpSocket,
    dest: SocketAddrV4,
    seq: AtomicU32,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    /// Polled mode: the socket is read by the caller's thread (see [`Lcm::new_polled`]).
    poller: Option<Mutex<Receiver_>>,
    /// Injected transport faults (`$BOUND_FAULTS`, [`Lcm::set_faults`]).
    faults: Option<Mutex<Injector>>,
    /// Messages sent late by a fault, to the thread that sends them.
    delay_line: Option<Sender<Late>>,
    /// Reused for every message published: the encoded payload, and its datagram.
    payload_buf: Mutex<Vec<u8>>,
    datagram_buf: Mutex<Vec<u8>>,
}

/// What [`Lcm::recv_until_or_lost`] found.
#[derive(Debug, Clone, PartialEq)]
pub enum Waited<T> {
    /// The message wanted.
    Got(T),
    /// The notice that the message wanted was lost on the way (see [`crate::faults`]).
    Lost(T),
    TimedOut,
}

/// A message's datagrams, due at `at`.
struct Late {
    at: Instant,
    order: u64,
    datagrams: Vec<Vec<u8>>,
}

impl PartialEq for Late {
    fn eq(&self, o: &Self) -> bool {
        (self.at, self.order) == (o.at, o.order)
    }
}
impl Eq for Late {}
impl PartialOrd for Late {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Late {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (o.at, o.order).cmp(&(self.at, self.order)) // the earliest first out of a max-heap
    }
}

/// Sends late messages when they are due; ends when the [`Lcm`] is gone and none is left.
fn delay_line(socket: UdpSocket, dest: SocketAddrV4, rx: Receiver<Late>) {
    let mut due = std::collections::BinaryHeap::<Late>::new();
    loop {
        let wait = due.peek().map_or(RECV_POLL, |l| l.at.saturating_duration_since(Instant::now()));
        match rx.recv_timeout(wait) {
            Ok(l) => due.push(l),
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) if due.is_empty() => return,
            Err(_) => {}
        }
        while due.peek().is_some_and(|l| l.at <= Instant::now()) {
            for d in due.pop().expect("peeked").datagrams {
                let _ = socket.send_to(&d, dest);
            }
        }
    }
}

/// The receiving side, owned by a thread or by a polled [`Lcm`].
struct Receiver_ {
    socket: UdpSocket,
    buf: Vec<u8>,
    reassembler: Reassembler,
}

impl Receiver_ {
    fn new(socket: UdpSocket, max_message_bytes: usize) -> Self {
        Receiver_ { socket, buf: vec![0u8; DATAGRAM_MAX], reassembler: Reassembler::with_limit(max_message_bytes) }
    }

    /// Reads and dispatches one datagram, waiting up to the socket's read timeout;
    /// false when none came. A socket error (not a timeout) also waits a poll period,
    /// so a broken socket cannot spin.
    fn once(&mut self, shared: &Shared) -> bool {
        let (n, from) = match self.socket.recv_from(&mut self.buf) {
            Ok(r) => r,
            Err(e) => {
                use std::io::ErrorKind::{Interrupted, TimedOut, WouldBlock};
                if !matches!(e.kind(), WouldBlock | TimedOut | Interrupted) {
                    std::thread::sleep(RECV_POLL);
                }
                return false;
            }
        };
        let recv_utime = now_utime();
        match wire::parse(&self.buf[..n]) {
            Ok(Datagram::Short { channel, payload, .. }) => dispatch(shared, channel, recv_utime, payload),
            Ok(Datagram::Fragment(f)) => {
                match self.reassembler.push(from, &f, Instant::now(), &|c| wanted(shared, c)) {
                    Ok(Some((channel, payload))) => dispatch(shared, &channel, recv_utime, &payload),
                    Ok(None) => {}
                    Err(_) => shared.stats.lock().expect("stats lock").malformed_datagrams += 1,
                }
            }
            Err(_) => shared.stats.lock().expect("stats lock").malformed_datagrams += 1,
        }
        let mut stats = shared.stats.lock().expect("stats lock");
        stats.incomplete_messages = self.reassembler.dropped;
        stats.oversized_messages = self.reassembler.oversized;
        stats.unwanted_messages = self.reassembler.unwanted;
        true
    }
}

fn socket_err(url: &LcmUrl, cause: std::io::Error) -> BusError {
    BusError::Socket { url: url.to_string(), cause }
}

/// Fails with [`BusError::NoMulticastRoute`] where the kernel has no route to the group.
fn check_route(url: &LcmUrl) -> Result<(), BusError> {
    let probe = UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0)).map_err(|e| socket_err(url, e))?;
    match probe.connect((url.group, url.port)) {
        Ok(()) => Ok(()),
        Err(e) if e.raw_os_error() == Some(libc::ENETUNREACH) => Err(BusError::NoMulticastRoute { group: url.group }),
        Err(e) => Err(socket_err(url, e)),
    }
}

fn open_receiver(url: &LcmUrl) -> Result<UdpSocket, BusError> {
    let err = |e| socket_err(url, e);
    let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP)).map_err(err)?;
    // As liblcm does: several processes on one host share the port.
    s.set_reuse_address(true).map_err(err)?;
    // The kernel caps this at net.core.rmem_max without an error.
    s.set_recv_buffer_size(url.recv_buf_size.unwrap_or(DEFAULT_RECV_BUF)).map_err(err)?;
    s.bind(&SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, url.port).into()).map_err(err)?;
    s.join_multicast_v4(&url.group, &Ipv4Addr::UNSPECIFIED).map_err(|e| {
        if e.raw_os_error() == Some(libc::ENODEV) {
            BusError::NoMulticastRoute { group: url.group }
        } else {
            err(e)
        }
    })?;
    s.set_read_timeout(Some(RECV_POLL)).map_err(err)?;
    Ok(s.into())
}

impl Lcm {
    /// Connects to the bus at `url`; a background thread receives.
    pub fn new(url: &LcmUrl) -> Result<Lcm, BusError> {
        Lcm::open(url, false)
    }

    /// Connects to the bus at `url` without a receive thread: messages are read
    /// when the caller waits in [`Lcm::recv_timeout`] or calls [`Lcm::pump`].
    /// For the stack's loops, which only ever wait for the bus: it saves a
    /// thread wake-up per message (the lockstep loops' latency).
    pub fn new_polled(url: &LcmUrl) -> Result<Lcm, BusError> {
        Lcm::open(url, true)
    }

    fn open(url: &LcmUrl, polled: bool) -> Result<Lcm, BusError> {
        check_route(url)?;
        let recv = open_receiver(url)?;
        let send = UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0)).map_err(|e| socket_err(url, e))?;
        send.set_multicast_ttl_v4(url.ttl).map_err(|e| socket_err(url, e))?;
        send.set_multicast_loop_v4(true).map_err(|e| socket_err(url, e))?;
        let spec = FaultSpec::from_env().map_err(BusError::Faults)?;
        let shared =
            Arc::new(Shared { subs: Mutex::new(Vec::new()), stats: Mutex::default(), stop: AtomicBool::new(false) });
        let limit = url.max_message_bytes.unwrap_or(wire::DEFAULT_MESSAGE_LIMIT);
        let (thread, poller) = if polled {
            (None, Some(Mutex::new(Receiver_::new(recv, limit))))
        } else {
            let thread_shared = Arc::clone(&shared);
            let thread = std::thread::Builder::new()
                .name("lcm-recv".into())
                .spawn(move || receive_loop(Receiver_::new(recv, limit), &thread_shared))
                .map_err(|e| socket_err(url, e))?;
            (Some(thread), None)
        };
        let mut lcm = Lcm {
            url: url.clone(),
            send,
            dest: SocketAddrV4::new(url.group, url.port),
            seq: AtomicU32::new(0),
            shared,
            thread,
            poller,
            faults: None,
            delay_line: None,
            payload_buf: Mutex::new(Vec::new()),
            datagram_buf: Mutex::new(Vec::new()),
        };
        if let Some(spec) = spec {
            let text = std::env::var(faults::FAULTS_ENV).unwrap_or_default();
            eprintln!("bound: injecting transport faults into what this process publishes: {text}");
            lcm.set_faults(spec)?;
        }
        Ok(lcm)
    }

    /// Injects `spec`'s faults into every message this connection publishes
    /// from now on (see [`crate::faults`]).
    pub fn set_faults(&mut self, spec: FaultSpec) -> Result<(), BusError> {
        if spec.delays() && self.delay_line.is_none() {
            let socket = self.send.try_clone().map_err(|e| socket_err(&self.url, e))?;
            let (tx, rx) = crossbeam_channel::unbounded();
            let dest = self.dest;
            std::thread::Builder::new()
                .name("lcm-delay".into())
                .spawn(move || delay_line(socket, dest, rx))
                .map_err(|e| socket_err(&self.url, e))?;
            self.delay_line = Some(tx);
        }
        self.faults = Some(Mutex::new(Injector::new(spec)));
        Ok(())
    }

    /// What the injected faults did so far, per channel (empty without faults).
    pub fn fault_counts(&self) -> BTreeMap<String, FaultCounts> {
        self.faults.as_ref().map(|f| f.lock().expect("faults lock").counts.clone()).unwrap_or_default()
    }

    /// Waits up to `timeout` until `ready` says it has what it wants, reading the
    /// socket meanwhile in polled mode; whether it did.
    pub fn wait_until(&self, mut ready: impl FnMut() -> bool, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        loop {
            if ready() {
                return true;
            }
            let Some(left) = end.checked_duration_since(Instant::now()) else { return false };
            match &self.poller {
                Some(poller) => {
                    let mut p = poller.lock().expect("poller lock");
                    let _ = p.socket.set_read_timeout(Some(left.max(Duration::from_micros(1)).min(RECV_POLL)));
                    p.once(&self.shared);
                }
                None => std::thread::sleep(left.min(Duration::from_micros(200))),
            }
        }
    }

    /// The first message of `rx` that `want` accepts, or the notice (on `lost`,
    /// from [`Lcm::subscribe_lost`]) that such a message was lost, within `timeout`.
    /// Messages before it are dropped, as in [`Lcm::recv_until`].
    pub fn recv_until_or_lost<T>(
        &self,
        rx: &Receiver<Received<T>>,
        lost: &Receiver<Received<T>>,
        timeout: Duration,
        want: impl Fn(&T) -> bool,
    ) -> Waited<Received<T>> {
        let mut found = Waited::TimedOut;
        self.wait_until(
            || {
                if let Some(m) = rx.try_iter().find(|m| want(&m.msg)) {
                    found = Waited::Got(m);
                } else if let Some(l) = lost.try_iter().find(|m| want(&m.msg)) {
                    found = Waited::Lost(l);
                }
                !matches!(found, Waited::TimedOut)
            },
            timeout,
        );
        found
    }

    /// The next message of `rx` within `timeout`; in polled mode this reads the
    /// socket meanwhile (dispatching to every subscription).
    pub fn recv_timeout<T>(&self, rx: &Receiver<T>, timeout: Duration) -> Option<T> {
        let Some(poller) = &self.poller else {
            return rx.recv_timeout(timeout).ok();
        };
        let end = Instant::now() + timeout;
        loop {
            if let Ok(m) = rx.try_recv() {
                return Some(m);
            }
            let left = end.checked_duration_since(Instant::now())?;
            let mut p = poller.lock().expect("poller lock");
            let _ = p.socket.set_read_timeout(Some(left.max(Duration::from_micros(1)).min(RECV_POLL)));
            p.once(&self.shared);
        }
    }

    /// The first message of `rx` that `want` accepts within `timeout`; the
    /// ones before it are dropped (a lockstep loop waiting for the answer to
    /// its tick skips answers to older ones).
    pub fn recv_until<T>(&self, rx: &Receiver<T>, timeout: Duration, want: impl Fn(&T) -> bool) -> Option<T> {
        let end = Instant::now() + timeout;
        loop {
            // Past the deadline this still takes what is already queued.
            let m = self.recv_timeout(rx, end.saturating_duration_since(Instant::now()))?;
            if want(&m) {
                return Some(m);
            }
        }
    }

    /// Polled mode: dispatches whatever has arrived, without waiting.
    pub fn pump(&self) {
        if let Some(poller) = &self.poller {
            let mut p = poller.lock().expect("poller lock");
            let _ = p.socket.set_nonblocking(true);
            while p.once(&self.shared) {}
            let _ = p.socket.set_nonblocking(false);
        }
    }

    /// Connects using `--lcm-url`, `$LCM_DEFAULT_URL` or the default.
    pub fn from_env(cli_url: Option<&str>) -> Result<Lcm, BusError> {
        Lcm::new(&LcmUrl::resolve(cli_url)?)
    }

    /// [`Lcm::new_polled`] on `--lcm-url`, `$LCM_DEFAULT_URL` or the default.
    pub fn from_env_polled(cli_url: Option<&str>) -> Result<Lcm, BusError> {
        Lcm::new_polled(&LcmUrl::resolve(cli_url)?)
    }

    pub fn url(&self) -> &LcmUrl {
        &self.url
    }

    /// Encodes and publishes a message (into reused buffers: once warm, a message
    /// that fits one datagram is published without allocating).
    pub fn publish<T: Message>(&self, channel: &str, msg: &T) -> Result<(), BusError> {
        let mut payload = self.payload_buf.lock().expect("payload buffer lock");
        msg.encode_into(&mut payload)?;
        self.publish_raw(channel, &payload)
    }

    /// Publishes already-encoded bytes (through the injected faults, if any).
    pub fn publish_raw(&self, channel: &str, data: &[u8]) -> Result<(), BusError> {
        if !wire::valid_channel(channel) {
            return Err(BusError::BadChannel(channel.to_string()));
        }
        if data.len() > wire::MESSAGE_MAX {
            return Err(BusError::TooLarge { channel: channel.into(), len: data.len(), max: wire::MESSAGE_MAX });
        }
        let fate = self.faults.as_ref().map_or(Fate::Send, |f| f.lock().expect("faults lock").fate(channel));
        match fate {
            Fate::Send => self.send_now(channel, data),
            Fate::Duplicate => {
                self.send_now(channel, data)?;
                self.send_now(channel, data)
            }
            Fate::Drop => self.publish_lost_raw(channel, data),
            Fate::Delay(late) => {
                let seq = self.seq.fetch_add(1, Ordering::Relaxed);
                let datagrams = wire::frame(channel, seq, data);
                let line = self.delay_line.as_ref().expect("a spec with delays starts the delay line");
                let _ = line.send(Late { at: Instant::now() + late, order: u64::from(seq), datagrams });
                Ok(())
            }
        }
    }

    /// Announces that `msg`, meant for `channel`, is lost (on `<channel>_LOST`):
    /// what a lockstep process sends for an output it does not make because its
    /// input was lost, so the next process goes on as it would in real time.
    pub fn publish_lost<T: Message>(&self, channel: &str, msg: &T) -> Result<(), BusError> {
        self.publish_lost_raw(channel, &msg.encode()?)
    }

    fn publish_lost_raw(&self, channel: &str, data: &[u8]) -> Result<(), BusError> {
        self.send_now(&faults::lost_channel(channel), data)
    }

    fn send_now(&self, channel: &str, data: &[u8]) -> Result<(), BusError> {
        let seq = self.seq.fetch_add(1, Ordering::Relaxed);
        let mut datagram = self.datagram_buf.lock().expect("datagram buffer lock");
        if wire::frame_short_into(&mut datagram, channel, seq, data) {
            return self.send_datagram(channel, &datagram);
        }
        for d in wire::frame(channel, seq, data) {
            self.send_datagram(channel, &d)?;
        }
        Ok(())
    }

    fn send_datagram(&self, channel: &str, d: &[u8]) -> Result<(), BusError> {
        self.send.send_to(d, self.dest).map_err(|cause| match cause.raw_os_error() {
            Some(libc::ENETUNREACH) => BusError::NoMulticastRoute { group: self.url.group },
            _ => BusError::Send { channel: channel.into(), cause },
        })?;
        Ok(())
    }

    /// Subscribes to channels matching `pattern` (a regex over the whole
    /// name, as in LCM) with messages decoded as `T`. Messages that do not
    /// decode are dropped and counted in [`ChannelStats::decode_errors`].
    /// The queue keeps the newest `capacity` messages.
    pub fn subscribe<T: Message + Send + 'static>(
        &self,
        pattern: &str,
        capacity: usize,
    ) -> Result<Receiver<Received<T>>, BusError> {
        let (tx, rx) = crossbeam_channel::bounded(capacity.max(1));
        let drain = rx.clone();
        self.add(
            pattern,
            Box::new(move |channel, recv_utime, data| match T::decode(data) {
                Ok(msg) => offer(&tx, &drain, Received { channel: channel.to_string(), recv_utime, msg }),
                Err(e) => Delivery::DecodeFailed(e.to_string()),
            }),
        )?;
        Ok(rx)
    }

    /// The newest message of `channel` (exactly that name), decoded in place: see
    /// [`crate::slot`]. Messages that do not decode are dropped and counted.
    pub fn subscribe_slot<T: Message + Default + Send + 'static>(&self, channel: &str) -> Result<Slot<T>, BusError> {
        let slot = Slot::new();
        let inner = std::sync::Arc::clone(&slot.inner);
        self.add(
            &regex::escape(channel),
            Box::new(move |_, recv_utime, data| match inner.lock().expect("slot lock").offer(data, recv_utime) {
                Ok(()) => Delivery::Delivered,
                Err(e) => Delivery::DecodeFailed(e.to_string()),
            }),
        )?;
        Ok(slot)
    }

    /// Every message of `channel` (exactly that name), decoded, in a queue of the newest
    /// `capacity`: see [`Messages`]. Messages that do not decode are dropped and counted.
    pub fn subscribe_messages<T: Message + Send + 'static>(
        &self,
        channel: &str,
        capacity: usize,
    ) -> Result<Messages<T>, BusError> {
        let (tx, rx) = crossbeam_channel::bounded(capacity.max(1));
        let drain = rx.clone();
        self.add(
            &regex::escape(channel),
            Box::new(move |_, _, data| match T::decode(data) {
                Ok(msg) => offer(&tx, &drain, msg),
                Err(e) => Delivery::DecodeFailed(e.to_string()),
            }),
        )?;
        Ok(Messages(rx))
    }

    /// Waits up to `timeout` for a message in `slot` and takes it into `out`; its
    /// receive time. In polled mode it looks after every datagram, so none is missed.
    pub fn recv_slot<T: Message + Default>(&self, slot: &Slot<T>, out: &mut T, timeout: Duration) -> Option<i64> {
        let mut got = None;
        self.wait_until(
            || {
                got = slot.take(out);
                got.is_some()
            },
            timeout,
        );
        got
    }

    /// The loss notices of `channel` (see [`crate::faults`]), decoded as `T`.
    pub fn subscribe_lost<T: Message + Send + 'static>(
        &self,
        channel: &str,
        capacity: usize,
    ) -> Result<Receiver<Received<T>>, BusError> {
        self.subscribe(&regex::escape(&faults::lost_channel(channel)), capacity)
    }

    /// Subscribes to channels matching `pattern`, undecoded.
    pub fn subscribe_raw(&self, pattern: &str, capacity: usize) -> Result<Receiver<RawMessage>, BusError> {
        let (tx, rx) = crossbeam_channel::bounded(capacity.max(1));
        let drain = rx.clone();
        self.add(
            pattern,
            Box::new(move |channel, recv_utime, data| {
                offer(&tx, &drain, RawMessage { channel: channel.to_string(), recv_utime, data: data.to_vec() })
            }),
        )?;
        Ok(rx)
    }

    fn add(&self, pattern: &str, handler: Handler) -> Result<(), BusError> {
        let anchored = Regex::new(&format!("^(?:{pattern})$"))
            .map_err(|cause| BusError::BadPattern { pattern: pattern.to_string(), cause })?;
        self.shared.subs.lock().expect("subs lock").push(Subscription { pattern: anchored, handler });
        Ok(())
    }

    /// A snapshot of the counters.
    pub fn stats(&self) -> BusStats {
        self.shared.stats.lock().expect("stats lock").clone()
    }
}

impl Drop for Lcm {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Queues `item`, dropping the oldest queued message when the queue is full.
fn offer<T>(tx: &Sender<T>, drain: &Receiver<T>, item: T) -> Delivery {
    match tx.try_send(item) {
        Ok(()) => Delivery::Delivered,
        Err(TrySendError::Full(item)) => {
            let _ = drain.try_recv();
            match tx.try_send(item) {
                Ok(()) | Err(TrySendError::Full(_)) => Delivery::Dropped,
                Err(TrySendError::Disconnected(_)) => Delivery::Closed,
            }
        }
        Err(TrySendError::Disconnected(_)) => Delivery::Closed,
    }
}

fn receive_loop(mut receiver: Receiver_, shared: &Shared) {
    while !shared.stop.load(Ordering::Relaxed) {
        receiver.once(shared);
    }
}

/// Whether any subscription here matches `channel`.
fn wanted(shared: &Shared, channel: &str) -> bool {
    shared.subs.lock().expect("subs lock").iter().any(|s| s.pattern.is_match(channel))
}

fn dispatch(shared: &Shared, channel: &str, recv_utime: i64, payload: &[u8]) {
    // Counted before it is delivered, so whoever holds the message sees it counted.
    {
        let mut stats = shared.stats.lock().expect("stats lock");
        let c = channel_stats(&mut stats, channel);
        c.messages += 1;
        c.bytes += payload.len() as u64;
    }
    // Outcomes tallied on the way (no list of them: this runs for every message).
    let (mut dropped, mut failed) = (0u64, None::<(u64, String)>);
    {
        let mut subs = shared.subs.lock().expect("subs lock");
        subs.retain_mut(|s| {
            if !s.pattern.is_match(channel) {
                return true;
            }
            match (s.handler)(channel, recv_utime, payload) {
                Delivery::Delivered => true,
                Delivery::Closed => false,
                Delivery::Dropped => {
                    dropped += 1;
                    true
                }
                Delivery::DecodeFailed(e) => {
                    let n = failed.as_ref().map_or(0, |f| f.0);
                    failed = Some((n + 1, e));
                    true
                }
            }
        });
    }
    if dropped > 0 || failed.is_some() {
        let mut stats = shared.stats.lock().expect("stats lock");
        let c = channel_stats(&mut stats, channel);
        c.dropped += dropped;
        if let Some((n, e)) = failed {
            c.decode_errors += n;
            c.last_error = Some(e);
        }
    }
}

/// The counters of `channel`, made on its first message (looked up without allocating after).
fn channel_stats<'a>(stats: &'a mut BusStats, channel: &str) -> &'a mut ChannelStats {
    if !stats.channels.contains_key(channel) {
        stats.channels.insert(channel.to_string(), ChannelStats::default());
    }
    stats.channels.get_mut(channel).expect("just made")
}
