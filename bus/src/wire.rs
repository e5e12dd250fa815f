//! LCM's UDP datagram framing (`LC02` small messages, `LC03` fragments).
//!
//! Pure functions and a reassembler, so that the transport's socket code
//! stays thin and the parsing can be fed arbitrary bytes in tests.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use thiserror::Error;

/// `"LC02"`: a whole message in one datagram.
pub const MAGIC_SHORT: u32 = 0x4c43_3032;
/// `"LC03"`: one fragment of a large message.
pub const MAGIC_LONG: u32 = 0x4c43_3033;
/// Largest channel + NUL + payload sent as one `LC02` datagram.
pub const SHORT_MESSAGE_MAX: usize = 65_499;
/// Payload bytes per `LC03` fragment (the first also carries the channel).
pub const FRAGMENT_DATA_MAX: usize = 65_000;
/// LCM's limit on channel names, bytes.
pub const CHANNEL_MAX: usize = 63;
/// Largest message this transport sends or reassembles.
pub const MESSAGE_MAX: usize = 64 << 20;
const SHORT_HEADER: usize = 8;
const LONG_HEADER: usize = 20;
/// Partial messages kept at once; the oldest is dropped beyond this.
const MAX_PARTIALS: usize = 16;
/// A partial message not completed within this time is dropped.
const PARTIAL_TIMEOUT: Duration = Duration::from_secs(1);

/// Why a datagram was not accepted.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum WireError {
    #[error("datagram of {0} bytes is shorter than an LCM header")]
    Short(usize),
    #[error("unknown magic 0x{0:08x} (not LC02/LC03)")]
    Magic(u32),
    #[error("channel name is not NUL-terminated, longer than 63 bytes, or not UTF-8")]
    Channel,
    #[error("fragment header is inconsistent: {0}")]
    Fragment(&'static str),
}

/// A parsed datagram, borrowing from the received bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Datagram<'a> {
    Short { seq: u32, channel: &'a str, payload: &'a [u8] },
    Fragment(Fragment<'a>),
}

/// One `LC03` fragment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fragment<'a> {
    pub seq: u32,
    /// Payload size of the whole message (the channel not counted).
    pub msg_size: u32,
    /// Where this fragment's data starts in the payload.
    pub offset: u32,
    pub index: u16,
    pub count: u16,
    /// Only fragment 0 carries the channel.
    pub channel: Option<&'a str>,
    pub data: &'a [u8],
}

fn be32(b: &[u8]) -> u32 {
    u32::from_be_bytes(b[..4].try_into().expect("4 bytes"))
}

fn be16(b: &[u8]) -> u16 {
    u16::from_be_bytes(b[..2].try_into().expect("2 bytes"))
}

/// Splits `bytes` at its first NUL into a channel name and the rest.
fn channel_prefix(bytes: &[u8]) -> Result<(&str, &[u8]), WireError> {
    let nul = bytes.iter().take(CHANNEL_MAX + 1).position(|&b| b == 0).ok_or(WireError::Channel)?;
    let channel = std::str::from_utf8(&bytes[..nul]).map_err(|_| WireError::Channel)?;
    Ok((channel, &bytes[nul + 1..]))
}

/// Parses one received datagram.
pub fn parse(d: &[u8]) -> Result<Datagram<'_>, WireError> {
    if d.len() < SHORT_HEADER {
        return Err(WireError::Short(d.len()));
    }
    match be32(d) {
        MAGIC_SHORT => {
            let (channel, payload) = channel_prefix(&d[SHORT_HEADER..])?;
            Ok(Datagram::Short { seq: be32(&d[4..]), channel, payload })
        }
        MAGIC_LONG => {
            if d.len() < LONG_HEADER {
                return Err(WireError::Short(d.len()));
            }
            let (seq, msg_size, offset) = (be32(&d[4..]), be32(&d[8..]), be32(&d[12..]));
            let (index, count) = (be16(&d[16..]), be16(&d[18..]));
            let (channel, data) = if index == 0 {
                let (c, rest) = channel_prefix(&d[LONG_HEADER..])?;
                (Some(c), rest)
            } else {
                (None, &d[LONG_HEADER..])
            };
            if count == 0 || index >= count {
                return Err(WireError::Fragment("fragment number not below the fragment count"));
            }
            if msg_size as usize > MESSAGE_MAX {
                return Err(WireError::Fragment("message size above the limit"));
            }
            if offset as u64 + data.len() as u64 > msg_size as u64 {
                return Err(WireError::Fragment("fragment extends past the message size"));
            }
            Ok(Datagram::Fragment(Fragment { seq, msg_size, offset, index, count, channel, data }))
        }
        other => Err(WireError::Magic(other)),
    }
}

