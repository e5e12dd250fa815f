//! The estimator on rolling feet: an A1's feet are spheres, and in contact their centres
//! move over the still contact point as the shank turns (0.3-0.5 m/s in a 3 m/s bound). A
//! filter that holds each centre still lets every stance pull the base back, and the
//! estimate reads slow; `[wbc] feet_roll` moves the centres as they roll.

use bound_stack::{Scenario, Stack};
use bound_types::bound::UserCommand;

const TICK_S: f64 = 1e-3;

/// SLIP in our conditions in `engine`, standing 2 s, then ramping at 0.5 m/s² to 2 m/s: the
/// estimate's forward-speed error against SIM_TRUTH over the last 4 s, (RMSE, mean), m/s.
fn run(engine: &str, feet_roll: bool) -> (f64, f64) {
    let text = format!("[sim]\nengine = \"{engine}\"\n[wbc]\nfeet_roll = {feet_roll}\n");
    let cfg = bound_config::Config::with_overrides(&text, "test").unwrap();
    let mut stack = Stack::from_config(&cfg, &bound_model::Robot::a1()).unwrap();
    let scenario = Scenario {
        template: UserCommand::TEMPLATE_SLIP,
        speed: 2.0,
        ramp: 0.5,
        stand_s: 2.0,
        dt: TICK_S,
        flights: None,
        ..Default::default()
    };
    let (mut sq, mut sum, mut n) = (0.0, 0.0, 0);
    for k in 0..10_000 {
        let tick = stack.step(&scenario.user(k));
        assert!(bound_stack::Fall::of(&tick.truth).is_none(), "{engine}: fell at {} s", k as f64 * TICK_S);
        if k as f64 * TICK_S >= 6.0 {
            let e = f64::from(tick.estimate.v_world_mps[0]) - tick.truth.v_world_mps[0];
            (sq, sum, n) = (sq + e * e, sum + e, n + 1);
        }
    }
    ((sq / n as f64).sqrt(), sum / n as f64)
}

#[test]
fn rolling_feet_do_not_slow_the_estimate() {
    for engine in ["bullet", "mujoco"] {
        let (held, held_bias) = run(engine, false);
        let (rolled, rolled_bias) = run(engine, true);
        eprintln!(
            "{engine}, SLIP at 2 m/s: vx RMSE {held:.4} (bias {held_bias:+.4}) m/s with the centres held, \
             {rolled:.4} ({rolled_bias:+.4}) rolled"
        );
        // Measured: 0.041 / 0.041 held (bias -0.041 / -0.040), 0.004 / 0.006 rolled (Bullet / MuJoCo).
        assert!(held_bias < -0.02, "{engine}: held still, the centres read the base slow: {held_bias:+.4}");
        assert!(rolled < 0.02, "{engine}: rolled, the estimate keeps to the truth: {rolled:.4}");
        assert!(rolled < 0.3 * held, "{engine}: {rolled:.4} rolled against {held:.4} held");
    }
}
