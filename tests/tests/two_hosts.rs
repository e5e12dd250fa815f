//! A second computer: the planner in a network namespace of its own, joined to the
//! test's by a veth pair, multicast routed over it with ttl=1, as on a LAN. The stack
//! bounds across the link in lockstep, message for message as in process.

use bound_tests::{bound, bound_on, exclusive, require_private_netns, run_ok};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The group the link carries (a /32 route over the veth; the rest stays on loopback,
/// where the other tests of this namespace are).
const GROUP: &str = "239.255.77.1";
const PORT: u16 = 17781;
/// How long the two sides wait for each other to set up the link, s.
const LINK_WAIT_S: f64 = 10.0;

fn sh(cmd: &str) {
    let ok = Command::new("sh").arg("-c").arg(cmd).status().unwrap().success();
    assert!(ok, "{cmd}");
}

/// The planner on "the other computer": a new network namespace that waits for its end
/// of the link, configures it, and runs `bound planner --lockstep` on it.
fn remote_planner(url: &str, log: &std::path::Path, extra: &str) -> std::process::Child {
    let exe = bound().get_program().to_owned();
    // Waits at most LINK_WAIT_S for its end of the link, then gives up (a test that never
    // made the link must fail, not hang).
    let polls = (LINK_WAIT_S / 0.05) as u32;
    let script = format!(
        "n=0; while ! ip link show veth-b >/dev/null 2>&1; do n=$((n+1)); \
         if [ $n -gt {polls} ]; then echo 'no veth-b after {LINK_WAIT_S} s' >&2; exit 1; fi; sleep 0.05; done; \
         ip link set lo up && ip addr add 10.77.0.2/24 dev veth-b && ip link set veth-b up && \
         ip route add {GROUP}/32 dev veth-b && exec {} --lcm-url '{url}' planner {extra}",
        exe.display()
    );
    let out = std::fs::File::create(log).unwrap();
    Command::new("unshare")
        .args(["-n", "sh", "-c", &script])
        .env(bound_bus::isolation::ISOLATED_ENV, "1")
        .stdin(Stdio::null())
        .stdout(out.try_clone().unwrap())
        .stderr(out)
        .spawn()
        .unwrap()
}

/// The veth pair to the planner's namespace, and the route of [`GROUP`] over it; removed on drop.
struct Link;

impl Link {
    /// Makes the link to `remote`'s namespace and returns once the planner there is heard
    /// over it on `url` (its first heartbeat).
    fn to(remote: &std::process::Child, url: &str) -> Link {
        // `unshare` has the new namespace only once it has called unshare(2): a link made
        // before that lands in this namespace, and the planner waits for it in vain.
        let own = std::fs::read_link("/proc/self/ns/net").unwrap();
        let deadline = Instant::now() + Duration::from_secs_f64(LINK_WAIT_S);
        while std::fs::read_link(format!("/proc/{}/ns/net", remote.id())).ok().is_none_or(|ns| ns == own) {
            assert!(
                Instant::now() < deadline,
                "the planner's process has no namespace of its own after {LINK_WAIT_S} s"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        sh(&format!("ip link add veth-a type veth peer name veth-b netns {}", remote.id()));
        sh("ip addr add 10.77.0.1/24 dev veth-a && ip link set veth-a up");
        sh(&format!("ip route add {GROUP}/32 dev veth-a"));
        let link = Link;
        bound_tests::live::await_heartbeats(&bound_tests::live::bus(url), &["planner"], bound_tests::wait::START);
        link
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        let _ = Command::new("sh").arg("-c").arg(format!("ip route del {GROUP}/32; ip link del veth-a")).status();
    }
}

#[test]
fn the_planner_on_another_host_bounds_the_robot_in_lockstep() {
    require_private_netns();
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let url = format!("udpm://{GROUP}:{PORT}?ttl=1");
    let mut planner = remote_planner(&url, &dir.path().join("planner.log"), "--lockstep");
    let link = Link::to(&planner, &url);
    let common = ["run", "--speed", "1", "--stand", "0.5", "--duration", "1.5"];
    let inproc = dir.path().join("in.lcm");
    run_ok(bound().args(common).arg("--log").arg(&inproc));
    let over = dir.path().join("over.lcm");
    let started = Instant::now();
    let out = bound_on(&url)
        .args(common)
        .args(["--over-lcm", "--external", "planner", "--run-dir"])
        .arg(dir.path().join("run"))
        .arg("--log")
        .arg(&over)
        .output()
        .unwrap();
    let wall = started.elapsed();
    let _ = planner.kill();
    let _ = planner.wait();
    drop(link);
    let planner_log = std::fs::read_to_string(dir.path().join("planner.log")).unwrap_or_default();
    assert!(out.status.success(), "{}\nplanner: {planner_log}", String::from_utf8_lossy(&out.stderr));
    let payloads = |p: &std::path::Path, ch: &str| -> Vec<Vec<u8>> {
        bound_bus::log::LogReader::open(p)
            .unwrap()
            .map(|e| e.unwrap())
            .filter(|e| e.channel == ch)
            .map(|e| e.data)
            .collect()
    };
    for ch in ["A1_STATE", "A1_COMMAND", "STATE_ESTIMATE", "LEG_PLAN"] {
        let (a, b) = (payloads(&inproc, ch), payloads(&over, ch));
        assert!(!a.is_empty() && b.len() >= a.len(), "{ch}: {} across the link, {} in process", b.len(), a.len());
        if ch != "LEG_PLAN" {
            let first = a.iter().zip(&b).position(|(x, y)| x != y);
            assert_eq!(first, None, "{ch}: across the link and in process differ at message {first:?}");
        }
    }
    // For the README: the same run with every process on this host.
    let started = Instant::now();
    let local_log = dir.path().join("local.lcm");
    run_ok(
        bound_on(&format!("udpm://239.255.76.67:{PORT}?ttl=0"))
            .args(common)
            .args(["--over-lcm", "--run-dir"])
            .arg(dir.path().join("local"))
            .arg("--log")
            .arg(&local_log),
    );
    let local = started.elapsed();
    eprintln!(
        "2 s of bounding in lockstep: {:.2} s wall with the planner across the link, {:.2} s on one host; \
         estimate -> plan p50 {:.0} us across the link, {:.0} us on one host",
        wall.as_secs_f64(),
        local.as_secs_f64(),
        plan_delay_p50_us(&over),
        plan_delay_p50_us(&local_log)
    );
}

/// The median time from a STATE_ESTIMATE to the LEG_PLAN of its tick, as the run's
/// logger (on this host) received them, µs: the planner's round trip.
fn plan_delay_p50_us(log: &std::path::Path) -> f64 {
    let tick = |d: &[u8]| i64::from_be_bytes(d[16..24].try_into().unwrap());
    let mut estimate_at = std::collections::HashMap::new();
    let mut delays = Vec::new();
    for e in bound_bus::log::LogReader::open(log).unwrap().map(|e| e.unwrap()) {
        match e.channel.as_str() {
            "STATE_ESTIMATE" => {
                estimate_at.insert(tick(&e.data), e.utime);
            }
            "LEG_PLAN" => {
                if let Some(t) = estimate_at.get(&tick(&e.data)) {
                    delays.push((e.utime - t) as f64);
                }
            }
            _ => {}
        }
    }
    delays.sort_by(f64::total_cmp);
    delays.get(delays.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Real time across the link: sim and wbc here under `bound launch`, the planner on the
/// other host; the robot stands up and bounds at 1 m/s.
#[test]
fn the_planner_on_another_host_bounds_the_robot_in_real_time() {
    use bound_tests::live::{bus, drive, start_ready, user};
    use bound_types::bound::UserCommand;
    require_private_netns();
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let url = format!("udpm://{GROUP}:{}?ttl=1", PORT + 1);
    let mut planner = remote_planner(&url, &dir.path().join("planner.log"), "--realtime");
    let link = Link::to(&planner, &url);
    let file = dir.path().join("here.toml");
    std::fs::write(
        &file,
        "[launch]\nsource = \"sim\"\n[[process]]\nname = \"wbc\"\ncommand = [\"wbc\", \"--realtime\"]\n\
         [[process]]\nname = \"sim\"\nsource = \"sim\"\ncommand = [\"sim\", \"--realtime\"]\n",
    )
    .unwrap();
    let lcm = bus(&url);
    let launch =
        start_ready(&lcm, bound_on(&url).arg("launch").arg(&file).arg("--run-dir").arg(dir.path()), &["sim", "wbc"]);
    let samples =
        drive(
            &lcm,
            8.0,
            |t| if t < 3.0 { user(UserCommand::MODE_STAND, 0.0) } else { user(UserCommand::MODE_BOUND, 1.0) },
        );
    drop(launch);
    let _ = planner.kill();
    let _ = planner.wait();
    drop(link);
    let v: Vec<f64> = samples.iter().filter(|(t, _)| *t > 6.0).map(|(_, s)| s.v_world_mps[0]).collect();
    let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
    let lowest = samples.iter().filter(|(t, _)| *t > 2.5).map(|(_, s)| s.p_world_m[2]).fold(f64::MAX, f64::min);
    eprintln!("real time across the link: {mean:.2} m/s held at 1 m/s, lowest trunk {lowest:.3} m");
    assert!(lowest > 0.2, "stayed up: {lowest:.3} m");
    assert!((mean - 1.0).abs() < 0.3, "bounding across the link: {mean:.2} m/s");
}
