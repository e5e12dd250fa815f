//! Swings the joints can follow (issue 15): with `[planner] swing_within_joint_limits`, the
//! planner shortens a fast swing's ramps, and the legs in swing turn slower than on the
//! authors' cycloid at the same speed; slow swings keep the cycloid. (Late legs, waiting at
//! their swing's end, are not on the curve and not counted.)

use bound_stack::Stack;
use bound_types::bound::UserCommand;

const TICK_S: f64 = 1e-3;

/// SLIP ramping to `top` m/s; per tick the fastest |dq| among the legs in swing, and the
/// ramps the plans asked for.
fn run(auto: bool, top: f32) -> (Vec<f64>, Vec<f32>) {
    let text = format!("[planner]\nswing_within_joint_limits = {auto}\n");
    let cfg = bound_config::Config::with_overrides(&text, "test").unwrap();
    let mut stack = Stack::from_config(&cfg, &bound_model::Robot::a1()).unwrap();
    let (mut swing_dq, mut ramps) = (Vec::new(), Vec::new());
    for k in 0..9000 {
        let t = k as f64 * TICK_S;
        let cmd = UserCommand {
            utime: (t * 1e6) as i64,
            mode: if t < 1.5 { UserCommand::MODE_STAND } else { UserCommand::MODE_BOUND },
            template_id: UserCommand::TEMPLATE_SLIP,
            vx_mps: ((t as f32 - 2.0) * 0.75).clamp(0.0, top),
            ..Default::default()
        };
        let tick = stack.step(&cmd);
        let Some(plan) = stack.plan().cloned() else { continue };
        if t > 7.0 {
            // Legs on their swing curve: not a late one, waiting at its end (phase 1) for the
            // ground while the trunk runs on over its held foothold.
            let on_curve = |i: usize| !plan.stance[i] && plan.phase[i] < 1.0;
            let fastest = (0..12).filter(|j| on_curve(j / 3)).map(|j| f64::from(tick.state.dq[j].abs()));
            swing_dq.push(fastest.fold(0.0, f64::max));
            ramps.extend((0..4).filter(|&i| !plan.stance[i]).map(|i| plan.swing_ramp[i]));
        }
    }
    (swing_dq, ramps)
}

fn p999(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 * 0.999) as usize).min(v.len() - 1)]
}

#[test]
fn fast_swings_get_short_ramps_and_turn_the_joints_slower() {
    let (cycloid_dq, cycloid_ramps) = run(false, 3.0);
    let (auto_dq, auto_ramps) = run(true, 3.0);
    assert!(cycloid_ramps.iter().all(|&r| r == 0.5), "without it every swing is the cycloid");
    let short = auto_ramps.iter().filter(|&&r| r < 0.5).count() as f64 / auto_ramps.len() as f64;
    let (before, after) = (p999(cycloid_dq), p999(auto_dq));
    eprintln!("3 m/s: swing joints p99.9 {before:.1} rad/s on the cycloid, {after:.1} with short ramps ({:.0} % of swing plans)", short * 100.0);
    assert!(short > 0.9, "at 3 m/s the swings are shortened: {short}");
    // Measured: 16.8 -> 12.5 rad/s before late legs held their footholds, 16.4 -> 13.4 since
    // (the ramps' own effect, with the rest of the gait as it now is).
    assert!(after < 0.85 * before, "the swing joints turn slower: {after:.1} vs {before:.1} rad/s");
}

#[test]
fn slow_swings_keep_the_cycloid() {
    let (_, ramps) = run(true, 1.0);
    assert!(ramps.iter().all(|&r| r == 0.5), "at 1 m/s the cycloid is within the limits");
}
