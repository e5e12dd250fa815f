//! The planner process on a real bus (private namespace).

use bound_bus::isolation::require_private_netns;
use bound_bus::{Lcm, LcmUrl};
use bound_planner::Planner;
use bound_types::bound::{LegPlan, StateEstimate, UserCommand};
use bound_types::channels;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

fn standing_estimate(planner: &Planner, tick: i64) -> StateEstimate {
    // The trunk above the feet's centres in the stand pose.
    let h = -planner.model().feet_body_m[0].z;
    let mut e = StateEstimate { utime: tick * 1000, tick, quat: [1.0, 0.0, 0.0, 0.0], ..Default::default() };
    e.p_world_m = [0.0, 0.0, h as f32];
    for i in 0..4 {
        let f = planner.model().feet_body_m[i];
        e.p_foot_world_m[i] = [f.x as f32, f.y as f32, 0.0];
        e.contact[i] = 1.0;
    }
    e
}

#[test]
fn plans_every_second_estimate_with_the_latest_command() {
    require_private_netns();
    let url: LcmUrl = "udpm://239.255.76.67:17801?ttl=0".parse().unwrap();
    let bus = Lcm::new(&url).unwrap();
    let plans = bus.subscribe::<LegPlan>(channels::LEG_PLAN, 256).unwrap();
    let status = bus.subscribe::<bound_types::bound::ProcessStatus>(channels::BOUND_STATUS, 64).unwrap();
    let planner_bus = Lcm::new(&url).unwrap();
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let h = s.spawn(|| {
            bound_planner::process::run(
                Planner::a1_default(),
                bound_planner::PlanSchedule::defaults(),
                &planner_bus,
                Some(10),
                None,
                &stop,
            )
            .unwrap()
        });
        // The planner listens once it has sent its first heartbeat.
        bus.recv_until(&status, Duration::from_secs(30), |s| s.msg.name == "planner").expect("a planner heartbeat");
        let reference = Planner::a1_default();
        // The command comes before the estimates on one socket: the planner takes it first.
        bus.publish(channels::USER_COMMAND, &UserCommand { mode: UserCommand::MODE_STAND, ..Default::default() })
            .unwrap();
        for tick in 0..20 {
            bus.publish(channels::STATE_ESTIMATE, &standing_estimate(&reference, tick)).unwrap();
            // Estimates 2 ms apart, as the 1 kHz estimator sends them over a slow link.
            std::thread::sleep(Duration::from_millis(2));
        }
        // One lost estimate must fail the test, not hang it: stop the planner after a deadline.
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        while !h.is_finished() && std::time::Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(10));
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let report = h.join().unwrap();
        assert_eq!((report.estimates, report.plans), (19, 10), "{report:?}");
    });
    let got: Vec<LegPlan> = plans.try_iter().map(|r| r.msg).collect();
    assert_eq!(got.len(), 10);
    assert!(
        got.iter().all(|p| p.tick % 2 == 0 && p.qp_status == LegPlan::QP_OK),
        "{:?}",
        got.iter().map(|p| (p.tick, p.qp_status)).collect::<Vec<_>>()
    );
}
