//! The controller against the simulated robot, in process (the stack's one loop).

use bound_model::{Leg, Robot};
use bound_planner::{PlanSchedule, Planner};
use bound_sim::{Engine, Sim, StartPose};
use bound_stack::{Stack, Tick};
use bound_types::bound::{A1State, LegPlan, UserCommand};
use bound_wbc::{Mode, Wbc, WbcConfig};
use nalgebra::Vector3;

fn cmd(mode: i8) -> UserCommand {
    UserCommand { mode, template_id: UserCommand::TEMPLATE_SLIP, ..Default::default() }
}

/// The stack of `sim` and `wbc` with the default planner.
fn stack(sim: Sim, wbc: Wbc) -> Stack {
    Stack::new(sim, wbc, Planner::a1_default(), PlanSchedule::defaults())
}

/// Steps `st` for `steps` ticks with the user command of tick `k` from
/// `user(k)`; `each` sees every tick.
fn run_with(st: &mut Stack, steps: usize, user: impl Fn(usize) -> UserCommand, mut each: impl FnMut(usize, &Tick)) {
    for k in 0..steps {
        let t = st.step(&user(k));
        each(k, &t);
    }
}

/// Ticks for a robot with its feet under its hips (the sim's stand or lie start) to stand
/// up: the stand-up (no fold, no wait: `[wbc.get_up]`) and 0.2 s to settle.
fn stood_up_ticks() -> usize {
    ((WbcConfig::defaults().stand_up_s + 0.2) * 1000.0).round() as usize
}

/// `run_with` under one fixed command.
fn run(st: &mut Stack, user: &UserCommand, steps: usize) {
    run_with(st, steps, |_| user.clone(), |_, _| {});
}

/// A plan with every leg in stance at `phase` of a 104 ms stance, answering `state`.
fn all_stance_plan(state: &A1State, template_id: i8, phase: f32) -> LegPlan {
    LegPlan {
        utime: state.utime,
        tick: state.tick,
        template_id,
        stance: [true; 4],
        phase: [phase; 4],
        phase_rate_hz: [9.6; 4],
        ..Default::default()
    }
}

/// SLIP bounding with the command ramping at 0.5 m/s² to `top`.
fn slip_ramp(top: f32) -> impl Fn(usize) -> UserCommand {
    move |k| UserCommand {
        mode: UserCommand::MODE_BOUND,
        template_id: UserCommand::TEMPLATE_SLIP,
        vx_mps: (k as f32 * 1e-3 * 0.5).min(top),
        ..Default::default()
    }
}

#[test]
fn stands_up_from_lying() {
    let mut sim = Sim::a1_default();
    sim.reset(StartPose::Lie).unwrap();
    let lying = sim.trunk_pose().translation.z;
    let mut st = stack(sim, Wbc::a1_default());
    run(&mut st, &cmd(UserCommand::MODE_STAND), 3000);
    let Stack { sim, wbc, .. } = &st;
    let z = sim.trunk_pose().translation.z;
    assert_eq!(wbc.mode(), &Mode::Standing);
    assert!(lying < 0.15 && (z - 0.33).abs() < 0.03, "lying at {lying} m, stood to {z} m");
    let (roll, pitch, _) = sim.trunk_pose().rotation.euler_angles();
    assert!(roll.abs() < 0.05 && pitch.abs() < 0.05, "upright: roll {roll} pitch {pitch}");
}

