//! The planner's only wall-clock reading: how long its force QP takes, for
//! `LEG_PLAN.qp_solve_us`. The caller hands the clock in, so a replayed or
//! tested run can freeze it and give the same plans bit for bit.

/// A clock reading microseconds from an arbitrary origin.
pub trait Stopwatch: Send {
    fn now_us(&self) -> f64;
}

/// The machine's monotonic clock (the processes' default).
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    origin: std::time::Instant,
}

impl Default for WallClock {
    fn default() -> Self {
        WallClock { origin: std::time::Instant::now() }
    }
}

impl Stopwatch for WallClock {
    fn now_us(&self) -> f64 {
        self.origin.elapsed().as_secs_f64() * 1e6
    }
}

/// A clock that never moves: every solve takes 0 µs (deterministic plans).
#[derive(Debug, Clone, Copy, Default)]
pub struct FrozenClock;

impl Stopwatch for FrozenClock {
    fn now_us(&self) -> f64 {
        0.0
    }
}
