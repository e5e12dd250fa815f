//! Lost messages between the processes (in process, seeded): the figure, SLIP at
//! 2 m/s with 5 % of every channel lost holds within 0.2 m/s, in each engine.

use bound_bus::faults::FaultSpec;
use bound_sim::Engine;
use bound_stack::{Loss, Metrics, Scenario, Stack};
use bound_types::bound::UserCommand;

/// SLIP ramping at 0.5 m/s² to 2 m/s for 10 s after 2 s standing, losing `p` of every hop:
/// the mean speed over the last 5 s, whether it fell, and what was lost.
fn slip_2_mps(engine: Engine, p: f64) -> (f64, bool, std::collections::BTreeMap<String, u64>) {
    let mut st = Stack::a1_in(engine).with_loss(Loss::every_channel(p, 1));
    let sc = Scenario {
        template: UserCommand::TEMPLATE_SLIP,
        speed: 2.0,
        ramp: 0.5,
        stand_s: 2.0,
        dt: 0.001,
        flights: None,
        ..Default::default()
    };
    let mut m = Metrics::from(7.0);
    for _ in 0..12_000 {
        let t = st.step(&sc.user(st.state().tick));
        if !m.observe(t.state.tick as f64 * sc.dt, &t.truth, &t.estimate) {
            break;
        }
    }
    (m.mean_speed_mps(), m.fell_at.is_some(), st.lost())
}

#[test]
fn slip_holds_2_mps_with_5_percent_of_every_message_lost_in_both_engines() {
    for engine in Engine::ALL {
        let (v, fell, lost) = slip_2_mps(engine, 0.05);
        assert!(!fell, "{engine}: fell with 5 % loss");
        assert!((v - 2.0).abs() <= 0.2, "{engine}: {v:.3} m/s with 5 % loss");
        // About 5 % of 12 000 states, and of the commands, estimates and plans that followed them.
        assert!((450..750).contains(&lost["A1_STATE"]), "{engine}: {lost:?}");
        assert!(lost["A1_COMMAND"] > 400 && lost["STATE_ESTIMATE"] > 400, "{engine}: {lost:?}");
        assert!(lost["LEG_PLAN"] > 200 && lost["USER_COMMAND"] > 450, "{engine}: {lost:?}");
    }
}

#[test]
fn the_same_seed_loses_the_same_messages() {
    let (a, b) = (slip_2_mps(Engine::Bullet, 0.1), slip_2_mps(Engine::Bullet, 0.1));
    assert_eq!(a.2, b.2);
    assert_eq!(a.0, b.0, "the same run");
}

#[test]
fn only_losses_happen_in_process() {
    let spec: FaultSpec = "drop=0.1;LEG_PLAN:dup=0.1".parse().unwrap();
    let e = Loss::new(spec).unwrap_err().to_string();
    assert!(e.contains("LEG_PLAN") && e.contains("--over-lcm"), "{e}");
    assert!(Loss::new("drop=0.1;SIM_TRUTH:delay_ms=3".parse().unwrap()).is_ok(), "the truth is no hop");
}