#[test]
fn the_estimate_follows_the_truth_standing_and_pushed() {
    let mut st = stack(Sim::a1_default(), Wbc::a1_default());
    run(&mut st, &cmd(UserCommand::MODE_STAND), 2000);
    let push = bound_types::bound::SimControl {
        command: bound_types::bound::SimControl::PUSH,
        push_force_world_n: [40.0, 20.0, 0.0],
        push_duration_s: 0.5,
        ..Default::default()
    };
    st.sim.control(&push).unwrap();
    let (mut sq_err, mut n, mut max_speed) = (0.0, 0, 0.0f64);
    let user = cmd(UserCommand::MODE_STAND);
    run_with(
        &mut st,
        1500,
        |_| user.clone(),
        |_, t| {
            let (truth, est) = (&t.truth, &t.estimate);
            sq_err += (0..3).map(|k| (f64::from(est.v_world_mps[k]) - truth.v_world_mps[k]).powi(2)).sum::<f64>();
            n += 1;
            max_speed = max_speed.max(truth.v_world_mps[0].hypot(truth.v_world_mps[1]));
            let dz = (f64::from(est.p_world_m[2]) - truth.p_world_m[2]).abs();
            assert!(dz < 0.01, "height estimate {} vs {}", est.p_world_m[2], truth.p_world_m[2]);
        },
    );
    let rmse = (sq_err / n as f64).sqrt();
    assert!(max_speed > 0.01, "the push moved the robot ({max_speed} m/s)");
    assert!(rmse < 0.05, "velocity RMSE {rmse} m/s");
}

#[test]
fn a_nan_or_absurd_state_means_damping() {
    let mut sim = Sim::a1_default();
    let mut wbc = Wbc::a1_default();
    let user = cmd(UserCommand::MODE_STAND);
    let mut state = sim.state();
    for _ in 0..10 {
        state = sim.step(&wbc.step(&state, None, &user).0);
    }
    assert!(matches!(wbc.mode(), Mode::StandingUp { .. }), "{:?}", wbc.mode());
    let mut bad = state.clone();
    bad.tick += 1;
    bad.dq[4] = f32::NAN;
    let (c, _) = wbc.step(&bad, None, &user);
    assert_eq!(c.mode, bound_types::bound::A1Command::MODE_DAMPING);
    assert_eq!(wbc.stats.bad_states, 1);
    let mut absurd = state.clone();
    absurd.tick += 2;
    absurd.q[0] = 40.0;
    assert_eq!(wbc.step(&absurd, None, &user).0.mode, bound_types::bound::A1Command::MODE_DAMPING);
}

#[test]
fn a_stale_plan_is_never_tracked() {
    let mut st = stack(Sim::a1_default(), Wbc::a1_default());
    run(&mut st, &cmd(UserCommand::MODE_STAND), stood_up_ticks());
    let Stack { sim, wbc, planner, .. } = &mut st;
    assert_eq!(wbc.mode(), &Mode::Standing);
    let bound = cmd(UserCommand::MODE_BOUND);
    let s0 = sim.state();
    let (c, est) = wbc.step(&s0, None, &bound);
    assert!(matches!(wbc.mode(), Mode::Bounding { .. }));
    let state = sim.step(&c);
    // A plan from 20 ms ago (limit 10 ms): the robot holds its stand pose instead.
    let mut old = planner.step(&est, &bound);
    old.utime = state.utime - 20_000;
    let (c, _) = wbc.step(&state, Some(&old), &bound);
    assert_eq!(c.kp[1], 200.0, "stand gains, not the plan's");
    assert_eq!(c.q_des[1], 0.67, "the stand pose");
    assert!(wbc.stats.stale_plans >= 1);
}

#[test]
fn a_new_state_source_resets_to_damping() {
    let mut sim = Sim::a1_default();
    let mut wbc = Wbc::a1_default();
    let user = cmd(UserCommand::MODE_STAND);
    let mut state = sim.state();
    for _ in 0..50 {
        state = sim.step(&wbc.step(&state, None, &user).0);
    }
    let mut other = state.clone();
    other.source = "a1".into();
    other.tick = 7;
    let (c, _) = wbc.step(&other, None, &user);
    assert_eq!(wbc.stats.source_changes, 1);
    assert_eq!(c.mode, bound_types::bound::A1Command::MODE_DAMPING);
    // Damping for swap_damping_s (0.5 s), then standing up again from where the legs are.
    let swap_us = (WbcConfig::defaults().swap_damping_s * 1e6) as i64;
    for k in 1..=swap_us / 1000 {
        other.tick += 1;
        other.utime += 1000;
        let (c, _) = wbc.step(&other, None, &user);
        if other.utime - state.utime < swap_us {
            assert_eq!(c.mode, bound_types::bound::A1Command::MODE_DAMPING, "{k} ms after the swap");
        }
    }
    assert!(matches!(wbc.mode(), Mode::StandingUp { .. }), "{:?}", wbc.mode());
    // Lost or skipped states (a stalled machine) are not a new source; a long jump is.
    other.tick += 3;
    other.utime += 3000;
    wbc.step(&other, None, &user);
    assert_eq!(wbc.stats.source_changes, 1);
    assert_eq!(wbc.stats.missed_states, 2);
    other.tick += 120;
    other.utime += 120_000;
    wbc.step(&other, None, &user);
    assert_eq!(wbc.stats.source_changes, 1, "120 ms stall");
    other.tick += 1000;
    other.utime += 1_000_000;
    wbc.step(&other, None, &user);
    assert_eq!(wbc.stats.source_changes, 2, "1 s ahead");
}