/// Checks a channel name against LCM's rules.
pub fn valid_channel(channel: &str) -> bool {
    !channel.is_empty() && channel.len() <= CHANNEL_MAX && !channel.contains('\0')
}

/// Writes the one `LC02` datagram of `payload` on `channel` into `out` (cleared first,
/// its capacity reused); false, with `out` untouched, when it needs fragments.
pub fn frame_short_into(out: &mut Vec<u8>, channel: &str, seq: u32, payload: &[u8]) -> bool {
    let ch = channel.as_bytes();
    if ch.len() + 1 + payload.len() > SHORT_MESSAGE_MAX {
        return false;
    }
    out.clear();
    out.extend(MAGIC_SHORT.to_be_bytes());
    out.extend(seq.to_be_bytes());
    out.extend(ch);
    out.push(0);
    out.extend(payload);
    true
}

/// The datagrams that carry `payload` on `channel` (one, or `LC03` fragments).
/// The caller checks the channel name and payload size first.
pub fn frame(channel: &str, seq: u32, payload: &[u8]) -> Vec<Vec<u8>> {
    let ch = channel.as_bytes();
    if ch.len() + 1 + payload.len() <= SHORT_MESSAGE_MAX {
        let mut d = Vec::with_capacity(SHORT_HEADER + ch.len() + 1 + payload.len());
        d.extend(MAGIC_SHORT.to_be_bytes());
        d.extend(seq.to_be_bytes());
        d.extend(ch);
        d.push(0);
        d.extend(payload);
        return vec![d];
    }
    let first_room = FRAGMENT_DATA_MAX - ch.len() - 1;
    let rest = payload.len().saturating_sub(first_room);
    let count = 1 + rest.div_ceil(FRAGMENT_DATA_MAX);
    let mut out = Vec::with_capacity(count);
    let mut offset = 0usize;
    for index in 0..count {
        let room = if index == 0 { first_room } else { FRAGMENT_DATA_MAX };
        let end = (offset + room).min(payload.len());
        let channel = (index == 0).then_some(channel);
        out.push(fragment(
            seq,
            payload.len() as u32,
            offset as u32,
            index as u16,
            count as u16,
            channel,
            &payload[offset..end],
        ));
        offset = end;
    }
    out
}

/// One `LC03` datagram as the header says, whatever it claims (the channel goes with fragment 0).
pub fn fragment(
    seq: u32,
    msg_size: u32,
    offset: u32,
    index: u16,
    count: u16,
    channel: Option<&str>,
    data: &[u8],
) -> Vec<u8> {
    let ch = channel.map_or(&[][..], str::as_bytes);
    let mut d = Vec::with_capacity(LONG_HEADER + ch.len() + 1 + data.len());
    d.extend(MAGIC_LONG.to_be_bytes());
    d.extend(seq.to_be_bytes());
    d.extend(msg_size.to_be_bytes());
    d.extend(offset.to_be_bytes());
    d.extend(index.to_be_bytes());
    d.extend(count.to_be_bytes());
    if channel.is_some() {
        d.extend(ch);
        d.push(0);
    }
    d.extend(data);
    d
}

/// Largest message reassembled by default, bytes (bound's messages are a few KiB; a
/// forged fragment may claim up to 64 MiB and must not make a process reserve it).
pub const DEFAULT_MESSAGE_LIMIT: usize = 1 << 20;
/// What a held piece costs beside its bytes (its map entry), for the memory budget.
const PIECE_OVERHEAD: usize = 64;

struct Partial {
    channel: Option<String>,
    /// Pieces received so far, by fragment number: their offset and bytes.
    pieces: HashMap<u16, (u32, Vec<u8>)>,
    count: u16,
    msg_size: u32,
    started: Instant,
    /// Bytes held for this message.
    bytes: usize,
    /// Fragment 0 named a channel nobody here subscribes to: the rest is ignored.
    unwanted: bool,
}

/// Reassembles fragmented messages, keyed by sender and sequence number.
///
/// Bounded in memory: messages above the size limit are refused at their first
/// fragment, a partial holds only the bytes that arrived (never the size a
/// header claims), all partials together hold at most twice the limit (the
/// oldest goes first), at most 16 at once, each for at most 1 s; a message on
/// a channel nobody wants is dropped when its fragment 0 names the channel.
pub struct Reassembler {
    partials: HashMap<(SocketAddr, u32), Partial>,
    limit: usize,
    buffered: usize,
    /// Partial messages dropped (expired, evicted or inconsistent).
    pub dropped: u64,
    /// Messages refused for claiming more than the limit.
    pub oversized: u64,
    /// Messages skipped for their channel (nobody subscribes to it).
    pub unwanted: u64,
}

