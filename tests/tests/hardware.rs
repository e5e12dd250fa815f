//! The real-robot path end to end, on loopback inside the test's private
//! network namespace: the driver over real UDP sockets, the fake robot,
//! launch files, `bound status`, `bound arm` and the live swap.

use bound_bus::Lcm;
use bound_drivers::protocol::{LowCmd, LowState, POS_STOP_F};
use bound_tests::{bound_on, exclusive, require_private_netns, run_ok};
use bound_types::bound::{A1Command, A1State, ProcessStatus, SimTruth, UserCommand};
use bound_types::channels;
use std::net::UdpSocket;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// A supervised child that is stopped (SIGINT, then kill) when the test ends.
struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = Command::new("kill").args(["-INT", &self.0.id().to_string()]).status();
        let end = Instant::now() + Duration::from_secs(5);
        while self.0.try_wait().ok().flatten().is_none() && Instant::now() < end {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start(cmd: &mut Command) -> Proc {
    Proc(cmd.stdin(std::process::Stdio::null()).spawn().expect("spawn bound"))
}

fn bus(url: &str) -> Lcm {
    Lcm::new_polled(&url.parse().unwrap()).unwrap()
}

/// Heartbeats heard within `for_s`, newest per name.
fn heartbeats(lcm: &Lcm, rx: &crossbeam_channel::Receiver<bound_bus::Received<ProcessStatus>>, for_s: f64) -> std::collections::BTreeMap<String, ProcessStatus> {
    let mut m = std::collections::BTreeMap::new();
    let end = Instant::now() + Duration::from_secs_f64(for_s);
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        if let Some(r) = lcm.recv_timeout(rx, left) {
            m.insert(r.msg.name.clone(), r.msg);
        }
    }
    m
}

fn counter(s: &ProcessStatus, name: &str) -> i64 {
    s.counter_names.iter().position(|n| n == name).map_or_else(|| panic!("{} has no counter {name}: {s:?}", s.name), |i| s.counter_values[i])
}

fn user(mode: i8, vx: f32) -> UserCommand {
    UserCommand { utime: bound_bus::now_utime(), mode, template_id: UserCommand::TEMPLATE_SLIP, vx_mps: vx, ..Default::default() }
}

/// A test-owned "robot" socket: receives the driver's LowCmd datagrams.
fn robot_socket() -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200))).unwrap();
    s
}

#[test]
fn the_driver_drops_bad_datagrams_and_publishes_good_ones_over_real_sockets() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17651?ttl=0";
    let robot = robot_socket();
    let lcm = bus(url);
    let states = lcm.subscribe::<A1State>(channels::A1_STATE, 64).unwrap();
    let status = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 64).unwrap();
    let _driver = start(bound_on(url).args(["driver", "--bind", "127.0.0.1:0", "--robot", &robot.local_addr().unwrap().to_string()]));
    let mut buf = [0u8; 2048];
    let (n, driver_addr) = robot.recv_from(&mut buf).expect("the driver sends commands without being asked");
    assert_eq!(n, 610);
    let first = LowCmd::decode(&buf[..n]).expect("a valid LowCmd with its CRC");
    assert!(first.motors.iter().all(|m| m.kp == 0.0 && m.q_rad == POS_STOP_F), "not armed: damping at most");
    let good = LowState::default().encode();
    let mut bad_crc = good;
    bad_crc[400] ^= 0x55;
    for d in [&good[..], &good[..700], &bad_crc[..], &[0u8; 891][..], &good[..]] {
        robot.send_to(d, driver_addr).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut published = Vec::new();
    let end = Instant::now() + Duration::from_millis(500);
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        if let Some(s) = lcm.recv_timeout(&states, left) {
            published.push(s.msg);
        }
    }
    assert_eq!(published.len(), 2, "only the two good datagrams become A1_STATE");
    assert!(published.iter().all(|s| s.source == "a1"));
    assert_eq!((published[0].tick, published[1].tick), (1, 2));
    let hb = heartbeats(&lcm, &status, 1.2);
    let d = &hb["a1-driver"];
    assert_eq!(counter(d, "crc_errors"), 1, "{d:?}");
    assert_eq!(counter(d, "bad_length"), 2, "{d:?}");
    assert_eq!(counter(d, "states"), 2);
    assert!(counter(d, "lost_replies") > 100, "the robot answered only twice");
    assert!(d.detail.contains("disarmed"), "{}", d.detail);
}

