//! The stack in process is a pure function of its inputs once the planner's
//! clock is handed in: the same scenario gives the same messages bit for bit,
//! in each engine.

use bound_planner::{FrozenClock, PlanSchedule, Planner, PlannerConfig};
use bound_sim::{Engine, Sim, SimConfig};
use bound_stack::{Scenario, Stack};
use bound_types::bound::UserCommand;
use bound_wbc::{Wbc, WbcConfig};
use lcm_codec::Message;

fn stack(engine: Engine, clock: Option<FrozenClock>) -> Stack {
    let cfg = engine.in_config(bound_config::Config::defaults(), "test").unwrap();
    let robot = bound_model::Robot::a1();
    let mut planner = Planner::new(PlannerConfig::from_config(&cfg).unwrap(), &robot);
    if let Some(c) = clock {
        planner = planner.with_clock(Box::new(c));
    }
    Stack::new(
        Sim::new(SimConfig::from_config(&cfg).unwrap(), robot.clone()).unwrap(),
        Wbc::new(WbcConfig::from_config(&cfg).unwrap(), robot),
        planner,
        PlanSchedule::from_config(&cfg).unwrap(),
    )
}

/// Every message of 3 s (1 s standing, then SLIP ramping to 1 m/s), encoded.
fn trace(mut st: Stack) -> Vec<Vec<u8>> {
    let sc = Scenario {
        template: UserCommand::TEMPLATE_SLIP,
        speed: 1.0,
        ramp: 0.5,
        stand_s: 1.0,
        dt: 0.001,
        flights: None,
        ..Default::default()
    };
    let mut out = Vec::new();
    for _ in 0..3000 {
        let t = st.step(&sc.user(st.state().tick));
        out.push(t.state.encode().unwrap());
        out.push(t.command.encode().unwrap());
        out.push(t.estimate.encode().unwrap());
        out.extend(t.plan.map(|p| p.encode().unwrap()));
    }
    out
}

#[test]
fn the_same_scenario_gives_the_same_messages_in_each_engine() {
    for engine in Engine::ALL {
        let (a, b) = (trace(stack(engine, Some(FrozenClock))), trace(stack(engine, Some(FrozenClock))));
        assert_eq!(a.len(), b.len());
        let first = a.iter().zip(&b).position(|(x, y)| x != y);
        assert_eq!(first, None, "{engine}: two runs differ at message {first:?}");
    }
}

#[test]
fn with_the_wall_clock_only_the_solve_times_differ() {
    use bound_types::bound::LegPlan;
    let plans = |st: Stack| -> Vec<LegPlan> { trace(st).iter().filter_map(|m| LegPlan::decode(m).ok()).collect() };
    let (a, b) = (plans(stack(Engine::Bullet, None)), plans(stack(Engine::Bullet, None)));
    assert!(a.len() > 1000);
    assert!(a.iter().zip(&b).any(|(x, y)| x.qp_solve_us != y.qp_solve_us), "the wall clock moves");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(LegPlan { qp_solve_us: 0.0, ..x.clone() }, LegPlan { qp_solve_us: 0.0, ..y.clone() });
    }
}
