//! fig7's samples (the experiment's driving torque against joint speed) are what the motor
//! gave: read back from a log, every driving torque lies under the linear curve at the joint
//! speed the step started from, the speed the simulator clamped it at.

use bound_bus::log::LogWriter;
use bound_model::motor::{driving_limit_nm, ActuatorModel};
use bound_stack::{evaluation, record_tick, Stack};
use bound_types::bound::UserCommand;

/// The URDF's effort and velocity limits of every A1 joint.
const EFFORT_NM: f64 = 33.5;
const VELOCITY_RADPS: f64 = 21.0;
/// f32 rounding of the logged torque and speed, N m.
const ROUNDING_NM: f64 = 1e-3;

#[test]
fn driving_samples_lie_under_the_motor_curve_at_the_speed_they_were_clamped_at() {
    // The defaults: the linear motor, no sensor noise (so the logged speeds are the true ones).
    let cfg = bound_config::Config::defaults();
    let mut stack = Stack::from_config(&cfg, &bound_model::Robot::a1()).unwrap();
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("torque_curve_run.lcm");
    let mut log = LogWriter::create(&path).unwrap();
    for k in 0..7000 {
        let t = k as f64 * 1e-3;
        let cmd = UserCommand {
            utime: (t * 1e6) as i64,
            mode: if t < 1.5 { UserCommand::MODE_STAND } else { UserCommand::MODE_BOUND },
            template_id: UserCommand::TEMPLATE_SLIP,
            vx_mps: ((t as f32 - 1.5) * 0.75).clamp(0.0, 3.0),
            ..Default::default()
        };
        record_tick(&mut log, &stack.step(&cmd)).unwrap();
    }
    log.flush().unwrap();
    let series = evaluation::read_series(&path).unwrap();
    assert!(series.driving.len() > 10_000, "{} driving samples", series.driving.len());
    let over: Vec<_> = series
        .driving
        .iter()
        .filter(|(_, dq, tau)| {
            f64::from(*tau)
                > driving_limit_nm(ActuatorModel::Linear, f64::from(*dq), EFFORT_NM, VELOCITY_RADPS) + ROUNDING_NM
        })
        .collect();
    assert!(over.is_empty(), "{} samples over the curve, e.g. {:?}", over.len(), &over[..over.len().min(5)]);
    let fastest = series.driving.iter().map(|s| s.1).fold(0.0f32, f32::max);
    assert!(fastest > 10.0, "the run drives joints at speed: {fastest} rad/s");
}
