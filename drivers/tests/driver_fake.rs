//! The driver against the fake robot, in one process and without sockets:
//! the datagrams go straight from one core to the other, so these tests
//! exercise the whole protocol path (encode, CRC, fixed point, motor law)
//! deterministically.

use bound_drivers::driver::Driver;
use bound_drivers::fake::FakeRobot;
use bound_drivers::protocol::{cmd, LowCmd, LowState, MODE_SERVO, POS_STOP_F};
use bound_drivers::safety::Output;
use bound_drivers::DriverConfig;
use bound_model::Robot;
use bound_sim::{Sim, SimConfig, StartPose};
use bound_types::bound::{A1Command, DriverControl, UserCommand};
use bound_wbc::Wbc;

fn fake(pose: StartPose) -> FakeRobot {
    let mut cfg = SimConfig::from_config(&bound_config::Config::defaults()).unwrap();
    cfg.start_pose = pose;
    FakeRobot::new(Sim::new(cfg, Robot::a1()).unwrap())
}

fn driver(armed: bool) -> Driver {
    Driver::new(DriverConfig::defaults(), &Robot::a1(), armed)
}

#[test]
fn bad_crc_and_short_datagrams_are_dropped_and_counted() {
    let mut d = driver(false);
    let good = LowState::default().encode();
    assert!(d.on_datagram(&good, 0).is_ok());
    let mut bad = good;
    bad[300] ^= 0x10;
    assert!(d.on_datagram(&bad, 1).is_err());
    assert!(d.on_datagram(&good[..700], 2).is_err());
    assert!(d.on_datagram(&[0u8; 891], 3).is_err(), "the SDK's C struct size is not the wire form");
    assert_eq!((d.counters.crc_errors, d.counters.bad_length, d.counters.states), (1, 2, 1));
    let s = d.on_datagram(&good, 4).unwrap();
    assert_eq!((s.tick, s.source.as_str()), (1, "a1"), "ticks count valid states only, from 0");
    // The fake drops bad commands the same way, and answers nothing for them.
    let mut f = fake(StartPose::Stand);
    let c = LowCmd::default().encode();
    let mut bad = c;
    bad[20] ^= 1;
    assert!(f.on_datagram(&bad).is_err());
    assert!(f.on_datagram(&c[..cmd::LEN - 4]).is_err());
    let mut high = LowCmd::default();
    high.header.level_flag = 0x00;
    assert!(f.on_datagram(&high.encode()).is_err());
    assert!(f.on_datagram(&c).is_ok());
    let k = &f.counters;
    assert_eq!((k.crc_errors, k.bad_length, k.not_low_level, k.replies), (1, 1, 1, 1));
}

#[test]
fn lost_replies_and_late_commands_are_counted() {
    let mut d = driver(true);
    let state = LowState::default().encode();
    d.cycle(0);
    d.cycle(1000); // no reply to the first
    assert_eq!(d.counters.lost_replies, 1);
    d.on_datagram(&state, 1100).unwrap(); // tick 0
    d.on_command(A1Command { tick: 0, mode: A1Command::MODE_DAMPING, ..Default::default() }, 1200);
    d.cycle(2000);
    d.on_datagram(&state, 2100).unwrap(); // tick 1, no command answers it before the next cycle
    d.cycle(3000);
    assert_eq!(d.counters.late_commands, 1);
    assert_eq!(d.counters.lost_replies, 1);
}

#[test]
fn watchdog_reaches_damping_within_one_cycle_after_20_ms_of_silence() {
    let mut d = driver(true);
    let state = LowState::default().encode();
    d.on_datagram(&state, 0).unwrap();
    let c = A1Command { tick: 0, mode: A1Command::MODE_SERVO, kp: [20.0; 12], ..Default::default() };
    d.on_command(c, 0);
    // 1 kHz cycles: servo while the command is younger than 20 ms, damping from the first cycle at 20 ms.
    for t in (1000..=25_000).step_by(1000) {
        let bytes = d.cycle(t);
        let low = LowCmd::decode(&bytes).unwrap();
        if t < 20_000 {
            assert_eq!(d.last_output(), Output::Servo, "{t} us");
            assert_eq!(low.motors[0].kp, 20.0);
        } else {
            assert_eq!(d.last_output(), Output::Watchdog, "{t} us");
            assert!(low
                .motors
                .iter()
                .all(|m| m.mode == MODE_SERVO && m.kp == 0.0 && m.q_rad == POS_STOP_F && m.kd == 2.0));
        }
    }
}

