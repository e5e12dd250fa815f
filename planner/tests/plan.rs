//! The planner's step on synthetic estimates: standing, bounding, bad input.

use bound_planner::{Planner, PlannerConfig};
use bound_types::bound::{LegPlan, StateEstimate, UserCommand};
use nalgebra::Vector3;

/// A robot standing level at the stand pose with its feet on the ground,
/// the trunk `height` above them, moving forward at `vx`.
fn estimate(planner: &Planner, tick: i64, height: f64, vx: f64) -> StateEstimate {
    let t = tick as f64 * 1e-3;
    let mut e = StateEstimate { utime: tick * 1000, tick, quat: [1.0, 0.0, 0.0, 0.0], ..Default::default() };
    let x = vx * t;
    e.p_world_m = [x as f32, 0.0, height as f32];
    e.v_world_mps = [vx as f32, 0.0, 0.0];
    for i in 0..4 {
        let f = planner.model().feet_body_m[i] + Vector3::new(x, 0.0, height);
        e.p_foot_world_m[i] = [f.x as f32, f.y as f32, 0.0];
        e.contact[i] = 1.0;
    }
    e
}

/// `estimate`, with contact where the gait's schedule says stance: every foot lands on time.
fn estimate_on_schedule(planner: &Planner, tick: i64, height: f64, vx: f64) -> StateEstimate {
    let mut e = estimate(planner, tick, height, vx);
    let sched = planner.gait().at(tick as f64 * 1e-3);
    for i in 0..4 {
        e.contact[i] = if sched[i].stance { 1.0 } else { 0.0 };
    }
    e
}

/// Command shaping out of the way (limits no step of a test reaches), for the tests of what
/// follows it.
const UNSHAPED: &str = "[planner]\ncommand_accel_mps2 = 1e6\ncommand_jerk_mps3 = 1e6\n";

/// A planner with `toml` laid over the defaults.
fn planner_with(toml: &str) -> Planner {
    let cfg = bound_config::Config::with_overrides(toml, "t.toml").unwrap();
    Planner::new(bound_planner::PlannerConfig::from_config(&cfg).unwrap(), &bound_model::Robot::a1())
}

fn stand_height(planner: &Planner) -> f64 {
    -planner.model().feet_body_m[0].z
}

fn net_force(plan: &LegPlan) -> Vector3<f64> {
    plan.f_world_n.iter().map(|f| Vector3::new(f[0].into(), f[1].into(), f[2].into())).sum()
}

#[test]
fn standing_at_the_target_height_carries_the_weight() {
    let mut planner = Planner::a1_default();
    let h = stand_height(&planner);
    let cmd = UserCommand { mode: UserCommand::MODE_STAND, ..Default::default() };
    let mut plan = LegPlan::default();
    for k in 0..5 {
        plan = planner.step(&estimate(&planner, 2 * k, h, 0.0), &cmd);
    }
    assert_eq!(plan.qp_status, LegPlan::QP_OK);
    assert!(plan.stance.iter().all(|&s| s));
    let weight = planner.model().mass_kg * 9.81;
    let f = net_force(&plan);
    // The CoM sits a little off the support centre: the PD asks for a small correction.
    assert!((f.z - weight).abs() < 0.05 * weight, "net {f} vs m g {weight}");
    let mu = planner.config().mu as f32;
    for leg in &plan.f_world_n {
        assert!(leg[2] > 0.0 && leg[0].abs() <= mu * leg[2] + 1e-4 && leg[1].abs() <= mu * leg[2] + 1e-4);
    }
    assert!(plan.qp_solve_us > 0.0 && plan.qp_iterations > 0);
}

/// The planner stands the hips where wbc does: at USER_COMMAND.body_height_m, or where the
/// URDF's stand pose puts them without one, above the ground under the feet (it had its own
/// 0.3 m, measured from the feet's centres: 1.5 cm below wbc's stand).
#[test]
fn the_standing_plan_puts_the_hips_where_wbc_stands_them() {
    let robot = bound_model::Robot::a1();
    let stand_pose = robot.stand_hip_height_m();
    assert!((0.3..0.36).contains(&stand_pose), "the A1's stand pose: hips {stand_pose} m up");
    for (asked, want) in [(0.0, stand_pose), (0.25, 0.25)] {
        let mut planner = Planner::a1_default();
        let cmd = UserCommand { mode: UserCommand::MODE_STAND, body_height_m: asked as f32, ..Default::default() };
        let e = estimate(&planner, 0, stand_height(&planner), 0.0);
        let plan = planner.step(&e, &cmd);
        for leg in bound_model::Leg::ALL {
            let i = leg.index();
            let ground = f64::from(e.p_foot_world_m[i][2]) - robot.foot_radius_m(leg);
            let hip = f64::from(plan.p_hip_des_world_m[i][2]) - ground;
            assert!((hip - want).abs() < 1e-4, "{leg}: asked {asked}, hip planned {hip} m up, wbc stands it {want}");
        }
    }
}

