//! Injected transport faults over real sockets (a test program of its own: its
//! threads would count in the memory figures of `transport.rs`).

use bound_bus::isolation::require_private_netns;
use bound_bus::{Lcm, LcmUrl};
use bound_types::bound::A1Command;
use std::time::Duration;

/// Injected faults over real sockets: what is lost is announced on `<CHANNEL>_LOST`
/// (and not delivered), duplicates come twice, late messages are overtaken by later
/// ones, and the counts agree with what a receiver saw.
#[test]
fn injected_faults_lose_double_and_delay_messages_and_announce_losses() {
    require_private_netns();
    let url: LcmUrl = "udpm://239.255.76.67:17650?ttl=0".parse().unwrap();
    let mut tx = Lcm::new(&url).unwrap();
    let rx_lcm = Lcm::new(&url).unwrap();
    let got = rx_lcm.subscribe::<A1Command>("A1_COMMAND", 4096).unwrap();
    let lost = rx_lcm.subscribe_lost::<A1Command>("A1_COMMAND", 4096).unwrap();
    let clean = rx_lcm.subscribe::<A1Command>("LEG_PLAN", 4096).unwrap();
    tx.set_faults("A1_COMMAND:drop=0.1,dup=0.1,reorder=0.1,reorder_ms=5,seed=9".parse().unwrap()).unwrap();
    let n = 1000;
    for tick in 0..n {
        let cmd = A1Command { tick, ..Default::default() };
        tx.publish("A1_COMMAND", &cmd).unwrap();
        tx.publish("LEG_PLAN", &cmd).unwrap();
        // Paced, so the kernel's receive buffer loses none of them (not a wait).
        std::thread::sleep(Duration::from_micros(200));
    }
    let counts = tx.fault_counts()["A1_COMMAND"];
    // Wait until every message sent has arrived (a reordered one leaves up to 5 ms late).
    let (mut ticks, mut lost_ticks, mut clean_n) = (Vec::new(), Vec::new(), 0usize);
    let expected = n as u64 - counts.dropped + counts.duplicated;
    let end = std::time::Instant::now() + Duration::from_secs(30);
    while (ticks.len() as u64) < expected || (lost_ticks.len() as u64) < counts.dropped || clean_n < n as usize {
        assert!(std::time::Instant::now() < end, "not all arrived within 30 s: {} of {expected}", ticks.len());
        ticks.extend(got.try_iter().map(|r| r.msg.tick));
        lost_ticks.extend(lost.try_iter().map(|r| r.msg.tick));
        clean_n += clean.try_iter().count();
        std::thread::sleep(Duration::from_millis(5));
    }
    // Anything more would be a message delivered twice too many.
    ticks.extend(got.try_iter().map(|r| r.msg.tick));
    assert_eq!(lost_ticks.len() as u64, counts.dropped, "every loss is announced: {counts:?}");
    assert!((60..140).contains(&counts.dropped), "about 10 % lost: {counts:?}");
    assert!(lost_ticks.iter().all(|t| !ticks.contains(t)), "a lost message is not delivered");
    assert_eq!(ticks.len() as u64, n as u64 - counts.dropped + counts.duplicated, "{counts:?}");
    let overtaken = ticks.windows(2).filter(|w| w[1] < w[0]).count() as u64;
    assert!(overtaken > 0 && overtaken <= counts.reordered, "{overtaken} overtaken, {counts:?}");
    let doubled = ticks.windows(2).filter(|w| w[1] == w[0]).count() as u64;
    assert!(doubled > 0 && doubled <= counts.duplicated, "{doubled} doubled, {counts:?}");
    assert_eq!(clean_n + clean.try_iter().count(), n as usize, "a channel without a rule is untouched");
}
