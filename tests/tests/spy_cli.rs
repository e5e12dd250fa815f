//! `bound spy`, `bound send`, `--isolated` and the bus errors, as a user runs them.

use bound_bus::{Lcm, LcmUrl};
use bound_tests::sample::sample_json;
use bound_tests::{bound, bound_on, require_private_netns, run_ok, schema, spawn_ready, spy_channel, spy_lines};
use bound_types::bound::{A1Command, UserCommand};
use lcm_codec::Message;
use std::process::Command;

#[test]
fn malformed_traffic_is_counted_and_the_spy_keeps_going() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17631?ttl=0";
    let spy = spawn_ready(bound_on(url).args(["spy", "--once", "--json", "--seconds", "60", "--count", "5"]));
    let lcm = Lcm::new(&url.parse::<LcmUrl>().unwrap()).unwrap();
    let good = UserCommand { mode: UserCommand::MODE_STAND, vx_mps: 1.5, ..Default::default() };
    let bytes = good.encode().unwrap();
    lcm.publish_raw("USER_COMMAND", &bytes[..bytes.len() - 3]).unwrap(); // truncated
    lcm.publish_raw("USER_COMMAND", &[0x5a; 40]).unwrap(); // random bytes
    let mut long = bytes.clone();
    long.extend([1, 2, 3]);
    lcm.publish_raw("USER_COMMAND", &long).unwrap(); // trailing bytes
    lcm.publish_raw("USER_COMMAND", &A1Command::default().encode().unwrap()).unwrap(); // a foreign type
    lcm.publish("USER_COMMAND", &good).unwrap();
    let out = spy.wait_with_output().unwrap();
    assert!(out.status.success());
    let lines = spy_lines(&out.stdout);
    let line = spy_channel(&lines, "USER_COMMAND").expect("channel heard");
    assert_eq!(line["count"], 5);
    assert_eq!(line["malformed"], 2, "truncated and trailing bytes: known fingerprint, bad body");
    assert_eq!(line["unknown"], 1, "the random bytes");
    // The type shown is the latest recognised one, and `last` the latest good message.
    assert_eq!(line["type"], "bound.user_command_t");
    assert_eq!(line["last"]["vx_mps"], 1.5);
    assert_eq!(line["last"]["mode"], 1);
}

#[test]
fn send_rejects_bad_json_with_the_reason() {
    require_private_netns();
    let out = bound_on("udpm://239.255.76.67:17632?ttl=0")
        .args(["send", "X", "--type", "bound.user_command_t", "--json", "{\"mode\": 1}"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a valid bound.user_command_t") && err.contains("missing"), "{err}");
}

#[test]
fn no_multicast_route_says_how_to_fix_it() {
    // A namespace of its own with loopback up but no multicast route.
    let exe = bound().get_program().to_owned();
    let out = Command::new("unshare")
        .args(["-n", "sh", "-c", "ip link set lo up && exec \"$0\" spy --once --seconds 0.2"])
        .arg(&exe)
        .output()
        .expect("unshare (util-linux) is needed");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("multicast route")
            && err.contains("ip route add 224.0.0.0/4 dev lo")
            && err.contains("--isolated"),
        "{err}"
    );
}

#[test]
fn isolated_runs_in_a_namespace_of_its_own() {
    // From a namespace with no route, `--isolated` still works: it makes its own.
    let exe = bound().get_program().to_owned();
    let out = Command::new("unshare")
        .env_remove(bound_bus::isolation::ISOLATED_ENV)
        .args(["-n", "sh", "-c", "ip link set lo up && exec \"$0\" --isolated spy --once --json --seconds 0.2"])
        .arg(&exe)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn sent_messages_show_in_spy_field_by_field() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17633?ttl=0";
    let started = std::time::Instant::now();
    let spy = spawn_ready(bound_on(url).args(["spy", "--once", "--json", "--seconds", "60", "--count", "3"]));
    let schema = schema();
    let json = sample_json(&schema, "bound.sim_truth_t").to_string();
    run_ok(bound_on(url).args(["send", "SIM_TRUTH", "--type", "bound.sim_truth_t", "--json", &json, "--count", "3"]));
    let lines = spy_lines(&spy.wait_with_output().unwrap().stdout);
    // --count: it stopped on the third message, not at the end of its minute.
    assert!(started.elapsed().as_secs_f64() < 30.0, "the spy listened {:?}", started.elapsed());
    let line = spy_channel(&lines, "SIM_TRUTH").expect("heard");
    assert_eq!(line["last"], sample_json(&schema, "bound.sim_truth_t"));
    assert_eq!(line["count"], 3);
}

#[test]
fn spy_gui_builds_a_types_jar_with_every_type() {
    let cache = tempfile::tempdir().unwrap();
    let out = run_ok(bound().env("XDG_CACHE_HOME", cache.path()).args(["spy", "--gui", "--jar-only"]));
    let jar = String::from_utf8(out.stdout).unwrap().trim().to_string();
    let listing = run_ok(Command::new("jar").args(["tf", &jar])).stdout;
    let listing = String::from_utf8_lossy(&listing);
    for s in schema().structs {
        assert!(listing.contains(&format!("bound/{}.class", s.name)), "{} missing from {jar}", s.name);
    }
}
