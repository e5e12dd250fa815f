//! wbc lost in the middle of a 1 m/s bound, in process: the robot keeps the last command
//! for the watchdog's 20 ms, then damps (as the sim process and the driver do), and a new
//! wbc, started under the old bound request as `bound launch` restarts a killed one, gets
//! it up. Kill moments 40 ms apart over 0.32 s of bounding, so every phase of the stride.
//!
//! With `[wbc.get_up]` (wait for rest, fold, stand) none of them tips the robot and all
//! stand; with the get-up reduced to the bare stand-up interpolation some do, which is what
//! `tests/tests/process_faults.rs` caught in real time now and then.

use bound_model::Robot;
use bound_sim::Engine;
use bound_stack::Stack;
use bound_types::bound::{A1Command, SimTruth, UserCommand};
use bound_wbc::get_up::tilt_rad;
use bound_wbc::{Mode, Wbc, WbcConfig};

const TICK_S: f64 = 0.001;
/// Standing before bounding, s.
const STAND_S: f64 = 3.0;
/// The first kill, s (4 s into the bound).
const FIRST_KILL_S: f64 = 7.0;
/// Kills this far apart, and this many.
const KILL_STEP_S: f64 = 0.04;
const KILLS: usize = 9;
/// The new wbc starts this long after the kill, s.
const RESTART_AFTER_S: f64 = 0.3;
/// The new wbc's time to get the robot up, s.
const GET_UP_WITHIN_S: f64 = 5.0;
/// Tipped: the trunk tilted this far from upright while the new wbc gets it up, rad
/// (the real-time test's bound).
const TIPPED_RAD: f64 = 0.6;

fn user(mode: i8) -> UserCommand {
    UserCommand { mode, template_id: UserCommand::TEMPLATE_SLIP, vx_mps: 1.0, ..Default::default() }
}

struct Outcome {
    /// Worst tilt from upright while the new wbc gets the robot up, rad.
    worst_tilt_rad: f64,
    /// The new wbc's mode at the end, and the trunk's truth then.
    mode: Mode,
    end: SimTruth,
}

fn outage(engine: Engine, overlay: &str, kill_s: f64) -> Outcome {
    let cfg = engine.in_config(bound_config::Config::defaults(), "test").unwrap().overlaid(overlay, "test").unwrap();
    let mut st = Stack::from_config(&cfg, &Robot::a1()).unwrap();
    let mut last = A1Command::default();
    while (st.state().tick as f64) * TICK_S < kill_s {
        let mode =
            if (st.state().tick as f64) * TICK_S < STAND_S { UserCommand::MODE_STAND } else { UserCommand::MODE_BOUND };
        last = st.step(&user(mode)).command;
    }
    // wbc gone: the last command for the watchdog's time, then the A1's damping.
    let watchdog_ms: f64 = cfg.key("driver", "watchdog_ms").unwrap();
    let damping = A1Command { mode: A1Command::MODE_DAMPING, ..Default::default() };
    for i in 0..(RESTART_AFTER_S / TICK_S) as usize {
        let since_kill_ms = i as f64 * TICK_S * 1e3;
        st.sim.step(if since_kill_ms < watchdog_ms { &last } else { &damping });
    }
    st.wbc = Wbc::new(WbcConfig::from_config(&cfg).unwrap(), Robot::a1());
    st.resync();
    let mut worst_tilt_rad: f64 = 0.0;
    for _ in 0..(GET_UP_WITHIN_S / TICK_S) as usize {
        let t = st.step(&user(UserCommand::MODE_BOUND));
        worst_tilt_rad = worst_tilt_rad.max(tilt_rad(&t.truth.quat.map(|x| x as f32)));
    }
    Outcome { worst_tilt_rad, mode: st.wbc.mode().clone(), end: st.sim.truth() }
}

fn kill_moments() -> impl Iterator<Item = f64> {
    (0..KILLS).map(|k| FIRST_KILL_S + k as f64 * KILL_STEP_S)
}

fn gets_up_at_every_kill_moment(engine: Engine) {
    for kill_s in kill_moments() {
        let o = outage(engine, "", kill_s);
        assert!(o.worst_tilt_rad < TIPPED_RAD, "{engine}, killed at {kill_s:.2} s: tilted {:.2} rad", o.worst_tilt_rad);
        assert_eq!(o.mode, Mode::Standing, "{engine}, killed at {kill_s:.2} s");
        let tilt = tilt_rad(&o.end.quat.map(|x| x as f32));
        assert!(
            o.end.p_world_m[2] > 0.3 && tilt < 0.1,
            "{engine}, killed at {kill_s:.2} s: z {:.3} m, tilt {tilt:.2}",
            o.end.p_world_m[2]
        );
    }
}

#[test]
fn a_restarted_wbc_gets_the_robot_up_from_any_moment_of_a_stride_in_bullet() {
    gets_up_at_every_kill_moment(Engine::Bullet);
}

#[test]
fn a_restarted_wbc_gets_the_robot_up_from_any_moment_of_a_stride_in_mujoco() {
    gets_up_at_every_kill_moment(Engine::Mujoco);
}

/// The control: no wait for rest and no fold (the stand-up as it was before `[wbc.get_up]`)
/// tips the robot at some kill moment, so the test above can tell the two apart.
#[test]
fn the_bare_stand_up_tips_the_robot_at_some_kill_moment() {
    let bare = "[wbc.get_up]\nrest_s = 0.0\nrest_gyro_radps = 1e9\nrest_dq_radps = 1e9\nfold_offset_m = 10.0\n";
    let tipped: Vec<f64> =
        kill_moments().filter(|&kill_s| outage(Engine::Bullet, bare, kill_s).worst_tilt_rad >= TIPPED_RAD).collect();
    eprintln!("the bare stand-up tipped the robot when killed at {tipped:.2?} s");
    assert!(!tipped.is_empty(), "the bare stand-up tipped the robot at no kill moment");
}