/// Stance legs push with -Jᵀ f: given the weight as the plan's forces (and
/// almost no joint stiffness), the robot holds itself up; with the sign
/// flipped it sinks.
#[test]
fn stance_force_mapping_has_the_right_sign() {
    let height_after = |sign: f32| {
        let mut st = stack(Sim::a1_default(), Wbc::a1_default());
        run(&mut st, &cmd(UserCommand::MODE_STAND), stood_up_ticks());
        let Stack { sim, wbc, planner, .. } = &mut st;
        let bound = cmd(UserCommand::MODE_BOUND);
        let s0 = sim.state();
        let (c, mut est) = wbc.step(&s0, None, &bound);
        let mut state = sim.step(&c);
        let weight = planner.model().mass_kg * 9.81;
        for _ in 0..400 {
            let mut plan = all_stance_plan(&state, UserCommand::TEMPLATE_COM, 0.0);
            for i in 0..4 {
                plan.f_world_n[i] = [0.0, 0.0, sign * (weight / 4.0) as f32];
                let hip = planner.model().hips_body_m[i];
                plan.p_hip_des_world_m[i] =
                    [est.p_world_m[0] + hip.x as f32, est.p_world_m[1] + hip.y as f32, est.p_world_m[2]];
            }
            let (c, e) = wbc.step(&state, Some(&plan), &bound);
            est = e;
            state = sim.step(&c);
        }
        sim.trunk_pose().translation.z
    };
    let (up, down) = (height_after(1.0), height_after(-1.0));
    assert!(up > 0.3, "with the weight as stance forces the trunk stays at {up} m");
    assert!(down < up - 0.05, "with the sign flipped it sinks to {down} m (vs {up} m)");
}

/// Stance joint targets move the hip at the plan's velocity over the fixed
/// foot: standing level and still, a hip asked to move forward at 1 m/s means
/// every foot moving backward at 1 m/s relative to the trunk (J dq_des); with
/// `stance_joint_rates` off the rates are zero.
#[test]
fn stance_joint_rates_follow_the_planned_hip_velocity() {
    let dq_des_with = |rates: bool| {
        let cfg = WbcConfig { stance_joint_rates: rates, ..WbcConfig::defaults() };
        let mut st = stack(Sim::a1_default(), Wbc::new(cfg, Robot::a1()));
        run(&mut st, &cmd(UserCommand::MODE_STAND), stood_up_ticks());
        let Stack { sim, wbc, .. } = &mut st;
        let state = sim.state();
        let mut plan = all_stance_plan(&state, UserCommand::TEMPLATE_COM, 0.5);
        for i in 0..4 {
            plan.v_hip_des_world_mps[i] = [1.0, 0.0, 0.0];
        }
        let (c, _) = wbc.step(&state, Some(&plan), &cmd(UserCommand::MODE_BOUND));
        (state, c)
    };
    let robot = Robot::a1();
    let (state, c) = dq_des_with(true);
    for leg in Leg::ALL {
        let k = 3 * leg.index();
        let q = [state.q[k], state.q[k + 1], state.q[k + 2]].map(f64::from);
        let dq = Vector3::new(c.dq_des[k], c.dq_des[k + 1], c.dq_des[k + 2]).cast::<f64>();
        let foot_v = robot.foot_jacobian(leg, q) * dq;
        assert!((foot_v - Vector3::new(-1.0, 0.0, 0.0)).norm() < 0.05, "{leg}: foot moves at {foot_v:?} in the trunk");
    }
    let (_, c) = dq_des_with(false);
    assert!(c.dq_des.iter().all(|&d| d == 0.0), "off: {:?}", c.dq_des);
}

