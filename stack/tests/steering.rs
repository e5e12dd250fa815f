//! The operator's yaw rate and standing height, as `bound teleop` sends them, in process
//! in both engines: bounding with SLIP at 1 m/s the robot turns at the yaw rate asked, and
//! standing it holds its hips at the height asked.

use bound_sim::Engine;
use bound_stack::Stack;
use bound_types::bound::{SimTruth, UserCommand};

const TICK_S: f64 = 1e-3;

fn yaw_of(t: &SimTruth) -> f64 {
    let [w, x, y, z] = t.quat;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// Runs `seconds` of `command(t)`, giving the truth at each tick.
fn run(engine: Engine, seconds: f64, command: impl Fn(f64) -> UserCommand) -> Vec<SimTruth> {
    let mut stack = Stack::a1_in(engine);
    (0..(seconds / TICK_S) as usize)
        .map(|k| {
            let t = k as f64 * TICK_S;
            stack.step(&UserCommand { utime: (t * 1e6) as i64, ..command(t) }).truth
        })
        .collect()
}

#[test]
fn bounding_it_turns_at_the_yaw_rate_asked_in_both_engines() {
    for engine in Engine::ALL {
        let truths = run(engine, 9.0, |t| UserCommand {
            mode: if t < 1.5 { UserCommand::MODE_STAND } else { UserCommand::MODE_BOUND },
            template_id: UserCommand::TEMPLATE_SLIP,
            vx_mps: (t as f32 - 2.0).clamp(0.0, 1.0),
            yaw_rate_radps: if t > 4.0 { 0.5 } else { 0.0 },
            ..Default::default()
        });
        let at = |s: f64| &truths[(s / TICK_S) as usize];
        // Unwrapped over the 4 s from 5 s (one turn would be 2π; this is about 2 rad).
        let mut turned = 0.0;
        for k in (5000..9000).step_by(10) {
            let d = yaw_of(&truths[k + 9]) - yaw_of(&truths[k - 1]);
            turned += (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        }
        let rate = turned / 4.0;
        let end = at(8.99);
        let speed = end.v_world_mps[0].hypot(end.v_world_mps[1]);
        eprintln!(
            "{engine}: turned at {rate:.3} rad/s for 0.5 asked; speed {speed:.2} m/s, z {:.3} m",
            end.p_world_m[2]
        );
        assert!((rate - 0.5).abs() < 0.05, "{engine}: yaw rate {rate:.3} rad/s");
        assert!((speed - 1.0).abs() < 0.3, "{engine}: it keeps its speed while turning: {speed:.2} m/s");
        assert!(truths.iter().all(|t| t.p_world_m[2] > 0.15), "{engine}: it did not fall");
    }
}

#[test]
fn standing_it_holds_the_height_asked_in_both_engines() {
    let stand_h = bound_model::Robot::a1().stand_hip_height_m();
    for engine in Engine::ALL {
        for asked in [0.0f32, 0.22, 0.36] {
            let truths = run(engine, 4.0, |t| UserCommand {
                mode: UserCommand::MODE_STAND,
                body_height_m: if t > 1.6 { asked } else { 0.0 },
                ..Default::default()
            });
            let z = truths.last().unwrap().p_world_m[2];
            let want = if asked > 0.0 { f64::from(asked) } else { stand_h };
            eprintln!("{engine}: asked {asked} m (stand pose {stand_h:.3} m): trunk at {z:.3} m");
            // The trunk origin sits at the hips' height (the hips are in its plane) less the
            // sag of the stand gains under the robot's weight.
            assert!((z - want).abs() < 0.015, "{engine}: asked {want:.3} m, trunk at {z:.3} m");
        }
    }
}
