//! The sim process on a real bus (private namespace): lockstep equals
//! in-process bit for bit, real time paces 1 kHz, timeouts and controls work.

use bound_bus::isolation::require_private_netns;
use bound_bus::{Lcm, LcmUrl};
use bound_model::stand_q_all;
use bound_sim::process::{run, Clock, RunOptions};
use bound_sim::{Sim, SimConfig};
use bound_types::bound::{A1Command, A1State, SimControl};
use bound_types::channels;
use lcm_codec::Message;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// These tests time the loop: they run one at a time, so that they do not
/// take each other's cores.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn bus(port: u16) -> LcmUrl {
    require_private_netns();
    format!("udpm://239.255.76.67:{port}?ttl=0").parse().unwrap()
}

/// A deterministic controller: stand PD plus a tick-dependent wiggle.
fn controller(s: &A1State) -> A1Command {
    let mut c = Sim::hold_command(&stand_q_all(), 200.0, 4.0);
    c.tick = s.tick;
    c.tau_ff[(s.tick as usize / 50) % 12] = ((s.tick % 23) as f32 - 11.0) * 0.4;
    c
}

fn sim_with(overrides: &str) -> Sim {
    let cfg = SimConfig::from_config(&bound_config::Config::with_overrides(overrides, "test").unwrap()).unwrap();
    Sim::new(cfg, bound_model::Robot::a1()).unwrap()
}

#[test]
fn lockstep_over_lcm_equals_in_process_bit_for_bit() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    const STEPS: u64 = 1500;
    // In process.
    let mut sim = Sim::a1_default();
    let mut expected = vec![sim.state().encode().unwrap()];
    for _ in 0..STEPS {
        let cmd = controller(&A1State::decode(expected.last().unwrap()).unwrap());
        expected.push(sim.step(&cmd).encode().unwrap());
    }
    // Over the bus: the sim loop in one thread, the controller answering each state here.
    let url = bus(17701);
    let sim_bus = Lcm::new(&url).unwrap();
    let ctl_bus = Lcm::new(&url).unwrap();
    let states = ctl_bus.subscribe::<A1State>(channels::A1_STATE, 4096).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let handle = std::thread::spawn(move || {
        run(Sim::a1_default(), &sim_bus, &RunOptions { clock: Clock::Lockstep, max_steps: Some(STEPS) }, &stop).unwrap()
    });
    let mut got = Vec::new();
    while got.len() < expected.len() {
        let s = states.recv_timeout(Duration::from_secs(5)).expect("a state arrives").msg;
        got.push(s.encode().unwrap());
        if (s.tick as u64) < STEPS {
            ctl_bus.publish(channels::A1_COMMAND, &controller(&s)).unwrap();
        }
    }
    let report = handle.join().unwrap();
    assert_eq!(report.lockstep_timeouts, 0);
    assert_eq!(report.steps, STEPS);
    assert_eq!(got.len(), expected.len());
    let first_diff = got.iter().zip(&expected).position(|(a, b)| a != b);
    assert_eq!(first_diff, None, "lockstep over LCM differs from in-process at tick {first_diff:?}");
}

/// Real time: the loop paces itself to 1 kHz of wall time, apart from the time it reports
/// lost to overruns, and publishes every step through them. How many overruns a loaded
/// machine causes is a figure (`bound sim` prints it at its end, and its heartbeat carries
/// the time lost), not this test's verdict; the counting itself is tested on a synthetic clock (`process::tests`).
#[test]
fn real_time_paces_1_khz_and_reports_its_overruns() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let url = bus(17702);
    let lcm = Lcm::new(&url).unwrap();
    let listener = Lcm::new(&url).unwrap();
    let states = listener.subscribe_raw(channels::A1_STATE, 4096).unwrap();
    let stop = AtomicBool::new(false);
    let report =
        run(Sim::a1_default(), &lcm, &RunOptions { clock: Clock::RealTime, max_steps: Some(1000) }, &stop).unwrap();
    // Paced by the wall clock: 1 s for 1000 steps, plus what the overruns lost (each one
    // re-anchors the clock rather than catching up in a burst). This is arithmetic on the
    // loop's own clock, true on a busy machine as on an idle one.
    let paced = report.wall_s - report.overrun_lost_s;
    assert!((paced - 1.0).abs() < 0.03, "1000 steps took {} s: {report:?}", report.wall_s);
    assert_eq!(report.overruns == 0, report.overrun_lost_s == 0.0, "{report:?}");
    let got = (0..1001).take_while(|_| states.recv_timeout(Duration::from_secs(10)).is_ok()).count();
    assert_eq!(got, 1001, "one state per step, plus the initial one: {report:?}");
}

