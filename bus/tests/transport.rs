//! The transport over real sockets. Each test uses its own port, so tests
//! running in parallel in one namespace do not hear each other.

use bound_bus::isolation::require_private_netns;
use bound_bus::{Lcm, LcmUrl};
use bound_types::bound::{A1Command, ProcessStatus};
use lcm_codec::Message;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

const WAIT: Duration = Duration::from_secs(2);

fn bus(port: u16) -> (Lcm, LcmUrl) {
    require_private_netns();
    let url: LcmUrl = format!("udpm://239.255.76.67:{port}?ttl=0").parse().unwrap();
    (Lcm::new(&url).unwrap(), url)
}

/// Waits until `cond` holds or the time is up.
fn eventually(mut cond: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + WAIT;
    while Instant::now() < end {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    cond()
}

#[test]
fn typed_publish_and_subscribe() {
    let (lcm, _) = bus(17601);
    let rx = lcm.subscribe::<A1Command>("A1_COMMAND", 8).unwrap();
    let cmd = A1Command { tick: 42, mode: A1Command::MODE_SERVO, kp: [3.5; 12], ..Default::default() };
    lcm.publish("A1_COMMAND", &cmd).unwrap();
    let got = rx.recv_timeout(WAIT).expect("message arrives");
    assert_eq!((got.channel.as_str(), &got.msg), ("A1_COMMAND", &cmd));
    let stats = lcm.stats();
    assert_eq!(stats.channels["A1_COMMAND"].messages, 1);
}

#[test]
fn patterns_are_anchored_regexes() {
    let (lcm, _) = bus(17602);
    let rx = lcm.subscribe_raw("A1_.*", 8).unwrap();
    lcm.publish_raw("XA1_STATE", b"x").unwrap();
    lcm.publish_raw("A1_STATE", b"y").unwrap();
    let got = rx.recv_timeout(WAIT).unwrap();
    assert_eq!(got.channel, "A1_STATE");
    assert!(rx.recv_timeout(Duration::from_millis(100)).is_err());
}

#[test]
fn malformed_traffic_is_counted_and_never_stops_delivery() {
    let (lcm, url) = bus(17603);
    let rx = lcm.subscribe::<A1Command>("CMD", 8).unwrap();
    let good = A1Command { tick: 7, ..Default::default() }.encode().unwrap();
    // A foreign type, a truncated message, random bytes, and bad framing.
    let foreign = ProcessStatus::default().encode().unwrap();
    lcm.publish_raw("CMD", &foreign).unwrap();
    lcm.publish_raw("CMD", &good[..good.len() - 5]).unwrap();
    lcm.publish_raw("CMD", &[0xde, 0xad, 0xbe, 0xef]).unwrap();
    let raw = UdpSocket::bind("0.0.0.0:0").unwrap();
    raw.send_to(b"not an LCM datagram", (url.group, url.port)).unwrap();
    raw.send_to(b"LC02\0\0\0\0NO_NUL", (url.group, url.port)).unwrap();
    lcm.publish_raw("CMD", &good).unwrap();
    let got = rx.recv_timeout(WAIT).expect("the valid message still arrives");
    assert_eq!(got.msg.tick, 7);
    assert!(
        eventually(|| {
            let s = lcm.stats();
            s.channels["CMD"].decode_errors == 3 && s.malformed_datagrams == 2
        }),
        "{:?}",
        lcm.stats()
    );
    assert!(lcm.stats().channels["CMD"].last_error.is_some());
}

#[test]
fn large_messages_are_fragmented_and_reassembled() {
    let (lcm, _) = bus(17604);
    let rx = lcm.subscribe_raw("BIG", 2).unwrap();
    let payload: Vec<u8> = (0..300_000u32).map(|i| (i * 7 % 256) as u8).collect();
    lcm.publish_raw("BIG", &payload).unwrap();
    assert_eq!(rx.recv_timeout(WAIT).unwrap().data, payload);
}

#[test]
fn a_full_queue_keeps_the_newest_and_counts_drops() {
    let (lcm, _) = bus(17605);
    let rx = lcm.subscribe_raw("Q", 2).unwrap();
    for i in 0..5u8 {
        lcm.publish_raw("Q", &[i]).unwrap();
    }
    assert!(eventually(|| lcm.stats().channels.get("Q").is_some_and(|c| c.messages == 5)));
    let kept: Vec<u8> = rx.try_iter().map(|m| m.data[0]).collect();
    assert_eq!(kept, vec![3, 4]);
    assert_eq!(lcm.stats().channels["Q"].dropped, 3);
}

#[test]
fn two_connections_on_one_port_both_hear() {
    let (a, url) = bus(17606);
    let b = Lcm::new(&url).unwrap();
    let ra = a.subscribe_raw("X", 4).unwrap();
    let rb = b.subscribe_raw("X", 4).unwrap();
    b.publish_raw("X", b"hello").unwrap();
    assert_eq!(ra.recv_timeout(WAIT).unwrap().data, b"hello");
    assert_eq!(rb.recv_timeout(WAIT).unwrap().data, b"hello");
}

#[test]
fn bad_channel_names_are_refused() {
    let (lcm, _) = bus(17607);
    assert!(lcm.publish_raw("", b"").is_err());
    assert!(lcm.publish_raw(&"C".repeat(64), b"").is_err());
    assert!(lcm.subscribe_raw("(", 1).unwrap_err().to_string().contains("bad channel pattern"));
}

#[test]
fn a_polled_connection_receives_in_the_callers_thread() {
    require_private_netns();
    let url: LcmUrl = "udpm://239.255.76.67:17608?ttl=0".parse().unwrap();
    let polled = Lcm::new_polled(&url).unwrap();
    let sender = Lcm::new(&url).unwrap();
    let cmds = polled.subscribe::<A1Command>("CMD", 8).unwrap();
    let other = polled.subscribe_raw("OTHER", 8).unwrap();
    sender.publish_raw("OTHER", b"x").unwrap();
    sender.publish("CMD", &A1Command { tick: 3, ..Default::default() }).unwrap();
    // Nothing is read until the caller waits or pumps (the behaviour under test: 50 ms in
    // which nothing reads).
    std::thread::sleep(Duration::from_millis(50));
    assert!(cmds.try_recv().is_err());
    let got = polled.recv_timeout(&cmds, WAIT).expect("the command arrives");
    assert_eq!(got.msg.tick, 3);
    assert_eq!(other.try_recv().unwrap().data, b"x", "dispatched on the way");
    sender.publish_raw("OTHER", b"y").unwrap();
    assert!(
        eventually(|| {
            polled.pump();
            other.try_recv().is_ok_and(|m| m.data == b"y")
        }),
        "a pump dispatches what has arrived"
    );
    assert!(polled.recv_timeout(&cmds, Duration::from_millis(30)).is_none(), "a timeout, not a hang");
}

/// This process's `key` memory figure from /proc/self/status (VmRSS, VmSize), KiB.
fn mem_kib(key: &str) -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with(key)).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// An `LC03` fragment 0 claiming a message of `claimed` bytes in `count` fragments.
fn forged_fragment(seq: u32, channel: &str, claimed: u32, count: u16, data: &[u8]) -> Vec<u8> {
    bound_bus::wire::fragment(seq, claimed, 0, 0, count, Some(channel), data)
}