/// Gravity is `[sim] gravity_mps2`, the one key for it (the planner had 9.81 built in).
#[test]
fn standing_carries_the_configured_gravity() {
    let cfg = bound_config::Config::with_overrides("[sim]\ngravity_mps2 = 5.0\n", "moon.toml").unwrap();
    let mut planner = Planner::new(bound_planner::PlannerConfig::from_config(&cfg).unwrap(), &bound_model::Robot::a1());
    let h = stand_height(&planner);
    let cmd = UserCommand { mode: UserCommand::MODE_STAND, ..Default::default() };
    let mut plan = LegPlan::default();
    for k in 0..5 {
        plan = planner.step(&estimate(&planner, 2 * k, h, 0.0), &cmd);
    }
    let weight = planner.model().mass_kg * 5.0;
    let f = net_force(&plan);
    assert!((f.z - weight).abs() < 0.05 * weight, "net {f} vs m g {weight} at g = 5 m/s²");
}

#[test]
fn damping_plans_no_force() {
    let mut planner = Planner::a1_default();
    let cmd = UserCommand { mode: UserCommand::MODE_DAMPING, ..Default::default() };
    let plan = planner.step(&estimate(&planner, 0, 0.3, 0.0), &cmd);
    assert_eq!(plan.qp_status, LegPlan::QP_NOT_RUN);
    assert_eq!(net_force(&plan), Vector3::zeros());
}

#[test]
fn bounding_alternates_pairs_and_swing_legs_get_no_force() {
    let mut planner = Planner::a1_default();
    let h = stand_height(&planner);
    let cmd = UserCommand {
        mode: UserCommand::MODE_BOUND,
        template_id: UserCommand::TEMPLATE_SLIP,
        vx_mps: 1.0,
        ..Default::default()
    };
    let (mut front_stance, mut rear_stance, mut flight) = (0, 0, 0);
    for k in 0..260 {
        let tick = 2 * k;
        // The estimator reports contact where the schedule says stance.
        let e = estimate_on_schedule(&planner, tick, h, 1.0);
        let plan = planner.step(&e, &cmd);
        assert_eq!(plan.template_id, UserCommand::TEMPLATE_SLIP);
        assert_eq!(plan.stance[0], plan.stance[1]);
        assert_eq!(plan.stance[2], plan.stance[3]);
        for i in 0..4 {
            if !plan.stance[i] {
                assert_eq!(plan.f_world_n[i], [0.0; 3], "swing leg {i} got force");
                assert!((plan.swing_height_m[i] - 0.08).abs() < 1e-6);
                let end = plan.swing_end_world_m[i];
                assert!((end[2] - 0.02).abs() < 1e-6, "footholds are on the ground (foot centre one radius up)");
                assert!(end[0] as f64 > e.p_world_m[0] as f64 - 0.5, "foothold near the body");
            } else {
                assert!(plan.f_world_n[i][2] >= -1e-4, "stance fz {}", plan.f_world_n[i][2]);
                assert!(plan.p_hip_des_world_m[i][2] > 0.2, "a hip target above the ground");
            }
        }
        match (plan.stance[0], plan.stance[2]) {
            (true, false) => front_stance += 1,
            (false, true) => rear_stance += 1,
            (false, false) => {
                flight += 1;
                assert_eq!(plan.qp_status, LegPlan::QP_NOT_RUN);
            }
            (true, true) => panic!("both pairs in stance in a bound"),
        }
    }
    // 0.52 s of planning at 500 Hz: two strides.
    assert!((front_stance as f64 - 104.0).abs() <= 2.0, "{front_stance}");
    assert!((rear_stance as f64 - 104.0).abs() <= 2.0, "{rear_stance}");
    assert!((flight as f64 - 52.0).abs() <= 4.0, "{flight}");
}

#[test]
fn a_request_beyond_friction_is_reported_infeasible() {
    let mut planner = Planner::a1_default();
    let h = stand_height(&planner);
    let cmd = UserCommand { mode: UserCommand::MODE_STAND, ..Default::default() };
    // The robot is 0.4 m to the side of where standing wants it: the PD asks for
    // far more lateral acceleration than mu allows.
    let mut e = estimate(&planner, 0, h, 0.0);
    e.p_world_m[1] = 0.4;
    e.v_world_mps[1] = 2.0;
    let plan = planner.step(&e, &cmd);
    assert_eq!(plan.qp_status, LegPlan::QP_INFEASIBLE);
    let f = net_force(&plan);
    let mu = planner.config().mu;
    assert!(f.y.abs() <= mu * f.z + 1e-3, "the forces sent still respect friction: {f}");
    assert_eq!(planner.stats.qp_infeasible, 1);
}

#[test]
fn a_nan_estimate_is_counted_and_plans_nothing() {
    let mut planner = Planner::a1_default();
    let mut e = estimate(&planner, 0, 0.3, 0.0);
    e.v_world_mps[0] = f32::NAN;
    let cmd = UserCommand { mode: UserCommand::MODE_BOUND, ..Default::default() };
    let plan = planner.step(&e, &cmd);
    assert_eq!(planner.stats.bad_estimates, 1);
    assert_eq!(net_force(&plan), Vector3::zeros());
    assert_eq!(plan.qp_status, LegPlan::QP_NOT_RUN);
}