/// A stance foot that pressed on the ground and then left it before its lift-off is not
/// driven: no stance force, its joints held where they are and damped
/// (`[wbc] unloaded_stance_ms`). One that has not landed yet keeps its stance force, and
/// so does every leg with the setting off.
#[test]
fn a_stance_leg_off_the_ground_is_damped_not_driven() {
    let command_with = |unloaded_stance_ms: f64, forces: &[i16]| {
        let cfg = WbcConfig { unloaded_stance_ms, ..WbcConfig::defaults() };
        let (kd, phase_from) = (cfg.unloaded_stance_kd, cfg.unloaded_stance_phase);
        let mut st = stack(Sim::a1_default(), Wbc::new(cfg, Robot::a1()));
        run(&mut st, &cmd(UserCommand::MODE_STAND), stood_up_ticks());
        let Stack { sim, wbc, .. } = &mut st;
        let mut state = sim.state();
        let mut c = None;
        for (k, &force) in forces.iter().enumerate() {
            state.tick += 1;
            state.utime += 1000;
            state.foot_force = [force; 4];
            let mut plan = all_stance_plan(&state, UserCommand::TEMPLATE_SLIP, phase_from as f32 + 0.01 * k as f32);
            plan.f_world_n = [[0.0, 0.0, 30.0]; 4];
            c = Some(wbc.step(&state, Some(&plan), &cmd(UserCommand::MODE_BOUND)).0);
        }
        (state, c.expect("a command"), kd, wbc.stats.unloaded_stance_ticks)
    };
    // Loaded for 5 ms, then 5 ms under the threshold (sim: 10 raw): unloaded from the third.
    let off_ground = [50, 50, 50, 50, 50, 0, 0, 0, 0, 0];
    let (state, c, kd, ticks) = command_with(3.0, &off_ground);
    assert_eq!(ticks, 4 * 3, "3 of the 5 ticks off the ground, 4 legs");
    for k in 0..12 {
        assert_eq!(c.tau_ff[k], 0.0, "joint {k}: no stance torque");
        assert_eq!((c.kp[k], c.kd[k], c.dq_des[k]), (0.0, kd as f32, 0.0), "joint {k}");
        assert_eq!(c.q_des[k], state.q[k], "joint {k} held where it is");
    }
    // Off: the same states are driven.
    let (_, c, _, ticks) = command_with(0.0, &off_ground);
    assert_eq!(ticks, 0);
    assert!(c.tau_ff.iter().any(|&t| t.abs() > 1.0), "off: stance torques {:?}", c.tau_ff);
    // Never loaded (landing late): driven.
    let (_, c, _, ticks) = command_with(3.0, &[0; 10]);
    assert_eq!(ticks, 0);
    assert!(c.tau_ff.iter().any(|&t| t.abs() > 1.0), "not landed yet: stance torques {:?}", c.tau_ff);
}