/// Forged fragments cannot make a listener reserve what they claim: 64 claiming 60 MiB each
/// (which made a listening wbc reserve 960 MiB) are refused and counted, 64 claiming 1 MiB on
/// a subscribed channel hold no more than the budget, fragments on a channel nobody here
/// subscribes to are skipped, and a real large message still arrives.
#[test]
fn forged_fragments_do_not_grow_memory() {
    let (lcm, url) = bus(17610);
    let rx = lcm.subscribe_raw("BIG", 2).unwrap();
    let sender = UdpSocket::bind("0.0.0.0:0").unwrap();
    let (rss_before, size_before) = (mem_kib("VmRSS:"), mem_kib("VmSize:"));
    let chunk = vec![7u8; 60_000];
    for seq in 0..64u32 {
        sender.send_to(&forged_fragment(seq, "BIG", 60 << 20, 1000, &chunk), (url.group, url.port)).unwrap();
        sender.send_to(&forged_fragment(1000 + seq, "BIG", 1 << 20, 17, &chunk), (url.group, url.port)).unwrap();
        sender.send_to(&forged_fragment(2000 + seq, "OTHER", 1 << 20, 17, &chunk), (url.group, url.port)).unwrap();
        // Paced, so the kernel's receive buffer loses none of them.
        std::thread::sleep(Duration::from_millis(3));
    }
    assert!(
        eventually(|| {
            let s = lcm.stats();
            s.oversized_messages == 64 && s.unwanted_messages == 64
        }),
        "{:?}",
        lcm.stats()
    );
    let grown_kib = mem_kib("VmRSS:").saturating_sub(rss_before);
    assert!(grown_kib < 8 * 1024, "forged fragments grew this process by {grown_kib} KiB resident");
    // Reserved, not only resident: claims used to be allocated whole (untouched pages are not resident).
    let reserved_kib = mem_kib("VmSize:").saturating_sub(size_before);
    assert!(reserved_kib < 64 * 1024, "forged fragments reserved {reserved_kib} KiB");
    let payload: Vec<u8> = (0..300_000u32).map(|i| (i * 7 % 256) as u8).collect();
    lcm.publish_raw("BIG", &payload).unwrap();
    assert_eq!(rx.recv_timeout(WAIT).unwrap().data, payload);
    // A URL with a smaller limit refuses what the default takes.
    let small: LcmUrl = "udpm://239.255.76.67:17611?ttl=0&max_message_bytes=100000".parse().unwrap();
    let (a, b) = (Lcm::new(&small).unwrap(), Lcm::new(&small).unwrap());
    let rb = b.subscribe_raw("BIG", 2).unwrap();
    a.publish_raw("BIG", &payload).unwrap();
    assert!(rb.recv_timeout(Duration::from_millis(500)).is_err());
    assert!(eventually(|| b.stats().oversized_messages == 1), "{:?}", b.stats());
}