impl Default for Reassembler {
    fn default() -> Self {
        Reassembler::with_limit(DEFAULT_MESSAGE_LIMIT)
    }
}

impl Reassembler {
    /// Reassembles messages of up to `limit` bytes.
    pub fn with_limit(limit: usize) -> Reassembler {
        Reassembler { partials: HashMap::new(), limit, buffered: 0, dropped: 0, oversized: 0, unwanted: 0 }
    }

    /// Bytes held in partial messages now.
    pub fn buffered_bytes(&self) -> usize {
        self.buffered
    }

    fn remove(&mut self, key: &(SocketAddr, u32)) -> Option<Partial> {
        let p = self.partials.remove(key)?;
        self.buffered -= p.bytes;
        Some(p)
    }

    /// Drops the oldest partial; false when there is none.
    fn evict_oldest(&mut self) -> bool {
        let Some(oldest) = self.partials.iter().min_by_key(|(_, p)| p.started).map(|(k, _)| *k) else {
            return false;
        };
        self.remove(&oldest);
        self.dropped += 1;
        true
    }

    /// Adds a fragment; returns `(channel, payload)` when a message completes.
    /// `wanted` says whether anyone here subscribes to a channel.
    pub fn push(
        &mut self,
        from: SocketAddr,
        f: &Fragment<'_>,
        now: Instant,
        wanted: &dyn Fn(&str) -> bool,
    ) -> Result<Option<(String, Vec<u8>)>, WireError> {
        self.expire(now);
        if f.msg_size as usize > self.limit {
            self.oversized += u64::from(f.index == 0);
            return Err(WireError::Fragment("message larger than this process reassembles"));
        }
        let key = (from, f.seq);
        if !self.partials.contains_key(&key) && self.partials.len() >= MAX_PARTIALS {
            self.evict_oldest();
        }
        let p = self.partials.entry(key).or_insert_with(|| Partial {
            channel: None,
            pieces: HashMap::new(),
            count: f.count,
            msg_size: f.msg_size,
            started: now,
            bytes: 0,
            unwanted: false,
        });
        if p.msg_size != f.msg_size || p.count != f.count {
            self.remove(&key);
            self.dropped += 1;
            return Err(WireError::Fragment("fragments of one message disagree on its size"));
        }
        if let Some(c) = f.channel {
            if !wanted(c) {
                let bytes = std::mem::take(&mut p.bytes);
                p.pieces.clear();
                p.unwanted = true;
                self.buffered -= bytes;
                self.unwanted += 1;
                return Ok(None);
            }
            p.channel = Some(c.to_string());
        }
        if p.unwanted || p.pieces.contains_key(&f.index) {
            return Ok(None);
        }
        let size = f.data.len() + PIECE_OVERHEAD;
        p.pieces.insert(f.index, (f.offset, f.data.to_vec()));
        p.bytes += size;
        self.buffered += size;
        while self.buffered > 2 * self.limit && self.partials.len() > 1 {
            // Over budget: the oldest others go first (this one is the newest data).
            let Some(oldest) =
                self.partials.iter().filter(|(k, _)| **k != key).min_by_key(|(_, p)| p.started).map(|(k, _)| *k)
            else {
                break;
            };
            self.remove(&oldest);
            self.dropped += 1;
        }
        let p = self.partials.get(&key).expect("present");
        if p.pieces.len() < usize::from(p.count) {
            return Ok(None);
        }
        let p = self.remove(&key).expect("present");
        let mut data = vec![0; p.msg_size as usize];
        for (offset, bytes) in p.pieces.values() {
            let start = *offset as usize;
            data[start..start + bytes.len()].copy_from_slice(bytes);
        }
        Ok(p.channel.map(|c| (c, data)))
    }