/// wbc answers a state it rejects with a default estimate (zero quaternion):
/// counted and planned as nothing, never a panic.
#[test]
fn an_estimate_without_an_orientation_is_counted_not_planned() {
    let mut planner = Planner::a1_default();
    let h = stand_height(&planner);
    let bound =
        UserCommand { mode: UserCommand::MODE_BOUND, template_id: UserCommand::TEMPLATE_SLIP, ..Default::default() };
    for k in 0..50 {
        planner.step(&estimate(&planner, 2 * k, h, 1.0), &bound);
    }
    let rejected = StateEstimate { utime: 100_000, tick: 100, ..Default::default() };
    let plan = planner.step(&rejected, &bound);
    assert_eq!(planner.stats.bad_estimates, 1);
    assert_eq!(plan.f_world_n, [[0.0; 3]; 4]);
}

/// A swap of the state source: estimates going back in time (or far ahead)
/// restart the gait from its beginning instead of planning from a stale clock.
#[test]
fn a_jump_in_the_estimates_restarts_the_gait() {
    let mut planner = Planner::a1_default();
    let h = stand_height(&planner);
    let bound =
        UserCommand { mode: UserCommand::MODE_BOUND, template_id: UserCommand::TEMPLATE_SLIP, ..Default::default() };
    planner.step(&estimate(&planner, 0, h, 0.0), &bound);
    for k in 1..100 {
        planner.step(&estimate(&planner, 50_000 + 2 * k, h, 0.0), &bound);
    }
    assert_eq!(planner.stats.resets, 1, "0 -> 50 s is a jump");
    let again = planner.step(&estimate(&planner, 10, h, 0.0), &bound);
    assert_eq!(planner.stats.resets, 2, "back in time is a jump");
    // Exactly what a planner that never saw the old source plans.
    let mut fresh = Planner::a1_default();
    let expected = fresh.step(&estimate(&fresh, 10, h, 0.0), &bound);
    assert_eq!((again.phase, again.stance, again.f_world_n), (expected.phase, expected.stance, expected.f_world_n));
}

/// CoM driving's velocity target is clamped around the measured velocity by its own
/// `com_velocity_clamp_mps` (the authors' CoM state: 0.2 m/s): standing still under a 2 m/s
/// command, the front pair asks for less forward force with 0.2 than with 1.9, and LIP and
/// SLIP do not see the setting.
#[test]
fn com_driving_has_its_own_velocity_clamp() {
    let forward_force = |template_id: i8, com_clamp_x: f64| {
        let cfg = PlannerConfig {
            com_velocity_clamp_mps: [com_clamp_x, 0.2],
            command_accel_mps2: 1e6,
            command_jerk_mps3: 1e6,
            ..PlannerConfig::defaults()
        };
        let mut planner = Planner::new(cfg, &bound_model::Robot::a1());
        let h = stand_height(&planner);
        let cmd = UserCommand { mode: UserCommand::MODE_BOUND, template_id, vx_mps: 2.0, ..Default::default() };
        // The second tick of front stance (the first has no time step to move the shaped
        // command in), the robot still.
        let mut plan = LegPlan::default();
        for tick in [0, 2] {
            let mut e = estimate(&planner, tick, h, 0.0);
            let sched = planner.gait().at(tick as f64 * 1e-3);
            for i in 0..4 {
                e.contact[i] = if sched[i].stance { 1.0 } else { 0.0 };
            }
            plan = planner.step(&e, &cmd);
        }
        assert!(plan.stance[0] && !plan.stance[2], "front stance");
        net_force(&plan).x
    };
    let (tight, loose) = (forward_force(UserCommand::TEMPLATE_COM, 0.2), forward_force(UserCommand::TEMPLATE_COM, 1.9));
    assert!(tight < loose - 5.0, "CoM driving: {tight} N with 0.2 m/s, {loose} N with 1.9");
    let (a, b) = (forward_force(UserCommand::TEMPLATE_SLIP, 0.2), forward_force(UserCommand::TEMPLATE_SLIP, 1.9));
    assert_eq!(a, b, "SLIP ignores CoM driving's clamp");
}