#[test]
fn arming_needs_a_confirmation_and_the_watchdog_damps_after_20_ms() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17652?ttl=0";
    let robot = robot_socket();
    let lcm = bus(url);
    let _driver = start(bound_on(url).args(["driver", "--bind", "127.0.0.1:0", "--robot", &robot.local_addr().unwrap().to_string()]));
    let mut buf = [0u8; 2048];
    let (_, driver_addr) = robot.recv_from(&mut buf).unwrap();
    // A robot that answers every command, standing still at the stand pose.
    let mut stand = LowState::default();
    for (i, q) in [0.0f32, 0.67, -1.3].iter().cycle().take(12).enumerate() {
        stand.motors[i].q_rad = *q;
    }
    let answer = stand.encode();
    let (tx, rx) = crossbeam_channel::unbounded::<(Instant, LowCmd)>();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let robot_thread = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                if let Ok((n, from)) = robot.recv_from(&mut buf) {
                    let _ = robot.send_to(&answer, from);
                    if let Ok(c) = LowCmd::decode(&buf[..n]) {
                        let _ = tx.send((Instant::now(), c));
                    }
                }
            }
        })
    };
    let _ = driver_addr;
    let out = bound_on(url).arg("arm").output().unwrap();
    assert!(!out.status.success(), "no terminal, no --yes: refused");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--yes"), "{}", String::from_utf8_lossy(&out.stderr));
    let armed = run_ok(bound_on(url).args(["arm", "--yes"]));
    assert!(String::from_utf8_lossy(&armed.stdout).contains("armed"), "{}", String::from_utf8_lossy(&armed.stdout));
    // Servo commands for 300 ms at 1 kHz, then silence.
    let servo = |tick| A1Command { tick, mode: A1Command::MODE_SERVO, q_des: stand.motors.map(|m| m.q_rad), kp: [30.0; 12], kd: [1.0; 12], ..Default::default() };
    for k in 0..300 {
        lcm.publish(channels::A1_COMMAND, &servo(k)).unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
    let silence = Instant::now();
    std::thread::sleep(Duration::from_millis(100));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    robot_thread.join().unwrap();
    let sent: Vec<(Instant, LowCmd)> = rx.try_iter().collect();
    let servoing = |c: &LowCmd| c.motors.iter().all(|m| m.kp == 30.0);
    let damping = |c: &LowCmd| c.motors.iter().all(|m| m.kp == 0.0 && m.kd == 2.0 && m.q_rad == POS_STOP_F);
    assert!(sent.iter().any(|(_, c)| servoing(c)), "armed: the servo commands reach the robot");
    let last_servo = sent.iter().rev().find(|(_, c)| servoing(c)).unwrap().0;
    let first_damping_after = sent.iter().find(|(t, c)| *t > last_servo && damping(c)).expect("damping after the silence").0;
    let gap_ms = (first_damping_after - silence).as_secs_f64() * 1e3;
    // 20 ms watchdog + one 1 ms cycle; the rest is this shared machine's scheduling.
    assert!(gap_ms < 30.0, "damping {gap_ms:.1} ms after the last command");
    assert!((last_servo - silence).as_secs_f64() * 1e3 > 15.0, "the last command kept acting for the watchdog time");
    assert!(sent.iter().filter(|(t, _)| *t > first_damping_after).all(|(_, c)| damping(c)), "damping until commands return");
    let disarmed = run_ok(bound_on(url).args(["arm", "--disarm"]));
    assert!(String::from_utf8_lossy(&disarmed.stdout).contains("disarmed"));
}

/// Follows SIM_TRUTH while `commands` (time s -> user command) play; returns
/// (time s, truth) samples every 10 ms.
fn drive(lcm: &Lcm, seconds: f64, commands: impl Fn(f64) -> UserCommand) -> Vec<(f64, SimTruth)> {
    let truths = lcm.subscribe::<SimTruth>(channels::SIM_TRUTH, 65_536).unwrap();
    let t0 = Instant::now();
    let mut out = Vec::new();
    let mut last_cmd = t0 - Duration::from_secs(1);
    while t0.elapsed().as_secs_f64() < seconds {
        let t = t0.elapsed().as_secs_f64();
        if last_cmd.elapsed() >= Duration::from_millis(50) {
            lcm.publish(channels::USER_COMMAND, &commands(t)).unwrap();
            last_cmd = Instant::now();
        }
        lcm.pump();
        if let Some(tr) = truths.try_iter().last() {
            if out.last().is_none_or(|(s, _): &(f64, SimTruth)| t - s >= 0.01) {
                out.push((t, tr.msg));
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    out
}

#[test]
fn driver_and_fake_robot_bound_at_1_mps_with_wbc_and_planner() {
    require_private_netns();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17653?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let status = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 256).unwrap();
    let _launch = start(bound_on(url).arg("launch").arg(std::env::var("BOUND_TEST_LAUNCH").unwrap_or("fake".into())).arg("--run-dir").arg(dir.path()));
    // Stand up from lying (0.5 s damping is not needed: no swap), then SLIP ramping to 1 m/s.
    let (stand_s, ramp_mps2, speed) = (3.0, 0.5, 1.0f32);
    let samples = drive(&lcm, 11.0, |t| {
        if t < stand_s {
            user(UserCommand::MODE_STAND, 0.0)
        } else {
            user(UserCommand::MODE_BOUND, (((t - stand_s) * ramp_mps2) as f32).min(speed))
        }
    });
    let hb = heartbeats(&lcm, &status, 1.2);
    let logs = || std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().path()).filter_map(|p| std::fs::read_to_string(&p).ok().map(|t| format!("--- {}\n{t}", p.display()))).filter(|t| t.len() < 5000).collect::<String>();
    assert!(samples.len() > 500, "SIM_TRUTH from the fake robot: {} samples\n{}", samples.len(), logs());
    let fell = samples.iter().find(|(_, t)| t.p_world_m[2] < 0.15 && t.quat[0].abs() < 0.9).map(|(s, _)| *s);
    let standing_z = samples.iter().filter(|(s, _)| (2.5..3.0).contains(s)).map(|(_, t)| t.p_world_m[2]).fold(f64::NAN, f64::max);
    assert!(standing_z > 0.25, "stood up from lying over the protocol: trunk at {standing_z:.3} m\n{}", logs());
    let last: Vec<f64> = samples.iter().filter(|(s, _)| *s >= 8.0).map(|(_, t)| t.v_world_mps[0]).collect();
    let mean = last.iter().sum::<f64>() / last.len() as f64;
    let d = &hb["a1-driver"];
    eprintln!("driver: {} | {:?}", d.detail, d.counter_names.iter().zip(&d.counter_values).collect::<Vec<_>>());
    assert_eq!(fell, None, "fell at {fell:?} s\n{}", logs());
    assert!((mean - 1.0).abs() < 0.25, "bounded at {mean:.2} m/s over the last 3 s for 1 m/s commanded");
    assert_eq!(counter(d, "crc_errors"), 0);
    assert_eq!(counter(d, "trips"), 0, "{}", d.detail);
}
