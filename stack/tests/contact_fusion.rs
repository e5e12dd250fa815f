//! Contact from force, kinematics and gait phase together (issue 15, `[wbc.contact]`): a foot
//! force sensor that fails (dead, or stuck high as a drifted offset would leave it) must not
//! take the estimator and the planner with it. With the force threshold alone it does.

use bound_stack::{Metrics, Scenario, Stack};
use bound_types::bound::UserCommand;

const TICK_S: f64 = 1e-3;
const SPEED_MPS: f64 = 2.0;

/// What a 12 s SLIP run at 2 m/s (Bullet, the default actuator) measured over its last 6 s,
/// with the sim's foot sensors as `sensor` says and contact decided by `model`.
fn run(sensor: &str, model: &str) -> Metrics {
    let text = format!("[sim]\n{sensor}\n[wbc.contact]\nmodel = \"{model}\"\n");
    let cfg = bound_config::Config::with_overrides(&text, "test").unwrap();
    let mut stack = Stack::from_config(&cfg, &bound_model::Robot::a1()).unwrap();
    let scenario = Scenario {
        template: UserCommand::TEMPLATE_SLIP,
        speed: SPEED_MPS,
        ramp: 0.5,
        stand_s: 2.0,
        dt: TICK_S,
        flights: None,
        ..Default::default()
    };
    let mut metrics = Metrics::from(8.0);
    for k in 0..14_000 {
        let tick = stack.step(&scenario.user(k));
        if !metrics.observe(k as f64 * TICK_S, &tick.truth, &tick.estimate) {
            break;
        }
    }
    metrics
}

fn describe(m: &Metrics) -> String {
    match m.fell_at {
        Some(t) => format!("fell at {t:.2} s"),
        None => format!("held {:.2} m/s, vx RMSE {:.3} m/s", m.mean_speed_mps(), m.estimator_vx_rmse_mps()),
    }
}

/// The same run with contact by force alone and fused, each printed under `label`.
fn force_and_fused(label: &str, sensor: &str) -> (Metrics, Metrics) {
    let (force, fused) = (run(sensor, "force"), run(sensor, "fused"));
    eprintln!("{label}: force alone {}; fused {}", describe(&force), describe(&fused));
    (force, fused)
}

/// How far from the command a run may hold its speed and still count as holding it: a
/// robot whose estimate is lost runs 40 % or more over (2.87 m/s for 2 with a dead sensor
/// and contact by force alone). With the rolling feet the estimate no longer reads slow,
/// and a dead sensor's fused run holds 1.80 m/s in truth, 10 % under (1.82 before, on a
/// slow estimate), so the band is 15 %.
const SPEED_BAND: f64 = 0.15;

fn holds(m: &Metrics) -> bool {
    m.fell_at.is_none()
        && m.estimator_vx_rmse_mps() < 0.1
        && (m.mean_speed_mps() - SPEED_MPS).abs() < SPEED_BAND * SPEED_MPS
}

/// A dead sensor (reads 0): by force alone no foot ever lands, the estimator has no anchor
/// and reads the base slow, so the robot overspeeds (measured: RMSE 0.97 m/s, held 2.87 m/s
/// when asked for 2; 0.83 and 2.57 before late legs held their footholds). Fused: measured
/// RMSE 0.016, held 1.80 (0.036 and 1.82 before the rolling feet).
#[test]
fn a_dead_foot_sensor_is_outvoted() {
    let (force, fused) = force_and_fused("dead sensors", "foot_force_raw_per_n = 0.0");
    assert!(holds(&fused), "fused contact keeps the estimate and the speed: {}", describe(&fused));
    assert!(
        force.fell_at.is_some() || force.estimator_vx_rmse_mps() > 0.3,
        "by force alone the estimate is lost (the test's premise): {}",
        describe(&force)
    );
}

/// Sensors stuck high (+30 N, three times the threshold): by force alone every foot is
/// always in contact and the robot falls within seconds of bounding (measured: at 3.64 s).
/// Fused: measured RMSE 0.041, held 2.00 (the same before late legs held their footholds).
#[test]
fn a_foot_sensor_stuck_high_is_outvoted() {
    let (force, fused) = force_and_fused("sensors stuck high", "foot_force_raw_offset = 30.0");
    assert!(holds(&fused), "fused contact keeps the estimate and the speed: {}", describe(&fused));
    assert!(!holds(&force), "by force alone it does not (the test's premise): {}", describe(&force));
}

/// With good sensors the fusion costs nothing that matters: both hold the speed with the
/// estimate within 0.1 m/s (measured: RMSE 0.002 force, 0.004 fused; held 1.89 / 1.96;
/// before the rolling feet 0.034 / 0.041 and 1.93 / 2.00).
#[test]
fn good_sensors_bound_alike() {
    let (force, fused) = force_and_fused("good sensors", "foot_force_raw_per_n = 1.0");
    assert!(holds(&force) && holds(&fused), "force {}; fused {}", describe(&force), describe(&fused));
}