#[test]
fn footholds_stay_within_the_legs_reach_and_a_late_leg_reaches_on_down() {
    let mut planner = Planner::a1_default();
    let cfg = planner.config().clone();
    assert!(cfg.touchdown_leg_length_m > 0.0 && cfg.late_touchdown_reach_mps > 0.0, "on by default");
    let (h, v): (f64, f64) = (0.30, 3.0);
    let cmd = UserCommand {
        mode: UserCommand::MODE_BOUND,
        template_id: UserCommand::TEMPLATE_SLIP,
        vx_mps: v as f32,
        ..Default::default()
    };
    let radius: f64 = 0.02;
    // Every swing ends this far below the ground at this speed (touchdown_depth_m's ramp).
    let depth = bound_planner::swing::touchdown_depth_m(&cfg, bound_planner::templates::Template::Slip, v);
    let reach = (cfg.touchdown_leg_length_m.powi(2) - (h - radius).powi(2)).sqrt();
    let (mut checked, mut late_seen, mut deepest) = (0, 0, 0.0f64);
    for k in 0..260 {
        let tick = 2 * k;
        let mut e = estimate(&planner, tick, h, v);
        let sched = planner.gait().at(tick as f64 * 1e-3);
        for i in 0..4 {
            // The front feet never find the ground; the rear ones land on time.
            e.contact[i] = if sched[i].stance && i >= 2 { 1.0 } else { 0.0 };
        }
        let plan = planner.step(&e, &cmd);
        for i in 0..4 {
            if plan.stance[i] {
                continue;
            }
            let end = plan.swing_end_world_m[i];
            let hip_x = f64::from(e.p_world_m[0]) + planner.model().hips_body_m[i].x;
            let to_touchdown_s =
                (1.0 - f64::from(plan.phase[i])) * planner.gait().swing_s(bound_planner::gait::pair_of(i));
            let ahead = f64::from(end[0]) - (hip_x + v * to_touchdown_s);
            assert!(ahead <= reach + 1e-4, "leg {i}: {ahead:.3} m ahead, reach {reach:.3} m");
            checked += 1;
            if sched[i].stance {
                // Late: below the ground by 0.5 m/s since the scheduled touchdown, at most 4 cm.
                let late_s = sched[i].phase * planner.gait().stance_s(bound_planner::gait::pair_of(i));
                let want = radius - depth - (late_s * cfg.late_touchdown_reach_mps).min(cfg.late_touchdown_reach_max_m);
                assert!((f64::from(end[2]) - want).abs() < 1e-5, "leg {i}: end z {} want {want}", end[2]);
                late_seen += 1;
                deepest = deepest.max(radius - depth - f64::from(end[2]));
            } else {
                assert!((f64::from(end[2]) - (radius - depth)).abs() < 1e-6, "an on-time swing ends at the set depth");
            }
        }
    }
    assert!(checked > 200 && late_seen > 50, "{checked} swings, {late_seen} late");
    // A leg is late until late_touchdown_phase of its stance; then it stands, found or not.
    let latest = cfg.late_touchdown_phase
        * planner.gait().stance_s(0).max(planner.gait().stance_s(1))
        * cfg.late_touchdown_reach_mps;
    assert!(deepest > 0.8 * latest && deepest <= latest + 1e-6, "reached {deepest:.4} m below, at most {latest:.4}");
}

/// A late leg keeps aiming where its swing aimed on schedule (`late_touchdown_holds_foothold`):
/// at 3 m/s the foothold stays put in the world while the trunk runs on; recomputed from the
/// hip instead, it runs on with the trunk (so the foot would land moving at its speed).
#[test]
fn a_late_leg_holds_its_foothold_in_the_world() {
    let drift = |hold: bool| {
        // The authors' stride at 3 m/s (a flat motor curve's gait).
        let mut planner =
            planner_with(&format!("[planner]\ngait_motor = \"gazebo\"\nlate_touchdown_holds_foothold = {hold}\n"));
        let v = 3.0;
        let cmd = UserCommand {
            mode: UserCommand::MODE_BOUND,
            template_id: UserCommand::TEMPLATE_SLIP,
            vx_mps: v as f32,
            ..Default::default()
        };
        // (on-schedule end x, the late ends' x) of front-right swings whose feet never land.
        let (mut on_time, mut worst, mut late_ticks) = (None::<f32>, 0.0f32, 0);
        for k in 0..600 {
            let tick = 2 * k;
            let mut e = estimate(&planner, tick, 0.30, v);
            let sched = planner.gait().at(tick as f64 * 1e-3);
            for i in 0..4 {
                e.contact[i] = if sched[i].stance && i >= 2 { 1.0 } else { 0.0 };
            }
            let plan = planner.step(&e, &cmd);
            let end_x = plan.swing_end_world_m[0][0];
            match (plan.stance[0], sched[0].stance) {
                (false, false) => on_time = Some(end_x),
                // (Late before any swing on schedule: the bound's first stance.)
                (false, true) => {
                    if let Some(held) = on_time {
                        worst = worst.max((end_x - held).abs());
                        late_ticks += 1;
                    }
                }
                _ => on_time = None,
            }
        }
        assert!(late_ticks > 30, "{late_ticks} late plans");
        worst
    };
    let (held, followed) = (drift(true), drift(false));
    // Late for up to late_touchdown_phase (0.25) of a 0.104 s stance: the trunk moves 7.8 cm.
    assert!(held < 1e-6, "held: the late foothold moved {held} m");
    assert!(followed > 0.05, "recomputed: it runs on with the trunk, {followed} m");
}

