//! The controller's 1 kHz step allocates nothing on the heap once running: a counting
//! allocator (per thread, so the test harness's other threads do not count) around
//! `Wbc::step` while standing and while bounding on plans from the planner.

use bound_bus::alloc_count::{allocations, Counting};
use bound_planner::{PlanSchedule, Planner};
use bound_sim::Sim;
use bound_types::bound::UserCommand;
use bound_wbc::Wbc;

#[global_allocator]
static GLOBAL: Counting = Counting;

fn user(mode: i8, vx: f32) -> UserCommand {
    UserCommand { mode, template_id: UserCommand::TEMPLATE_SLIP, vx_mps: vx, ..Default::default() }
}

#[test]
fn the_wbc_step_allocates_nothing_standing_or_bounding() {
    let (mut sim, mut wbc, mut planner) = (Sim::a1_default(), Wbc::a1_default(), Planner::a1_default());
    let schedule = PlanSchedule::defaults();
    let mut state = sim.state();
    let mut plan = None;
    for (mode, vx, warmup) in [(UserCommand::MODE_STAND, 0.0, 2000), (UserCommand::MODE_BOUND, 1.0, 1500)] {
        let u = user(mode, vx);
        let mut counted = 0;
        // The stack's loop by hand, counting only inside wbc's step.
        for k in 0..warmup + 500 {
            let before = allocations();
            let (command, estimate) = wbc.step(&state, plan.as_ref(), &u);
            if k >= warmup {
                counted += allocations() - before;
            }
            if schedule.plans_at(estimate.tick) {
                plan = Some(planner.step(&estimate, &u));
            }
            state = sim.step(&command);
        }
        assert!(
            bound_stack::Fall::of(&sim.truth()).is_none(),
            "mode {mode}: the robot is up: {:?}",
            sim.truth().p_world_m
        );
        assert_eq!(counted, 0, "mode {mode}: {counted} heap allocations in 500 steps of wbc");
    }
    assert!(matches!(wbc.mode(), bound_wbc::Mode::Bounding { .. }), "{:?}", wbc.mode());
}

/// The wbc process's loop on the bus, in lockstep with the sim and the planner (in
/// threads of their own, on loopback in the test's namespace): once warm, a tick
/// (take the state, the plan and the operator's command, step, publish the command,
/// the estimate and the heartbeat) allocates nothing in wbc's thread.
#[test]
fn the_wbc_process_tick_allocates_nothing_once_warm() {
    use bound_bus::Lcm;
    use bound_types::channels;
    use bound_wbc::process::{Tick, WbcLoop};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Duration;
    bound_bus::isolation::require_private_netns();
    let url: bound_bus::LcmUrl = "udpm://239.255.76.67:17662?ttl=0".parse().unwrap();
    let stop = AtomicBool::new(false);
    let lcm = Lcm::new_polled(&url).unwrap();
    let timeout = Duration::from_secs(1);
    let mut l = WbcLoop::new(Wbc::a1_default(), PlanSchedule::defaults(), &lcm, true, timeout).unwrap();
    std::thread::scope(|scope| {
        let planner = scope.spawn(|| {
            let lcm = Lcm::new_polled(&url).unwrap();
            bound_planner::process::run(
                Planner::a1_default(),
                PlanSchedule::defaults(),
                &lcm,
                None,
                Some(timeout),
                &stop,
            )
        });
        // The planner listens once it has sent its first heartbeat.
        let listener = Lcm::new_polled(&url).unwrap();
        let status = listener.subscribe::<bound_types::bound::ProcessStatus>(channels::BOUND_STATUS, 64).unwrap();
        listener
            .recv_until(&status, Duration::from_secs(30), |s| s.msg.name == "planner")
            .expect("a planner heartbeat");
        // The operator's commands, stamped ahead (stand from 0, bound from 2 s, and one far
        // ahead so no process waits for a newer one).
        for (utime, mode, vx) in [
            (0, UserCommand::MODE_STAND, 0.0),
            (2_000_000, UserCommand::MODE_BOUND, 1.0),
            (1 << 50, UserCommand::MODE_BOUND, 1.0),
        ] {
            lcm.publish(channels::USER_COMMAND, &UserCommand { utime, ..user(mode, vx) }).unwrap();
        }
        // Multicast on loopback is queued at every listening socket as it is sent: the
        // planner and wbc have the commands before the sim's first state.
        let sim = scope.spawn(|| {
            let lcm = Lcm::new_polled(&url).unwrap();
            let options =
                bound_sim::process::RunOptions { clock: bound_sim::process::Clock::Lockstep, max_steps: Some(4500) };
            bound_sim::process::run(Sim::a1_default(), &lcm, &options, &stop)
        });
        let (mut counted, mut answered) = (0u64, 0u64);
        // Every state the sim waits on an answer for (its 4500 steps), so it never times out.
        while answered < 4500 {
            let before = allocations();
            let t = l.tick().unwrap();
            if answered >= 1000 {
                counted += allocations() - before;
            }
            if t == Tick::Answered {
                answered += 1;
            }
        }
        stop.store(true, Ordering::Relaxed);
        let sim_report = sim.join().unwrap().unwrap();
        planner.join().unwrap().unwrap();
        assert_eq!(sim_report.lockstep_timeouts, 0);
        assert!(matches!(l.wbc().mode(), bound_wbc::Mode::Bounding { .. }), "bounding by then: {:?}", l.wbc().mode());
        assert_eq!(counted, 0, "{counted} heap allocations in wbc's thread over 3500 ticks (standing, then bounding)");
    });
}