/// Eq 7 late in stance: a hip below its plan gets a vertical force of kp times the error,
/// the rear pair's kp being `compensation_rear_kp` in LIP and `compensation_rear_kp_slip` in
/// SLIP. Standing, with no planned force and the hips asked 5 cm higher, the rear legs are
/// driven in LIP, and in SLIP only as far as its own gain says.
#[test]
fn the_rear_compensation_takes_the_templates_own_gain() {
    let rear_torque = |template_id: i8, rear_kp_slip: f64| {
        let cfg =
            WbcConfig { compensation_delay_s: 0.0, compensation_rear_kp_slip: rear_kp_slip, ..WbcConfig::defaults() };
        let mut st = stack(Sim::a1_default(), Wbc::new(cfg, Robot::a1()));
        run(&mut st, &cmd(UserCommand::MODE_STAND), stood_up_ticks());
        let Stack { sim, wbc, planner, .. } = &mut st;
        let mut state = sim.state();
        let (_, est) = wbc.step(&state, None, &cmd(UserCommand::MODE_BOUND));
        let mut c = None;
        // A few ticks of the same still state, so that bounding has begun (t_bound_s > 0).
        for _ in 0..5 {
            state.tick += 1;
            state.utime += 1000;
            let mut plan = all_stance_plan(&state, template_id, 0.6);
            for i in 0..4 {
                let hip = planner.model().hips_body_m[i];
                plan.p_hip_des_world_m[i] =
                    [est.p_world_m[0] + hip.x as f32, est.p_world_m[1] + hip.y as f32, est.p_world_m[2] + 0.05];
            }
            c = Some(wbc.step(&state, Some(&plan), &cmd(UserCommand::MODE_BOUND)).0);
        }
        let c = c.expect("a command");
        let pair_nm = |legs: [Leg; 2]| -> f32 {
            legs.iter().flat_map(|l| &c.tau_ff[3 * l.index()..][..3]).map(|t| t.abs()).sum()
        };
        (pair_nm([Leg::RR, Leg::RL]), pair_nm([Leg::FR, Leg::FL]))
    };
    let (lip, lip_front) = rear_torque(UserCommand::TEMPLATE_LIP, 0.0);
    assert!(lip > 5.0, "LIP's rear legs push for the 5 cm: {lip} N m");
    let (slip_off, _) = rear_torque(UserCommand::TEMPLATE_SLIP, 0.0);
    assert!(slip_off < 0.1 * lip, "SLIP with its rear gain at 0: {slip_off} N m (LIP {lip})");
    let (slip_on, _) = rear_torque(UserCommand::TEMPLATE_SLIP, WbcConfig::defaults().compensation_rear_kp);
    assert!((slip_on - lip).abs() < 0.05 * lip, "SLIP at LIP's gain: {slip_on} N m against {lip}");
    assert!(lip_front < 0.1 * lip, "the front pair's gain is 0 in LIP: {lip_front} N m");
}

/// Stand, then bound with `template`, the command ramping to 1 m/s at 0.5 m/s², in
/// `engine`: it must not fall (the stack's one definition of a fall) and it must move.
fn bounds_at_1_mps(engine: Engine, template_id: i8) {
    let mut st = Stack::a1_in(engine);
    run(&mut st, &cmd(UserCommand::MODE_STAND), 2000);
    let x0 = st.sim.truth().p_world_m[0];
    let ramp = |k: usize| UserCommand { template_id, ..slip_ramp(1.0)(k) };
    run_with(&mut st, 4000, ramp, |_, t| {
        let fall = bound_stack::Fall::of(&t.truth);
        assert!(fall.is_none(), "{engine}, template {template_id}: {fall:?} at tick {}", t.state.tick);
    });
    let travelled = st.sim.truth().p_world_m[0] - x0;
    assert!(travelled > 1.0, "{engine}, template {template_id}: bounded forward only {travelled} m in 4 s");
}

#[test]
fn every_template_bounds_at_1_mps_in_bullet() {
    for t in [UserCommand::TEMPLATE_COM, UserCommand::TEMPLATE_LIP, UserCommand::TEMPLATE_SLIP] {
        bounds_at_1_mps(Engine::Bullet, t);
    }
}

#[test]
fn every_template_bounds_at_1_mps_in_mujoco() {
    for t in [UserCommand::TEMPLATE_COM, UserCommand::TEMPLATE_LIP, UserCommand::TEMPLATE_SLIP] {
        bounds_at_1_mps(Engine::Mujoco, t);
    }
}

/// While bounding at 1 m/s the estimated forward velocity stays near the truth.
#[test]
fn the_estimate_follows_the_truth_while_bounding() {
    let mut st = stack(Sim::a1_default(), Wbc::a1_default());
    run(&mut st, &cmd(UserCommand::MODE_STAND), 2000);
    let (mut sq, mut n) = (0.0, 0);
    run_with(&mut st, 6000, slip_ramp(1.0), |k, t| {
        if k >= 3000 {
            sq += (f64::from(t.estimate.v_world_mps[0]) - t.truth.v_world_mps[0]).powi(2);
            n += 1;
        }
    });
    let rmse = (sq / n as f64).sqrt();
    assert!(rmse < 0.15, "forward velocity RMSE {rmse} m/s");
}