/// `hip_height_with_pitch`: each pair's stance hip target moves by where the cosine pitch's
/// mean puts those hips (front up, rear down, `templates::pitch_mean_hip_rise_m`), and only
/// for the pairs the setting names; CoM driving's targets do not move.
#[test]
fn hip_targets_follow_the_pitch_means_rise_for_the_pairs_named() {
    let v = 3.0;
    // Mean stance hip target height, front and rear pair, over two strides.
    let targets = |setting: &str, template: i8| {
        let (setting, share) = setting.split_once(' ').unwrap_or((setting, "1.0"));
        // At a flat motor curve's stride (0.242 s at 3 m/s), where the gate allows the whole rise.
        let mut planner = planner_with(&format!(
            "[planner]\ngait_motor = \"gazebo\"\nhip_height_with_pitch = \"{setting}\"\nhip_rise_share = {share}\n"
        ));
        let cmd = UserCommand {
            mode: UserCommand::MODE_BOUND,
            template_id: template,
            vx_mps: v as f32,
            ..Default::default()
        };
        let mut sums = [(0.0, 0usize); 2];
        for k in 0..260 {
            let tick = 2 * k;
            let e = estimate_on_schedule(&planner, tick, 0.28, v);
            let plan = planner.step(&e, &cmd);
            for (pair, leg) in [(0, 0), (1, 2)] {
                if plan.stance[leg] {
                    sums[pair].0 += f64::from(plan.p_hip_des_world_m[leg][2]);
                    sums[pair].1 += 1;
                }
            }
        }
        sums.map(|(s, n)| {
            assert!(n > 50, "{n} stance plans");
            s / n as f64
        })
    };
    let model = Planner::a1_default().model().clone();
    let rise = |leg: usize| {
        let x = model.hips_body_m[leg].x - model.com_body_m.x;
        bound_planner::templates::pitch_mean_hip_rise_m(v, 1.0, x)
    };
    let (front_up, rear_up) = (rise(0), rise(2));
    assert!(front_up > 0.015 && rear_up < -0.015, "{front_up} {rear_up}");
    let slip = UserCommand::TEMPLATE_SLIP;
    let off = targets("off", slip);
    let front = targets("front", slip);
    let both = targets("both", slip);
    assert!((front[0] - off[0] - front_up).abs() < 1e-4, "front raised: {off:?} {front:?}");
    assert!((front[1] - off[1]).abs() < 1e-4, "rear as before: {off:?} {front:?}");
    assert!((both[0] - off[0] - front_up).abs() < 1e-4 && (both[1] - off[1] - rear_up).abs() < 1e-4, "{both:?}");
    let half = targets("front 0.5", slip);
    assert!((half[0] - off[0] - 0.5 * front_up).abs() < 1e-4 && (half[1] - off[1]).abs() < 1e-4, "{half:?}");
    let com = UserCommand::TEMPLATE_COM;
    assert_eq!(targets("both", com), targets("off", com), "CoM driving's targets stay");
}

/// Each leg's swing ends (x, world) over the first stride at `v` m/s, every leg on schedule.
fn swing_ends_x(planner: &mut Planner, v: f64) -> [f64; 4] {
    let cmd = UserCommand {
        mode: UserCommand::MODE_BOUND,
        template_id: UserCommand::TEMPLATE_SLIP,
        vx_mps: v as f32,
        ..Default::default()
    };
    let mut ends = [0.0; 4];
    for k in 0..130 {
        let tick = 2 * k;
        let e = estimate_on_schedule(planner, tick, 0.28, v);
        let plan = planner.step(&e, &cmd);
        for i in 0..4 {
            if !plan.stance[i] {
                ends[i] = f64::from(plan.swing_end_world_m[i][0]);
            }
        }
    }
    ends
}

#[test]
fn rear_footholds_move_back_by_the_setting_and_the_front_ones_stay() {
    // At 3 m/s the whole shift (feet_spread_full_mps); the reach limit off, which would
    // otherwise cut the authors' rear footholds there.
    let v = 3.0;
    let no_reach = "[planner]\ntouchdown_leg_length_m = 0.0\n";
    let authors = swing_ends_x(&mut planner_with(no_reach), v);
    let back = swing_ends_x(&mut planner_with(&format!("{no_reach}rear_foothold_back_m = 0.06\n")), v);
    for i in 0..2 {
        assert!((back[i] - authors[i]).abs() < 1e-4, "front leg {i}: {authors:?} {back:?}");
    }
    for i in 2..4 {
        assert!((authors[i] - back[i] - 0.06).abs() < 1e-4, "rear leg {i}: {authors:?} {back:?}");
    }
}