    fn expire(&mut self, now: Instant) {
        let old: Vec<_> = self
            .partials
            .iter()
            .filter(|(_, p)| now.duration_since(p.started) >= PARTIAL_TIMEOUT)
            .map(|(k, _)| *k)
            .collect();
        for k in old {
            self.remove(&k);
            self.dropped += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn addr() -> SocketAddr {
        "127.0.0.1:5000".parse().unwrap()
    }

    fn deliver(datagrams: &[Vec<u8>]) -> Option<(String, Vec<u8>)> {
        let mut r = Reassembler::default();
        let mut out = None;
        for d in datagrams {
            match parse(d).unwrap() {
                Datagram::Short { channel, payload, .. } => out = Some((channel.to_string(), payload.to_vec())),
                Datagram::Fragment(f) => {
                    if let Some(m) = r.push(addr(), &f, Instant::now(), &|_| true).unwrap() {
                        out = Some(m);
                    }
                }
            }
        }
        out
    }

    #[test]
    fn small_message_is_one_lc02_datagram() {
        let d = frame("CH", 7, b"abc");
        assert_eq!(d.len(), 1);
        assert_eq!(&d[0][..], b"LC02\0\0\0\x07CH\0abc");
    }

    #[test]
    fn large_message_fragments_and_reassembles_in_any_order() {
        let payload: Vec<u8> = (0..200_000u32).map(|i| (i % 251) as u8).collect();
        let mut d = frame("BIG", 1, &payload);
        assert_eq!(d.len(), 4);
        assert!(d.iter().all(|x| x.len() <= 65_507));
        d.reverse();
        assert_eq!(deliver(&d), Some(("BIG".to_string(), payload)));
    }

    #[test]
    fn rejects_malformed_headers() {
        assert_eq!(parse(b"LC0"), Err(WireError::Short(3)));
        assert_eq!(parse(b"XXXX\0\0\0\0A\0"), Err(WireError::Magic(0x5858_5858)));
        assert_eq!(parse(b"LC02\0\0\0\0ABC"), Err(WireError::Channel));
        let mut bad = frame("BIG", 1, &vec![0; 70_000])[1].clone();
        bad[16..18].copy_from_slice(&9u16.to_be_bytes());
        assert!(matches!(parse(&bad), Err(WireError::Fragment(_))));
    }

    /// A fragment 0 of `count` claiming `claimed` bytes, carrying `data`, with sequence `seq`.
    fn claim(seq: u32, channel: &str, claimed: u32, count: u16, data: &[u8]) -> Vec<u8> {
        fragment(seq, claimed, 0, 0, count, Some(channel), data)
    }

    #[test]
    fn the_reassembler_holds_only_what_arrived_within_its_budget() {
        let mut r = Reassembler::with_limit(1 << 20);
        let chunk = vec![1u8; 60_000];
        let push = |r: &mut Reassembler, d: &[u8], wanted: &dyn Fn(&str) -> bool| match parse(d) {
            Ok(Datagram::Fragment(f)) => r.push(addr(), &f, Instant::now(), wanted),
            other => panic!("{other:?}"),
        };
        // Claims above the limit are refused at once and hold nothing.
        for seq in 0..64 {
            assert!(push(&mut r, &claim(seq, "X", 60 << 20, 1000, &chunk), &|_| true).is_err());
        }
        assert_eq!((r.oversized, r.buffered_bytes()), (64, 0));
        // Claims within it hold only their bytes, and at most twice the limit in all.
        for seq in 100..164 {
            assert_eq!(push(&mut r, &claim(seq, "X", 1 << 20, 17, &chunk), &|_| true), Ok(None));
            assert!(r.buffered_bytes() <= 2 << 20, "{} bytes held", r.buffered_bytes());
        }
        assert!(r.dropped >= 48, "older partials evicted: {}", r.dropped);
        // A channel nobody wants: nothing held.
        let held = r.buffered_bytes();
        assert_eq!(push(&mut r, &claim(500, "NOBODY", 1 << 20, 17, &chunk), &|c| c == "X"), Ok(None));
        assert_eq!((r.unwanted, r.buffered_bytes() <= held), (1, true));
        // And a real message still comes through.
        let payload: Vec<u8> = (0..200_000u32).map(|i| (i % 251) as u8).collect();
        let mut out = None;
        for d in frame("X", 9, &payload) {
            if let Ok(Some(m)) = push(&mut r, &d, &|_| true) {
                out = Some(m);
            }
        }
        assert_eq!(out, Some(("X".to_string(), payload)));
    }

    proptest! {
        #[test]
        fn parse_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = parse(&bytes);
        }

        #[test]
        fn random_fragments_never_panic_the_reassembler(
            frags in proptest::collection::vec((any::<u32>(), 0u32..5000, 0u32..5000, 0u16..4, 1u16..4, proptest::collection::vec(any::<u8>(), 0..64)), 1..40)
        ) {
            let mut r = Reassembler::default();
            for (seq, size, off, idx, count, data) in frags {
                let d = fragment(seq % 3, size, off, idx, count, (idx == 0).then_some("C"), &data);
                if let Ok(Datagram::Fragment(f)) = parse(&d) {
                    let _ = r.push(addr(), &f, Instant::now(), &|c| c == "C");
                }
            }
        }

        #[test]
        fn frame_then_parse_round_trips(channel in "[A-Z_]{1,63}", payload in proptest::collection::vec(any::<u8>(), 0..3000)) {
            prop_assert_eq!(deliver(&frame(&channel, 3, &payload)), Some((channel, payload)));
        }
    }
}