/// CoM driving without the ramp-in (`com_force_ramp = false`, the authors' CoM state) maps the
/// planned force in full at the first stance tick; with it, and for the other templates
/// either way, the force starts at tanh(force_ramp / N_stance) of the plan.
#[test]
fn com_driving_can_skip_the_force_ramp_in() {
    let first_stance_tau = |template_id: i8, com_force_ramp: bool| {
        let cfg = WbcConfig { com_force_ramp, ..WbcConfig::defaults() };
        let mut st = stack(Sim::a1_default(), Wbc::new(cfg, Robot::a1()));
        run(&mut st, &cmd(UserCommand::MODE_STAND), stood_up_ticks());
        let Stack { sim, wbc, .. } = &mut st;
        let bound = UserCommand { mode: UserCommand::MODE_BOUND, template_id, ..Default::default() };
        // One tick with every leg in swing, so the next one is the first of a stance.
        let state = sim.state();
        let swing = LegPlan { utime: state.utime, tick: state.tick, template_id, ..Default::default() };
        let (c, _) = wbc.step(&state, Some(&swing), &bound);
        let state = sim.step(&c);
        let mut plan = all_stance_plan(&state, template_id, 0.0);
        for i in 0..4 {
            plan.f_world_n[i] = [0.0, 0.0, 30.0];
        }
        let (c, _) = wbc.step(&state, Some(&plan), &bound);
        Vector3::new(c.tau_ff[0], c.tau_ff[1], c.tau_ff[2]).cast::<f64>().norm()
    };
    let ramp = (WbcConfig::defaults().force_ramp / (1000.0 / 9.6_f64)).tanh();
    let com_full = first_stance_tau(UserCommand::TEMPLATE_COM, false);
    let com_ramped = first_stance_tau(UserCommand::TEMPLATE_COM, true);
    let slip = first_stance_tau(UserCommand::TEMPLATE_SLIP, false);
    assert!(com_full > 0.5, "a 30 N foot force takes torque: {com_full} N m");
    assert!((com_ramped / com_full - ramp).abs() < 0.01, "{com_ramped} / {com_full} against {ramp}");
    assert!((slip / com_full - ramp).abs() < 0.01, "SLIP keeps the ramp: {slip} / {com_full}");
}

/// Gravity is `[sim] gravity_mps2` for the estimator too (it had 9.81 built in): standing
/// under a lighter gravity, the estimate holds the true height; with 9.81 it does not.
#[test]
fn the_estimator_uses_the_configured_gravity() {
    let cfg = bound_config::Config::with_overrides("[sim]\ngravity_mps2 = 5.0\n", "light.toml").unwrap();
    let height_error = |wbc_cfg: WbcConfig| {
        let sim = Sim::new(bound_sim::SimConfig::from_config(&cfg).unwrap(), Robot::a1()).unwrap();
        let planner = Planner::new(bound_planner::PlannerConfig::from_config(&cfg).unwrap(), &Robot::a1());
        let mut st = Stack::new(sim, Wbc::new(wbc_cfg, Robot::a1()), planner, PlanSchedule::defaults());
        let mut worst = 0.0f64;
        run_with(
            &mut st,
            2000,
            |_| cmd(UserCommand::MODE_STAND),
            |k, t| {
                if k > 500 {
                    worst = worst.max((f64::from(t.estimate.p_world_m[2]) - t.truth.p_world_m[2]).abs());
                }
            },
        );
        worst
    };
    let configured = WbcConfig::from_config(&cfg).unwrap();
    assert_eq!(configured.gravity_mps2, 5.0);
    let right = height_error(configured.clone());
    let wrong = height_error(WbcConfig { gravity_mps2: 9.81, ..configured });
    assert!(right < 0.01, "height estimate off by {right} m under the configured gravity");
    assert!(wrong > 2.0 * right, "a built-in 9.81 is off by {wrong} m (configured: {right} m)");
}