#[test]
fn the_speed_loop_gives_a_lagging_robot_more_than_its_command_but_not_com_driving() {
    // A robot held at 1.5 m/s against a 2 m/s command for 2 s: with the loop on, the
    // templates' hip velocity target grows past the command; CoM driving's stays.
    let hip_speed_target = |toml: &str, template: i8| {
        let mut planner = planner_with(&format!("{UNSHAPED}{}", toml.trim_start_matches("[planner]\n")));
        let cmd =
            UserCommand { mode: UserCommand::MODE_BOUND, template_id: template, vx_mps: 2.0, ..Default::default() };
        let mut last = 0.0;
        // One standing tick first, so that the bound's first tick has a time step and the
        // (unshaped) command is 2 m/s throughout.
        planner.step(&estimate(&planner, 0, 0.28, 1.5), &UserCommand::default());
        for k in 1..1001 {
            let tick = 2 * k;
            let e = estimate_on_schedule(&planner, tick, 0.28, 1.5);
            let plan = planner.step(&e, &cmd);
            assert_eq!(plan.vx_shaped_mps, 2.0);
            if let Some(i) = (0..4).find(|&i| plan.stance[i]) {
                last = f64::from(plan.v_hip_des_world_mps[i][0]);
                // LEG_PLAN says what the loop added: the stance hips run at the (shaped)
                // command + trim.
                let given = f64::from(plan.vx_shaped_mps) + f64::from(plan.vx_trim_mps);
                assert!(
                    (last - given).abs() < 1e-3,
                    "hip {last} m/s against {} + trim {}",
                    plan.vx_shaped_mps,
                    plan.vx_trim_mps
                );
            }
        }
        last
    };
    let slip = UserCommand::TEMPLATE_SLIP;
    let on = "[planner]\nspeed_trim_gain_per_s = 0.5\nspeed_trim_max_mps = 0.4\n";
    let off = "[planner]\nspeed_trim_gain_per_s = 0.0\n";
    assert!((hip_speed_target(off, slip) - 2.0).abs() < 1e-3, "off: the command");
    // 0.5 /s x 0.5 m/s x 2 s = 0.5 m/s, held to the 0.4 m/s bound.
    assert!((hip_speed_target(on, slip) - 2.4).abs() < 1e-3, "{}", hip_speed_target(on, slip));
    // The defaults: the same gain, bounded at 0.1 m/s for a flat motor curve, at 1 m/s for one
    // whose torque falls with speed (the default [sim] actuator, "linear").
    let gazebo = "[planner]\ngait_motor = \"gazebo\"\n";
    assert!((hip_speed_target(gazebo, slip) - 2.1).abs() < 1e-3, "{}", hip_speed_target(gazebo, slip));
    assert!((hip_speed_target("", slip) - 2.5).abs() < 1e-3, "{}", hip_speed_target("", slip));
    let com = UserCommand::TEMPLATE_COM;
    assert!((hip_speed_target(on, com) - hip_speed_target(off, com)).abs() < 1e-6, "CoM driving untrimmed");
}

#[test]
fn at_speed_slip_strides_faster_and_leg_plan_says_at_what_period() {
    // A robot at 3.75 m/s: with period_sweep_max_m 0.3 SLIP's stride is 0.3 / (3.75 x 0.4) =
    // 0.2 s; CoM driving (not in period_templates) keeps the authors' 0.26 s.
    let strides = |template: i8| {
        let mut planner = planner_with("[planner]\nperiod_sweep_max_m = 0.3\n");
        let stand = planner.step(&estimate(&planner, 0, 0.28, 0.0), &UserCommand::default());
        assert_eq!(stand.period_s, 0.0, "standing: no stride");
        let cmd =
            UserCommand { mode: UserCommand::MODE_BOUND, template_id: template, vx_mps: 3.75, ..Default::default() };
        let (mut periods, mut touchdowns, mut was_stance) = (vec![], vec![], true);
        for k in 1..1000 {
            let tick = 2 * k;
            let plan = planner.step(&estimate_on_schedule(&planner, tick, 0.26, 3.75), &cmd);
            periods.push(plan.period_s);
            if plan.stance[0] && !was_stance {
                touchdowns.push(tick as f64 * 1e-3);
            }
            was_stance = plan.stance[0];
        }
        let gaps: Vec<f64> = touchdowns.windows(2).map(|w| w[1] - w[0]).collect();
        (periods, gaps)
    };
    let (slip, slip_gaps) = strides(UserCommand::TEMPLATE_SLIP);
    assert!(slip.iter().all(|p| (p - 0.2).abs() < 1e-6), "{:?}", &slip[..5]);
    assert!(slip_gaps.len() > 5 && slip_gaps.iter().all(|g| (g - 0.2).abs() < 0.0025), "{slip_gaps:?}");
    let (com, com_gaps) = strides(UserCommand::TEMPLATE_COM);
    assert!(com.iter().all(|p| (p - 0.26).abs() < 1e-6));
    assert!(com_gaps.iter().all(|g| (g - 0.26).abs() < 0.0025), "{com_gaps:?}");
}

