//! Heap allocations on the bus's hot path, counted (per thread) with a counting
//! allocator: publishing a message that fits one datagram allocates nothing once warm;
//! receiving one allocates only what the decoded message owns (its strings) and the
//! channel name of its `Received`.

use bound_bus::alloc_count::{allocations, Counting};
use bound_bus::isolation::require_private_netns;
use bound_bus::{Lcm, LcmUrl};
use bound_types::bound::{A1Command, A1State, LegPlan};
use std::time::Duration;

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn publishing_allocates_nothing_and_receiving_only_what_the_message_owns() {
    require_private_netns();
    let url: LcmUrl = "udpm://239.255.76.67:17660?ttl=0".parse().unwrap();
    let lcm = Lcm::new_polled(&url).unwrap();
    let states = lcm.subscribe::<A1State>("A1_STATE", 4096).unwrap();
    let plans = lcm.subscribe::<LegPlan>("LEG_PLAN", 4096).unwrap();
    let command = A1Command { kp: [20.0; 12], ..Default::default() };
    let state = A1State { source: "sim".into(), ..Default::default() };
    let n = 500u64;
    let round = || {
        let before = allocations();
        for tick in 0..n as i64 {
            lcm.publish("A1_COMMAND", &A1Command { tick, ..command.clone() }).unwrap();
        }
        let published = allocations() - before;
        for _ in 0..n {
            lcm.publish("A1_STATE", &state).unwrap();
            lcm.publish("LEG_PLAN", &LegPlan::default()).unwrap();
        }
        let before = allocations();
        let (mut got_states, mut got_plans) = (0, 0);
        while got_states < n || got_plans < n {
            if let Some(s) = lcm.recv_timeout(&states, Duration::from_millis(200)) {
                assert_eq!(s.msg.source, "sim");
                got_states += 1;
            } else {
                break;
            }
            got_plans += plans.try_iter().count() as u64;
        }
        let received = allocations() - before;
        (published, received, got_states, got_plans)
    };
    round(); // warm: buffers grown, the stats entries made, the regexes' caches filled
    let (published, received, got_states, got_plans) = round();
    assert_eq!((got_states, got_plans), (n, n), "all arrived on loopback");
    assert_eq!(published, 0, "{published} allocations publishing {n} commands");
    // Per state: its `source` string and the `Received` channel name; per plan (no strings): the name.
    let per_pair = received as f64 / n as f64;
    eprintln!("receiving: {per_pair:.2} allocations per state and plan");
    // At most that many, and at least the states' own (the last plans may still be in
    // flight when the states are all in): a counter that counted nothing fails here.
    assert!((2 * n..=3 * n).contains(&received), "{received} allocations receiving {n} states and {n} plans");
}
