//! The safety layer: arming, limits, the watchdog and the SDK's protections.

use bound_drivers::protocol::{LowState, MotorCmd, MODE_SERVO, MODE_STOP, POS_STOP_F};
use bound_drivers::safety::{Output, Safety, Trip};
use bound_drivers::DriverConfig;
use bound_model::Robot;
use bound_types::bound::A1Command;

fn safety() -> Safety {
    Safety::new(DriverConfig::defaults(), &Robot::a1())
}

/// A state with every joint at the stand pose, still.
fn standing() -> LowState {
    let mut s = LowState::default();
    for (i, q) in bound_model::stand_q_all().iter().enumerate() {
        s.motors[i].q_rad = *q as f32;
    }
    s
}

fn servo(q: f32, kp: f32, tau: f32) -> A1Command {
    A1Command {
        mode: A1Command::MODE_SERVO,
        q_des: [q; 12],
        kp: [kp; 12],
        kd: [1.0; 12],
        tau_ff: [tau; 12],
        ..Default::default()
    }
}

fn is_damping(m: &[MotorCmd; 12]) -> bool {
    m.iter().all(|m| {
        m.mode == MODE_SERVO
            && m.kp == 0.0
            && m.kd == 2.0
            && m.q_rad == POS_STOP_F
            && m.dq_radps == 0.0
            && m.tau_nm == 0.0
    })
}

#[test]
fn not_armed_means_damping_at_most() {
    let mut s = safety();
    s.observe(&standing());
    let (m, why) = s.output(0, Some((&servo(0.5, 50.0, 3.0), 0)));
    assert_eq!(why, Output::NotArmed);
    assert!(is_damping(&m), "{m:?}");
    let (m, why) = s.output(0, None);
    assert_eq!(why, Output::NoCommand);
    assert!(is_damping(&m));
    // Stopping the motors is always allowed.
    let off = A1Command { mode: A1Command::MODE_OFF, ..Default::default() };
    let (m, why) = s.output(0, Some((&off, 0)));
    assert_eq!(why, Output::Off);
    assert!(m.iter().all(|m| m.mode == MODE_STOP && m.kd == 0.0));
}

#[test]
fn armed_servo_positions_clamped_to_the_urdf_limits() {
    let mut s = safety();
    s.observe(&standing());
    s.arm();
    let (m, why) = s.output(0, Some((&servo(5.0, 0.0, 0.0), 0)));
    assert_eq!(why, Output::Servo);
    let robot = Robot::a1();
    for (i, m) in m.iter().enumerate() {
        let (_, upper) = robot.leg_limits(bound_model::Leg::ALL[i / 3])[i % 3];
        assert_eq!(m.q_rad, upper as f32, "joint {i}");
    }
    assert_eq!(s.counters.clamped_positions, 12);
}

#[test]
fn torque_within_33_5_nm_including_the_predicted_pd_term() {
    let mut s = safety();
    let st = standing();
    s.observe(&st);
    s.arm();
    // Feed-forward alone above the limit.
    let (m, _) = s.output(0, Some((&servo(st.motors[0].q_rad, 0.0, 80.0), 0)));
    assert!(m.iter().all(|m| m.tau_nm == 33.5), "{m:?}");
    // Feed-forward 20 plus kp 100 x 0.2 rad = 40: the feed-forward is cut to 13.5.
    let mut c = servo(0.0, 100.0, 20.0);
    for i in 0..12 {
        c.q_des[i] = st.motors[i].q_rad + 0.2;
    }
    c.kd = [0.0; 12];
    let (m, _) = s.output(0, Some((&c, 0)));
    for (i, m) in m.iter().enumerate() {
        let predicted = m.tau_nm + m.kp * (m.q_rad - st.motors[i].q_rad);
        assert!(predicted <= 33.5 + 1e-4 && predicted > 33.4, "joint {i}: {predicted}");
    }
    // A PD term that alone is over the limit: gains scaled to the limit, no feed-forward.
    c.kp = [1000.0; 12];
    let (m, _) = s.output(0, Some((&c, 0)));
    for (i, m) in m.iter().enumerate() {
        let predicted = m.tau_nm + m.kp * (m.q_rad - st.motors[i].q_rad);
        assert!((predicted - 33.5).abs() < 1e-3, "joint {i}: {predicted}");
    }
    assert!(s.counters.clamped_torques >= 36);
}