/// The control tick is `[sim] dt_s` (wbc counted 1 kHz ticks): at a 2 ms tick, 0.4 s of
/// missed states are a stall and 0.6 s a new source.
#[test]
fn a_new_source_is_told_by_time_on_any_tick() {
    let cfg = bound_config::Config::with_overrides("[sim]\ndt_s = 0.002\n", "500hz.toml").unwrap();
    let mut wbc = Wbc::new(WbcConfig::from_config(&cfg).unwrap(), Robot::a1());
    let user = cmd(UserCommand::MODE_STAND);
    let mut s = Sim::a1_default().state();
    wbc.step(&s, None, &user);
    s.tick += 200;
    s.utime += 400_000;
    wbc.step(&s, None, &user);
    assert_eq!(wbc.stats.source_changes, 0, "0.4 s at 2 ms ticks is a stall");
    assert_eq!(wbc.stats.missed_states, 199);
    s.tick += 300;
    s.utime += 600_000;
    wbc.step(&s, None, &user);
    assert_eq!(wbc.stats.source_changes, 1, "0.6 s is a new source");
}

/// Contact from force is judged in each state source's own raw units ([wbc] contact_force_raw),
/// by the threshold alone (`model = "force"`) and in the fusion (the force's evidence for
/// contact is positive above the threshold: alone, without a plan or a height yet, it decides).
#[test]
fn contact_thresholds_are_per_state_source() {
    for model in ["force", "fused"] {
        contact_thresholds_in(model);
    }
}

fn contact_thresholds_in(model: &str) {
    let text = format!("[wbc]\ncontact_force_raw = {{ sim = 10.0, a1 = 400.0 }}\n[wbc.contact]\nmodel = \"{model}\"\n");
    let cfg = bound_config::Config::with_overrides(&text, "t.toml").unwrap();
    let contacts = |source: &str, raw: i16| {
        let mut wbc = Wbc::new(WbcConfig::from_config(&cfg).unwrap(), Robot::a1());
        let mut s = Sim::a1_default().state();
        s.source = source.into();
        s.foot_force = [raw; 4];
        let p = wbc.step(&s, None, &cmd(UserCommand::MODE_STAND)).1.contact;
        // The fusion's probabilities, on the threshold's side of one half.
        p.map(|x| if x >= 0.5 { 1.0 } else { 0.0 })
    };
    assert_eq!(contacts("sim", 30), [1.0; 4], "30 N is a stance in the sim");
    assert_eq!(contacts("a1", 30), [0.0; 4], "30 raw is no contact on the robot's scale");
    assert_eq!(contacts("a1", 450), [1.0; 4]);
    assert_eq!(contacts("elsewhere", 30), [1.0; 4], "a source without its own threshold uses the sim's");
}

/// The operator's bad commands never reach the motors: standing, then USER_COMMANDs with
/// vx = NaN, mode 99 and vx = 1e9 (each of which dropped the trunk to 0.06-0.12 m before),
/// then a stand command: the robot stays standing on finite commands throughout, and both
/// wbc and the planner count what they rejected.
#[test]
fn bad_operator_commands_never_reach_the_motors() {
    let mut st = Stack::a1_in(Engine::Bullet);
    let stand = cmd(UserCommand::MODE_STAND);
    run(&mut st, &stand, 2000);
    let bad = [
        UserCommand { mode: UserCommand::MODE_BOUND, vx_mps: f32::NAN, ..stand.clone() },
        UserCommand { mode: 99, ..stand.clone() },
        UserCommand { mode: UserCommand::MODE_BOUND, vx_mps: 1e9, ..stand.clone() },
    ];
    let mut lowest = f64::INFINITY;
    for b in &bad {
        run_with(
            &mut st,
            1000,
            |_| b.clone(),
            |_, t| {
                let c = &t.command;
                assert!(c
                    .q_des
                    .iter()
                    .chain(&c.dq_des)
                    .chain(&c.kp)
                    .chain(&c.kd)
                    .chain(&c.tau_ff)
                    .all(|x| x.is_finite()));
                lowest = lowest.min(t.truth.p_world_m[2]);
            },
        );
    }
    run(&mut st, &stand, 1000);
    let z = st.sim.truth().p_world_m[2];
    assert!(lowest > 0.3 && z > 0.3, "the trunk stayed up: lowest {lowest:.3} m, at the end {z:.3} m");
    assert_eq!(st.wbc.mode(), &Mode::Standing);
    assert_eq!(st.wbc.stats.rejected_commands, 3000);
    assert_eq!(st.planner.stats.rejected_commands, 1500, "the planner sees every second tick");
}