#[test]
fn lockstep_timeouts_are_counted_and_the_sim_goes_on() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let url = bus(17703);
    let lcm = Lcm::new(&url).unwrap();
    let sim = sim_with("[sim]\nlockstep_timeout_s = 0.02\n");
    let stop = AtomicBool::new(false);
    let report = run(sim, &lcm, &RunOptions { clock: Clock::Lockstep, max_steps: Some(10) }, &stop).unwrap();
    assert_eq!((report.steps, report.lockstep_timeouts), (10, 10));
}

#[test]
fn sim_control_resets_and_pushes_over_the_bus() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let url = bus(17704);
    let sim_bus = Lcm::new(&url).unwrap();
    let ops = Lcm::new(&url).unwrap();
    let truth = ops.subscribe::<bound_types::bound::SimTruth>(channels::SIM_TRUTH, 8192).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = Arc::clone(&stop);
    let handle = std::thread::spawn(move || {
        run(Sim::a1_default(), &sim_bus, &RunOptions { clock: Clock::RealTime, max_steps: None }, &stop2).unwrap()
    });
    // The sim listens once its first state is out.
    truth.recv_timeout(Duration::from_secs(30)).expect("the sim's first SIM_TRUTH");
    // A hard sideways push on an unpowered robot moves it; a reset puts it back at tick 0.
    ops.publish(
        channels::SIM_CONTROL,
        &SimControl {
            command: SimControl::PUSH,
            push_force_world_n: [0.0, 400.0, 0.0],
            push_duration_s: 0.3,
            ..Default::default()
        },
    )
    .unwrap();
    let moved = |t: &bound_types::bound::SimTruth| t.p_world_m[1] > 0.02;
    let pushed = ops.recv_until(&truth, Duration::from_secs(10), |t| moved(&t.msg));
    assert!(pushed.is_some(), "the push moved the base 2 cm sideways within 10 s");
    ops.publish(channels::SIM_CONTROL, &SimControl { command: SimControl::RESET_STAND, ..Default::default() }).unwrap();
    let reset = ops.recv_until(&truth, Duration::from_secs(10), |t| t.msg.tick == 0).expect("a reset state at tick 0");
    assert!(reset.msg.p_world_m[1].abs() < 1e-9, "reset puts the base back at the origin");
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    handle.join().unwrap();
}

#[test]
fn pause_stops_the_steps_and_resume_goes_on() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let url = bus(17705);
    let sim_bus = Lcm::new(&url).unwrap();
    let ops = Lcm::new(&url).unwrap();
    let states = ops.subscribe::<A1State>(channels::A1_STATE, 65_536).unwrap();
    let status = ops.subscribe::<bound_types::bound::ProcessStatus>(channels::BOUND_STATUS, 256).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = Arc::clone(&stop);
    let handle = std::thread::spawn(move || {
        run(Sim::a1_default(), &sim_bus, &RunOptions { clock: Clock::RealTime, max_steps: None }, &stop2).unwrap()
    });
    let next = || states.recv_timeout(Duration::from_secs(30)).expect("a state").msg;
    let first = next();
    ops.publish(channels::SIM_CONTROL, &SimControl { command: SimControl::PAUSE, ..Default::default() }).unwrap();
    // The sim says it paused in its next heartbeat (within half a second). States and
    // heartbeats leave its one socket in order, so every state stepped before the pause is
    // in the queue by then.
    let said_paused =
        ops.recv_until(&status, Duration::from_secs(30), |s| s.msg.name == "sim" && s.msg.detail.contains("paused"));
    assert!(said_paused.is_some(), "the sim's heartbeat said it paused");
    let last_before = states.try_iter().last().map_or(first.tick, |s| s.msg.tick);
    // The behaviour under test: nothing steps while paused (this sleep is the pause).
    std::thread::sleep(Duration::from_millis(300));
    let while_paused = states.try_iter().count();
    ops.publish(channels::SIM_CONTROL, &SimControl { command: SimControl::RESUME, ..Default::default() }).unwrap();
    let resumed: Vec<i64> = (0..100).map(|_| next().tick).collect();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    handle.join().unwrap();
    assert_eq!(while_paused, 0, "states while paused");
    // Resume goes on from the tick it paused at: no step skipped or hidden.
    let expected: Vec<i64> = (last_before + 1..last_before + 101).collect();
    assert_eq!(resumed, expected, "stepping again after resume, from tick {last_before}");
}
