//! The controller's 1 kHz step allocates nothing on the heap once running: a counting
//! allocator (per thread, so the test harness's other threads do not count) around
//! `Wbc::step` while standing and while bounding on plans from the planner.

use bound_planner::{PlanSchedule, Planner};
use bound_sim::Sim;
use bound_types::bound::UserCommand;
use bound_wbc::Wbc;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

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
