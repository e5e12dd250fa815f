//! Real-time tests on a shared machine: telling a late figure that the code caused from
//! one that the machine caused.
//!
//! A test that times something (a watchdog's 20 ms, a 1 kHz loop) runs as attempts. A
//! [`StallProbe`] thread sleeps 1 ms at a time beside each attempt and records how late it
//! wakes. An attempt whose timing figure misses its bound counts as a failure when the
//! probe saw the machine keep time; when the probe itself was held up for
//! [`STALL_MS`] or more, the figure says nothing about the code and the attempt is run
//! again, up to [`ATTEMPTS`] times. If every attempt stalled, the test fails and says so:
//! a machine that never keeps time cannot pass a real-time test, and neither can code
//! that loads it so (the probe then stalls every time too). A retry is printed
//! (`retried: WHAT because ...`) and appended to the file `$BOUND_RETRY_LOG` names, which
//! `./bound test` counts and prints at the end of the suite. A wrong result that is not
//! about timing is never retried: an attempt panics on it at once.
//!
//! Measured on this 2-core VM: idle, the probe wakes at most 3.2 ms late in 10 s; beside
//! the nine tests of `hardware.rs` (the stack at 1 kHz), at most 8.9 ms in 50 s. The CI
//! run in which wbc answered only 437 states a second was starved far beyond that.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A probe wake-up this late means the machine stalled, ms: above the 8.9 ms seen beside
/// the real-time stack, below the margins the tests time (the watchdog's 20 ms).
pub const STALL_MS: f64 = 12.0;
/// Attempts before a test whose every attempt stalled fails.
pub const ATTEMPTS: usize = 3;
/// The probe's sleep, ms.
const PROBE_PERIOD: Duration = Duration::from_millis(1);

/// What the probe saw over an attempt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StallReport {
    /// The latest wake-up, ms after it was due.
    pub worst_ms: f64,
    /// Wake-ups at least [`STALL_MS`] late.
    pub stalls: usize,
    /// Wake-ups in all.
    pub wakeups: usize,
}

impl StallReport {
    /// Whether the machine kept time: no wake-up [`STALL_MS`] late.
    pub fn kept_time(&self) -> bool {
        self.stalls == 0
    }
}

impl std::fmt::Display for StallReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} of {} probe wake-ups {STALL_MS} ms late or more, the latest {:.1} ms",
            self.stalls, self.wakeups, self.worst_ms
        )
    }
}

/// A thread timing its own 1 ms sleeps until [`StallProbe::finish`].
pub struct StallProbe {
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<StallReport>,
}

impl StallProbe {
    pub fn start() -> StallProbe {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut r = StallReport { worst_ms: 0.0, stalls: 0, wakeups: 0 };
            while !flag.load(Ordering::Relaxed) {
                let due = Instant::now() + PROBE_PERIOD;
                std::thread::sleep(PROBE_PERIOD);
                let late_ms = Instant::now().saturating_duration_since(due).as_secs_f64() * 1e3;
                r.worst_ms = r.worst_ms.max(late_ms);
                r.stalls += usize::from(late_ms >= STALL_MS);
                r.wakeups += 1;
            }
            r
        });
        StallProbe { stop, thread }
    }

    pub fn finish(self) -> StallReport {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().expect("the stall probe does not panic")
    }
}

/// Runs `attempt` as the module docs say: `Err(why)` is a timing figure out of bounds (a
/// wrong result that is not about timing should panic in `attempt`, at once). Returns the
/// first passing attempt's value.
pub fn timed<T>(what: &str, mut attempt: impl FnMut() -> Result<T, String>) -> T {
    let attempts = || {
        let probe = StallProbe::start();
        let result = attempt();
        (result, probe.finish())
    };
    judge(what, attempts, record_retry)
}

/// The file where `./bound test` collects the suite's retries (one line each), so that it
/// can count and print them at the end: none are silent.
pub const RETRY_LOG_ENV: &str = "BOUND_RETRY_LOG";

/// Appends a retry's line to [`RETRY_LOG_ENV`]'s file, when the suite names one.
fn record_retry(line: &str) {
    if let Some(path) = std::env::var_os(RETRY_LOG_ENV) {
        append_line(std::path::Path::new(&path), line);
    }
}