#[test]
fn watchdog_damps_after_20_ms_without_a_command_and_recovers() {
    let mut s = safety();
    s.observe(&standing());
    s.arm();
    let c = servo(0.0, 20.0, 1.0);
    for t_ms in 0..20 {
        assert_eq!(s.output(t_ms * 1000, Some((&c, 0))).1, Output::Servo, "at {t_ms} ms");
    }
    let (m, why) = s.output(20_000, Some((&c, 0)));
    assert_eq!(why, Output::Watchdog);
    assert!(is_damping(&m));
    assert_eq!(s.counters.watchdog_cycles, 1);
    assert_eq!(s.output(25_000, Some((&c, 24_500))).1, Output::Servo, "a fresh command ends it");
}

#[test]
fn position_protection_damps_and_disarms_until_armed_again() {
    let mut s = safety();
    let mut st = standing();
    s.observe(&st);
    s.arm();
    let c = servo(0.0, 20.0, 0.0);
    assert_eq!(s.output(0, Some((&c, 0))).1, Output::Servo);
    st.motors[4].q_rad = -1.0; // FL thigh: limit -1.047, within 0.087
    s.observe(&st);
    assert!(!s.armed());
    assert!(matches!(s.trip(), Some(Trip::Position { joint: 4, .. })), "{:?}", s.trip());
    let (m, why) = s.output(0, Some((&servo(0.0, 20.0, 0.0), 0)));
    assert_eq!(why, Output::Tripped);
    assert!(is_damping(&m));
    assert!(s.trip().unwrap().to_string().contains("FL_thigh"), "{}", s.trip().unwrap());
    // Arming again with the joint still inside the margin: exempt until it leaves it.
    s.arm();
    assert_eq!(s.output(0, Some((&c, 0))).1, Output::Servo);
    s.observe(&st);
    assert!(s.armed());
    st.motors[4].q_rad = -1.02; // further in: still exempt
    s.observe(&st);
    assert!(s.armed());
    st.motors[4].q_rad = 0.67;
    s.observe(&st);
    st.motors[4].q_rad = -1.0;
    s.observe(&st);
    assert!(!s.armed(), "back inside the margin after leaving it trips again");
    assert_eq!(s.counters.trips, 2);
}

#[test]
fn power_protection_trips_after_six_cycles_over_1000_w() {
    let mut s = safety();
    let mut st = standing();
    s.observe(&st);
    s.arm();
    s.output(0, Some((&servo(0.0, 20.0, 0.0), 0)));
    // 12 motors x 10 N m x 10 rad/s = 1200 W.
    for m in st.motors.iter_mut().take(12) {
        m.tau_est_nm = 10.0;
        m.dq_radps = 10.0;
    }
    for k in 1..=5 {
        s.observe(&st);
        assert!(s.armed(), "counter {k} is not above 5");
    }
    s.observe(&st);
    assert!(matches!(s.trip(), Some(Trip::Power { .. })), "{:?}", s.trip());
    // Under the limit the counter goes down again: 5 over, 1 under, 1 over stays armed.
    let mut s = safety();
    s.observe(&standing());
    s.arm();
    s.output(0, Some((&servo(0.0, 20.0, 0.0), 0)));
    for _ in 0..5 {
        s.observe(&st);
    }
    s.observe(&standing());
    s.observe(&st);
    assert!(s.armed());
}

#[test]
fn a_joint_just_outside_the_margin_at_servo_start_is_exempt_too() {
    let mut s = safety();
    let mut st = standing();
    st.motors[2].q_rad = -2.60; // folded calf, 0.097 from the stop (margin 0.087)
    s.observe(&st);
    s.arm();
    s.output(0, Some((&servo(-1.3, 20.0, 0.0), 0)));
    st.motors[2].q_rad = -2.615; // standing up pushes it in first
    s.observe(&st);
    assert!(s.armed(), "{:?}", s.trip());
    st.motors[2].q_rad = -1.3;
    s.observe(&st);
    st.motors[2].q_rad = -2.62;
    s.observe(&st);
    assert!(!s.armed(), "protected again once it has left the band");
}

#[test]
fn nothing_trips_while_damping() {
    let mut s = safety();
    let mut st = standing();
    s.arm();
    s.output(0, None);
    st.motors[2].q_rad = -2.65; // a folded calf sagging onto its stop
    s.observe(&st);
    assert!(s.armed());
}

#[test]
fn non_finite_commands_are_damped_and_counted() {
    let mut s = safety();
    s.observe(&standing());
    s.arm();
    let mut c = servo(0.0, 20.0, 0.0);
    c.tau_ff[3] = f32::NAN;
    let (m, why) = s.output(0, Some((&c, 0)));
    assert_eq!(why, Output::BadCommand);
    assert!(is_damping(&m));
    c.tau_ff[3] = 0.0;
    c.mode = 77;
    assert_eq!(s.output(0, Some((&c, 0))).1, Output::BadCommand);
    assert_eq!(s.counters.bad_commands, 2);
}