#[test]
fn stance_joints_at_their_limit_hold_the_speed_down_and_slow_ones_do_not() {
    // A robot at 3 m/s, asked 3.5, whose joints all turn at `dq` rad/s for 1 s: the governor,
    // on for LIP, lowers the speed the templates are given when the stance joints pass the
    // URDF's 21 rad/s, and says so in LEG_PLAN; under it, or off, the command passes.
    let run = |toml: &str, dq: f32| {
        let mut planner = planner_with(&format!("{UNSHAPED}speed_trim_gain_per_s = 0.0\n{toml}"));
        let cmd = UserCommand {
            mode: UserCommand::MODE_BOUND,
            template_id: UserCommand::TEMPLATE_LIP,
            vx_mps: 3.5,
            ..Default::default()
        };
        let (mut governed, mut hip_vx) = (0.0, 0.0);
        for k in 0..500 {
            let mut e = estimate_on_schedule(&planner, 2 * k, 0.28, 3.0);
            e.dq = [dq; 12];
            let plan = planner.step(&e, &cmd);
            governed = plan.vx_governed_mps;
            if let Some(i) = (0..4).find(|&i| plan.stance[i]) {
                hip_vx = f64::from(plan.v_hip_des_world_mps[i][0]);
            }
        }
        (governed, hip_vx, planner.stats.governed_steps)
    };
    let on = "speed_governor_templates = [\"lip\"]\nspeed_governor_limit = 1.0\nspeed_governor_release = 0.95\n";
    let (governed, hip_vx, steps) = run(on, 22.0);
    // From the 3 m/s it runs at, falling at 0.5 m/s² while a leg stands (not in the flights:
    // a fifth of the stride each side).
    assert!(governed > 0.5 + 0.3 && governed < 0.5 + 0.5 + 1e-3, "took off {governed} m/s");
    assert!(hip_vx < 3.5 - 0.5, "the stance hips are driven at {hip_vx} m/s");
    assert!(steps > 300, "{steps} governed plans");
    assert_eq!(run(on, 18.0).0, 0.0, "joints under the limit");
    let (off, off_hip_vx, off_steps) = run("speed_governor_templates = []\n", 22.0);
    assert_eq!((off, off_steps), (0.0, 0));
    assert!(off_hip_vx > 3.4, "off: the command ({off_hip_vx} m/s)");
}

#[test]
fn swings_end_the_set_depth_below_the_expected_ground() {
    // Every foot on schedule at 2 m/s, LIP: each swing's end is the foothold's height less
    // touchdown_depth_m (its speed ramp past), and only its height changes.
    let ends = |toml: &str| {
        let mut planner = planner_with(toml);
        let cmd = UserCommand {
            mode: UserCommand::MODE_BOUND,
            template_id: UserCommand::TEMPLATE_LIP,
            vx_mps: 2.0,
            ..Default::default()
        };
        let mut ends = Vec::new();
        for k in 0..500 {
            let e = estimate_on_schedule(&planner, 2 * k, 0.28, 2.0);
            let plan = planner.step(&e, &cmd);
            ends.extend((0..4).filter(|&i| !plan.stance[i]).map(|i| plan.swing_end_world_m[i]));
        }
        ends
    };
    let ground = ends("[planner]\ntouchdown_depth_m = 0.0\n");
    let at = |from: f64, full: f64, templates: &str| {
        ends(&format!(
            "[planner]\ntouchdown_depth_m = 0.03\ntouchdown_depth_from_mps = {from}\ntouchdown_depth_full_mps = {full}\ntouchdown_depth_templates = {templates}\n"
        ))
    };
    // All of it (the ramp done by 1 m/s), half (2 m/s half way up), none (not yet begun, or
    // LIP not in the list).
    let cases = [
        (0.0, 1.0, "[\"lip\"]", 1.0),
        (1.0, 3.0, "[\"lip\"]", 0.5),
        (2.5, 3.0, "[\"lip\"]", 0.0),
        (0.0, 1.0, "[\"slip\"]", 0.0),
    ];
    for (from, full, templates, share) in cases {
        let deep = at(from, full, templates);
        assert!(!ground.is_empty() && ground.len() == deep.len());
        for (g, d) in ground.iter().zip(&deep) {
            assert!((g[2] - d[2] - 0.03 * share).abs() < 1e-5, "ramp {from}-{full}: end {g:?} against {d:?}");
            assert!((g[0] - d[0]).abs() < 1e-5 && (g[1] - d[1]).abs() < 1e-5, "end {g:?} against {d:?}");
        }
    }
}

