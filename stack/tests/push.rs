//! Pushes while bounding (in process, each engine): the aim, 5 N s in every
//! direction at 2 m/s, survived; and a shove far beyond it topples the robot, so the
//! check can fail.

use bound_sim::Engine;
use bound_stack::push::{trial, Direction};

#[test]
fn slip_at_2_mps_survives_5_newton_seconds_in_every_direction_in_both_engines() {
    for engine in Engine::ALL {
        for dir in Direction::ALL {
            let o = trial(engine, 2.0, dir, 5.0);
            assert!(!o.fell, "{engine}: fell after 5 N s {}: {o:?}", dir.name());
            assert!((o.speed_after_mps - 2.0).abs() < 0.3, "{engine} {}: {o:?}", dir.name());
        }
    }
}

#[test]
fn a_shove_far_beyond_topples_it() {
    let o = trial(Engine::Bullet, 2.0, Direction::Left, 80.0);
    assert!(o.fell && !o.fell_before, "80 N s sideways: {o:?}");
}