/// Only a signed, fresh ARM arms the driver; an unauthenticated one (which armed it before)
/// and a replayed one are refused and counted; DISARM needs nothing.
#[test]
fn arming_over_the_bus_needs_the_operators_key() {
    use bound_drivers::arm_auth::{ArmKey, KEY_LEN};
    use bound_drivers::arming::ControlResult;
    let key = ArmKey::from_bytes([3; KEY_LEN]);
    let now = 1_800_000_000_000_000;
    let arm = |utime| DriverControl { utime, command: DriverControl::ARM, origin: "op".into(), ..Default::default() };
    let mut d = driver(false).with_arm_key(Some(key.clone()));
    // The robot replies (at 1 ms on the driver's clock), so only the key decides.
    d.on_datagram(&bound_drivers::protocol::LowState::default().encode(), 1_000).unwrap();
    let t_us = 2_000;
    assert!(!d.safety.armed());
    assert_eq!(d.on_control(&arm(now), now, t_us), Some(ControlResult::RefusedBadCode), "unsigned");
    assert!(!d.safety.armed(), "an unauthenticated ARM does not arm");
    assert_eq!(d.on_control(&key.sign(arm(now)), now, t_us), Some(ControlResult::Armed));
    assert!(d.safety.armed());
    assert!(d.detail().starts_with("armed"));
    let disarm = DriverControl { command: DriverControl::DISARM, ..Default::default() };
    assert_eq!(d.on_control(&disarm, now, t_us), Some(ControlResult::Disarmed));
    assert!(!d.safety.armed(), "an unsigned DISARM still disarms");
    assert_eq!(d.on_control(&key.sign(arm(now - 1)), now, t_us), Some(ControlResult::RefusedReplayed), "replayed");
    assert!(!d.safety.armed());
    assert_eq!(d.arm_refusals(), (1, 1));
    let mut keyless = driver(false);
    keyless.on_datagram(&bound_drivers::protocol::LowState::default().encode(), 1_000).unwrap();
    assert_eq!(keyless.on_control(&key.sign(arm(now)), now, t_us), Some(ControlResult::RefusedNoKey));
    assert!(keyless.detail().contains("no arm key"), "{}", keyless.detail());
}

/// The driver arms only while the robot replies: with no reply yet, or after 50 ms of
/// silence, a signed ARM is refused and the heartbeat says so as data; DISARM works in
/// every state.
#[test]
fn arming_needs_a_robot_that_replies() {
    use bound_drivers::arm_auth::{ArmKey, KEY_LEN};
    use bound_drivers::arming::{ArmingState, ControlResult};
    let key = ArmKey::from_bytes([4; KEY_LEN]);
    let now = 1_800_000_000_000_000;
    let arm = |utime| key.sign(DriverControl { utime, command: DriverControl::ARM, ..Default::default() });
    let disarm = |utime| DriverControl { utime, command: DriverControl::DISARM, ..Default::default() };
    let reply = bound_drivers::protocol::LowState::default().encode();
    let mut d = driver(false).with_arm_key(Some(key.clone()));
    let state = |d: &bound_drivers::driver::Driver, t_us| ArmingState::of(&d.status(0.0, t_us)).unwrap();
    // No robot yet.
    assert_eq!(d.on_control(&arm(now), now, 5_000), Some(ControlResult::RefusedNoRobot { silent_ms: -1 }));
    let s = state(&d, 5_000);
    assert!(!s.armed && !s.robot_link, "{s:?}");
    assert_eq!(s.answer_to(now), Some(ControlResult::RefusedNoRobot { silent_ms: -1 }));
    assert!(d.status(0.0, 5_000).detail.starts_with("no reply from the robot yet"));
    assert_eq!(d.on_control(&disarm(now + 1), now, 5_000), Some(ControlResult::Disarmed), "disarm, never armed");
    // The robot replies: the same key arms.
    d.on_datagram(&reply, 10_000).unwrap();
    assert_eq!(d.on_control(&arm(now + 2), now, 20_000), Some(ControlResult::Armed));
    let s = state(&d, 20_000);
    assert!(s.armed && s.robot_link, "{s:?}");
    assert_eq!(d.on_control(&arm(now + 2), now, 20_000), Some(ControlResult::Repeat), "bound arm repeats itself");
    // Silent for 90 ms: a DISARM works, a new ARM is refused.
    assert_eq!(d.on_control(&disarm(now + 3), now, 100_000), Some(ControlResult::Disarmed), "disarm a silent robot");
    assert_eq!(d.on_control(&arm(now + 4), now, 100_000), Some(ControlResult::RefusedNoRobot { silent_ms: 90 }));
    let hb = d.status(0.0, 100_000);
    assert_eq!(hb.counter("refused_arms_no_robot"), Some(2));
    assert!(hb.detail.starts_with("no reply from the robot for 90 ms"), "{}", hb.detail);
    assert!(!state(&d, 100_000).armed);
    // Disarm while armed, and after a trip, too.
    d.on_datagram(&reply, 110_000).unwrap();
    assert_eq!(d.on_control(&arm(now + 5), now, 110_000), Some(ControlResult::Armed));
    assert_eq!(d.on_control(&disarm(now + 6), now, 110_000), Some(ControlResult::Disarmed));
    assert!(!state(&d, 110_000).armed);
}