/// A full-stick step at the start of a bound (0 to 3 m/s, and a 1 rad/s turn): the templates
/// are given the command within `[planner] command_accel_mps2` / `command_jerk_mps3` (and the
/// yaw pair), LEG_PLAN says what they were given, and the shaped command reaches the stick's
/// in the time the limits allow.
#[test]
fn a_command_step_reaches_the_templates_within_the_shaping_limits() {
    let mut planner = planner_with("");
    let cfg = PlannerConfig::defaults();
    let (speed, yaw) = (cfg.speed_shaping(), cfg.yaw_shaping());
    let cmd = UserCommand {
        mode: UserCommand::MODE_BOUND,
        template_id: UserCommand::TEMPLATE_SLIP,
        vx_mps: 3.0,
        yaw_rate_radps: 1.0,
        ..Default::default()
    };
    let settle_s = speed.settle_s(3.0).max(yaw.settle_s(1.0));
    let ticks = ((settle_s + 0.1) / 0.002) as i64;
    let (mut prev, mut prev_rate) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
    for k in 0..ticks {
        let plan = planner.step(&estimate_on_schedule(&planner, 2 * k, 0.28, 0.0), &cmd);
        let now = (f64::from(plan.vx_shaped_mps), f64::from(plan.yaw_rate_shaped_radps));
        let rate = ((now.0 - prev.0) / 0.002, (now.1 - prev.1) / 0.002);
        // f32 in LEG_PLAN: a little slack on the derivatives.
        assert!(rate.0.abs() <= speed.accel_per_s * 1.01 + 1e-3, "tick {k}: {} m/s²", rate.0);
        assert!(rate.1.abs() <= yaw.accel_per_s * 1.01 + 1e-3, "tick {k}: {} rad/s²", rate.1);
        if k > 1 {
            assert!((rate.0 - prev_rate.0).abs() / 0.002 <= speed.jerk_per_s2 * 1.05 + 0.5, "tick {k}: jerk");
        }
        assert!(now.0 <= 3.0 && now.1 <= 1.0, "no overshoot: {now:?}");
        (prev, prev_rate) = (now, rate);
    }
    assert_eq!(prev, (3.0, 1.0), "on the command after {settle_s} s");
}

/// A planner restarted under a robot already running takes over at the robot's speed, not
/// from rest: its first shaped command is the measured forward speed.
#[test]
fn a_bound_begins_from_the_speed_the_robot_has() {
    let mut planner = planner_with("");
    let cmd = UserCommand { mode: UserCommand::MODE_BOUND, vx_mps: 3.0, ..Default::default() };
    let first = planner.step(&estimate_on_schedule(&planner, 0, 0.28, 2.5), &cmd);
    assert_eq!(first.vx_shaped_mps, 2.5);
    let next = planner.step(&estimate_on_schedule(&planner, 2, 0.28, 2.5), &cmd);
    assert!(next.vx_shaped_mps > 2.5 && next.vx_shaped_mps < 2.5 + 0.01, "{}", next.vx_shaped_mps);
}

/// Turning left at 2 m/s and 1 rad/s (the shaped command settled): the stance pulls the body
/// toward the inside of the turn with the centripetal force, m v ω or more (a stance carries
/// the flights too), and the swing feet land outward of where they land running straight.
#[test]
fn a_turn_at_speed_pulls_the_body_inward_and_steps_outward() {
    let run = |yaw_rate_radps: f32| {
        let mut planner = planner_with("");
        let cmd = UserCommand {
            mode: UserCommand::MODE_BOUND,
            template_id: UserCommand::TEMPLATE_SLIP,
            vx_mps: 2.0,
            yaw_rate_radps,
            ..Default::default()
        };
        // The robot runs at 2 m/s (so that the shaped speed starts there) along the heading
        // the planner commands, on the arc it turns: its trunk and feet turned with it.
        let (mut yaw, mut p) = (0.0f64, Vector3::new(0.0, 0.0, 0.28));
        let (mut force_y, mut foot_y) = (vec![], vec![]);
        for k in 0..1500 {
            let heading = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
            let mut e = estimate_on_schedule(&planner, 2 * k, 0.28, 2.0);
            let q = nalgebra::UnitQuaternion::from_rotation_matrix(&heading);
            e.quat = [q.w as f32, q.i as f32, q.j as f32, q.k as f32];
            e.p_world_m = [p.x as f32, p.y as f32, p.z as f32];
            let v = heading * Vector3::new(2.0, 0.0, 0.0);
            e.v_world_mps = [v.x as f32, v.y as f32, 0.0];
            for i in 0..4 {
                let f = p + heading * planner.model().feet_body_m[i];
                e.p_foot_world_m[i] = [f.x as f32, f.y as f32, 0.0];
            }
            let plan = planner.step(&e, &cmd);
            yaw += f64::from(plan.yaw_rate_shaped_radps) * 0.002;
            p += v * 0.002;
            if k < 1000 {
                continue;
            }
            assert!((plan.yaw_rate_shaped_radps - yaw_rate_radps).abs() < 1e-6, "shaped yaw rate settled");
            // Left of the heading: the force, and the front left foot's foothold from the trunk.
            if plan.stance.iter().any(|&s| s) {
                force_y.push((heading.inverse() * net_force(&plan)).y);
            }
            if !plan.stance[1] {
                let end = plan.swing_end_world_m[1];
                let from_trunk = Vector3::new(f64::from(end[0]), f64::from(end[1]), 0.0) - Vector3::new(p.x, p.y, 0.0);
                foot_y.push((heading.inverse() * from_trunk).y);
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        (mean(&force_y), mean(&foot_y))
    };
    let (straight_fy, straight_foot_y) = run(0.0);
    let (turning_fy, turning_foot_y) = run(1.0);
    let m = bound_model::Robot::a1().total_mass_kg();
    assert!(turning_fy - straight_fy > m * 2.0 * 1.0 * 0.9, "{turning_fy} N against {straight_fy} N straight");
    assert!(turning_foot_y < straight_foot_y - 0.02, "foothold y {turning_foot_y} against {straight_foot_y}");
}