fn append_line(path: &std::path::Path, line: &str) {
    use std::io::Write;
    let file = std::fs::OpenOptions::new().create(true).append(true).open(path);
    if let Err(e) = file.and_then(|mut f| writeln!(f, "{line}")) {
        eprintln!("cannot record a retry in {}: {e}", path.display());
    }
}

/// [`timed`]'s rule over attempts that each bring their probe's report.
/// Each retry's line goes to `on_retry` (and stderr).
fn judge<T>(
    what: &str,
    mut attempt: impl FnMut() -> (Result<T, String>, StallReport),
    mut on_retry: impl FnMut(&str),
) -> T {
    let mut stalled = Vec::new();
    for n in 1..=ATTEMPTS {
        match attempt() {
            (Ok(v), _) => return v,
            (Err(why), report) if report.kept_time() => {
                panic!("{what}: {why} (the machine kept time: {report})")
            }
            (Err(why), report) => {
                let line = format!(
                    "retried: {what} (attempt {n} of {ATTEMPTS}) because the machine stalled: {report}; the figure was: {why}"
                );
                eprintln!("{line}");
                on_retry(&line);
                stalled.push(format!("{why} ({report})"));
            }
        }
    }
    panic!("{what}: the machine stalled in every one of {ATTEMPTS} attempts: {}", stalled.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;

    const CLEAN: StallReport = StallReport { worst_ms: 3.0, stalls: 0, wakeups: 100 };
    const STALLED: StallReport = StallReport { worst_ms: 40.0, stalls: 2, wakeups: 100 };

    fn panic_text(f: impl FnOnce()) -> String {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        *r.expect_err("it fails").downcast::<String>().unwrap()
    }

    #[test]
    fn a_late_figure_on_a_machine_that_kept_time_fails_at_once() {
        let mut runs = 0;
        let msg = panic_text(|| {
            judge(
                "watchdog",
                || {
                    runs += 1;
                    (Err::<(), _>("damping 45 ms after".to_string()), CLEAN)
                },
                |_| panic!("no retry"),
            )
        });
        assert!(msg.contains("damping 45 ms after") && msg.contains("kept time"), "{msg}");
        assert_eq!(runs, 1);
    }

    #[test]
    fn a_stalled_attempt_is_run_again_and_a_clean_pass_after_it_passes() {
        let mut runs = 0;
        let mut retries = Vec::new();
        let v = judge(
            "watchdog",
            || {
                runs += 1;
                if runs == 1 {
                    (Err("late".to_string()), STALLED)
                } else {
                    (Ok(runs), CLEAN)
                }
            },
            |l| retries.push(l.to_string()),
        );
        assert_eq!((v, runs), (2, 2));
        assert_eq!(retries.len(), 1, "{retries:?}");
        assert!(
            retries[0].starts_with("retried: watchdog (attempt 1 of 3) because the machine stalled"),
            "{retries:?}"
        );
    }

    #[test]
    fn every_attempt_stalling_fails_and_says_so() {
        let mut runs = 0;
        let msg = panic_text(|| {
            judge(
                "loop rate",
                || {
                    runs += 1;
                    (Err::<(), _>("437 Hz".to_string()), STALLED)
                },
                |_| {},
            )
        });
        assert_eq!(runs, ATTEMPTS);
        assert!(msg.contains("stalled in every one of 3 attempts") && msg.contains("437 Hz"), "{msg}");
        assert!(msg.contains("2 of 100 probe wake-ups") && msg.contains("40.0 ms"), "{msg}");
    }

    #[test]
    fn the_probe_counts_its_wakeups() {
        let probe = StallProbe::start();
        std::thread::sleep(Duration::from_millis(200));
        let r = probe.finish();
        // 200 ms of 1 ms sleeps: well over 50 wake-ups even on a busy machine.
        assert!(r.wakeups > 50, "{r:?}");
    }

    #[test]
    fn retries_are_appended_one_line_each() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("retries.log");
        append_line(&log, "retried: a because b");
        append_line(&log, "retried: c because d");
        assert_eq!(std::fs::read_to_string(&log).unwrap(), "retried: a because b\nretried: c because d\n");
    }

    #[test]
    fn a_passing_attempt_returns_its_value() {
        assert_eq!(timed("fine", || Ok::<_, String>(7)), 7);
    }
}