/// Bounding at 1 m/s, then no plan at all (a planner killed): wbc holds the stand pose
/// while the plans are merely stale, stands once they have been for `planner_lost_ms`,
/// keeps the robot up, and bounds again only after the operator asks anew.
#[test]
fn a_lost_planner_makes_it_stand_until_the_operator_asks_again() {
    let mut st = stack(Sim::a1_default(), Wbc::a1_default());
    run_with(
        &mut st,
        4000,
        |k| if k < 2000 { cmd(UserCommand::MODE_STAND) } else { slip_ramp(1.0)(k - 2000) },
        |_, _| {},
    );
    assert!(matches!(st.wbc.mode(), Mode::Bounding { .. }));
    let bound = slip_ramp(1.0)(4000);
    let lost_ms = st.wbc.config().planner_lost_ms;
    let mut state = st.sim.state();
    let mut stood_at = None;
    for k in 0..1500 {
        let (c, _) = st.wbc.step(&state, None, &bound);
        state = st.sim.step(&c);
        if stood_at.is_none() && st.wbc.mode() == &Mode::Standing {
            stood_at = Some(k);
        }
    }
    let stood_at = stood_at.expect("it stands");
    assert!((stood_at as f64 - lost_ms).abs() <= 2.0, "stood after {stood_at} ms without plans ({lost_ms} ms)");
    assert_eq!(st.wbc.stats.planner_losses, 1);
    assert!(st.sim.truth().p_world_m[2] > 0.25, "still up: {:?}", st.sim.truth().p_world_m);
    assert!(bound_stack::Fall::of(&st.sim.truth()).is_none());
    // The planner is back and the operator still sends bound: it stays standing.
    st.resync();
    run(&mut st, &bound, 500);
    assert_eq!(st.wbc.mode(), &Mode::Standing, "the old bound request does not restart bounding");
    // Asked anew (stand, then bound), it bounds.
    run(&mut st, &cmd(UserCommand::MODE_STAND), 100);
    run(&mut st, &bound, 100);
    assert!(matches!(st.wbc.mode(), Mode::Bounding { .. }), "{:?}", st.wbc.mode());
}

/// The state source goes silent: wbc damps, and after the source is back it stands up
/// but bounds only when asked anew.
#[test]
fn a_lost_source_means_damping_and_a_new_request_to_bound() {
    let mut st = stack(Sim::a1_default(), Wbc::a1_default());
    run_with(
        &mut st,
        3000,
        |k| if k < 2000 { cmd(UserCommand::MODE_STAND) } else { slip_ramp(1.0)(k - 2000) },
        |_, _| {},
    );
    assert!(matches!(st.wbc.mode(), Mode::Bounding { .. }));
    st.wbc.source_lost();
    assert_eq!(st.wbc.mode(), &Mode::Damping);
    assert_eq!(st.wbc.stats.source_losses, 1);
    let bound = slip_ramp(1.0)(3000);
    // Damped mid-bound, it lands anyhow: the get-up waits for rest and may fold first.
    run(&mut st, &bound, 5000);
    assert_eq!(st.wbc.mode(), &Mode::Standing, "stood up, not bounding: {:?}", st.wbc.mode());
    run(&mut st, &cmd(UserCommand::MODE_STAND), 50);
    run(&mut st, &bound, 50);
    assert!(matches!(st.wbc.mode(), Mode::Bounding { .. }));
}
