//! The estimator on sliding feet (issue 15): on a slippery floor the stance feet slide, and a
//! foot taken for fixed drags the estimate of the base with it. With `[wbc] slip_frees_foot`
//! a foot past the slip gate moves freely in the filter that step, and the estimate keeps to
//! the truth.

use bound_stack::{Scenario, Stack};
use bound_types::bound::UserCommand;

const TICK_S: f64 = 1e-3;

/// LIP with the authors' actuator at foot friction 0.4, standing 2 s, then ramping at
/// 0.5 m/s² to 3 m/s in Bullet: the estimate's forward-speed RMSE against SIM_TRUTH over
/// the last 5 s, and the mean true speed.
fn run(slip_frees_foot: bool) -> (f64, f64) {
    // The speed governor off (setting 14 holds LIP at 2.70 m/s here): the figure is the
    // estimator's on feet that slide near 3 m/s.
    let text = format!(
        "[sim]\nfriction = 0.4\nactuator = \"gazebo\"\n[planner]\nspeed_governor_templates = []\n\
         [wbc]\nslip_frees_foot = {slip_frees_foot}\n"
    );
    let cfg = bound_config::Config::with_overrides(&text, "test").unwrap();
    let mut stack = Stack::from_config(&cfg, &bound_model::Robot::a1()).unwrap();
    let scenario = Scenario {
        template: UserCommand::TEMPLATE_LIP,
        speed: 3.0,
        ramp: 0.5,
        stand_s: 2.0,
        dt: TICK_S,
        flights: None,
        ..Default::default()
    };
    let (mut sq, mut speed, mut n) = (0.0, 0.0, 0);
    for k in 0..14_000 {
        let tick = stack.step(&scenario.user(k));
        if k as f64 * TICK_S >= 9.0 {
            sq += (f64::from(tick.estimate.v_world_mps[0]) - tick.truth.v_world_mps[0]).powi(2);
            speed += tick.truth.v_world_mps[0];
            n += 1;
        }
    }
    ((sq / n as f64).sqrt(), speed / n as f64)
}

#[test]
fn a_sliding_foot_does_not_drag_the_estimate() {
    let (anchored, anchored_speed) = run(false);
    let (freed, freed_speed) = run(true);
    eprintln!(
        "friction 0.4, LIP to 3 m/s: vx RMSE {anchored:.3} m/s (held {anchored_speed:.2}) anchored, \
         {freed:.3} (held {freed_speed:.2}) freed"
    );
    // Measured 0.020 (0.620 anchored) with setting 15, 0.013 (0.542) with the rolling feet before
    // it; 0.053 (0.331) before them; 0.096 and 0.325 when the test truncated its commands' times
    // to whole microseconds instead of rounding them, as `Scenario` does.
    assert!(freed < 0.12, "near the issue's 0.1 m/s (set for friction 0.6-0.8): {freed:.3}");
    assert!(freed < 0.5 * anchored, "freed {freed:.3} against anchored {anchored:.3} m/s");
    assert!(freed_speed > 2.7 && freed_speed < 3.2, "it still bounds near 3 m/s: {freed_speed:.2}");
}