/// wbc, the driver and the fake robot at 1 kHz, datagrams passed directly;
/// one fake physics step per cycle. Returns the fake's trunk height.
fn stand_up(armed: bool, pose: StartPose, seconds: f64) -> (f64, Driver) {
    stand_up_at(1000.0, armed, pose, seconds)
}

/// As `stand_up`, with the driver at `rate_hz` ([driver] rate_hz, `driver --rate`): the
/// fake robot's 1 kHz physics holds each command for 1000 / rate_hz steps.
fn stand_up_at(rate_hz: f64, armed: bool, pose: StartPose, seconds: f64) -> (f64, Driver) {
    let mut f = fake(pose);
    let cfg = DriverConfig { rate_hz, ..DriverConfig::defaults() };
    let mut d = Driver::new(cfg, &Robot::a1(), armed);
    let mut wbc = Wbc::a1_default();
    let user = UserCommand { mode: UserCommand::MODE_STAND, ..Default::default() };
    let (period_us, steps_per_cycle) = ((1e6 / rate_hz) as i64, (1000.0 / rate_hz).round() as usize);
    for k in 0..(seconds * rate_hz) as i64 {
        let now_us = k * period_us;
        let reply = f.on_datagram(&d.cycle(now_us)).expect("the fake takes the driver's datagrams");
        let state = d.on_datagram(&reply, now_us + 100).expect("the driver takes the fake's");
        let (command, _) = wbc.step(&state, None, &user);
        d.on_command(command, now_us + 200);
        for _ in 0..steps_per_cycle {
            f.step();
        }
    }
    (f.sim().truth().p_world_m[2], d)
}

#[test]
fn at_500_hz_the_driver_stands_the_fake_robot_up_too() {
    let (z, d) = stand_up_at(500.0, true, StartPose::Lie, 3.0);
    assert_eq!(d.safety.trip(), None);
    assert_eq!(d.safety.counters.trips, 0);
    assert!(z > 0.26, "at 500 Hz: trunk at {z:.3} m after standing up from lying");
    assert_eq!((d.counters.crc_errors, d.counters.lost_replies), (0, 0));
}

#[test]
fn the_stack_stands_the_fake_robot_up_over_the_protocol_only_when_armed() {
    let (z, d) = stand_up(true, StartPose::Lie, 3.0);
    assert_eq!(d.safety.trip(), None);
    assert!(z > 0.26, "armed: trunk at {z:.3} m after standing up from lying");
    assert_eq!((d.counters.crc_errors, d.counters.lost_replies), (0, 0));
    assert_eq!(d.safety.counters.trips, 0, "{:?}", d.safety.trip());
    let (z, d) = stand_up(false, StartPose::Lie, 3.0);
    assert!(z < 0.15, "not armed: the robot stays down ({z:.3} m)");
    assert_eq!(d.last_output(), Output::NotArmed);
}
