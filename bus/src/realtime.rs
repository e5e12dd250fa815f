//! Real-time scheduling for the stack's loops (`--realtime`).
//!
//! A 1 kHz loop on a general-purpose kernel loses its deadline whenever
//! the scheduler prefers another task or a page has to be faulted in. With
//! `--realtime` a process asks for what a real-time loop needs, each step
//! on its own, and says what it got:
//! - `SCHED_FIFO` at a priority (needs root, `CAP_SYS_NICE`, or an
//!   `rtprio` limit: `@realtime - rtprio 95` in `/etc/security/limits.conf`);
//! - `mlockall(MCL_CURRENT | MCL_FUTURE)`, so no page of it is swapped out
//!   or faulted in late (needs `CAP_IPC_LOCK` or a `memlock` limit above its
//!   size: `ulimit -l unlimited`);
//! - a CPU of its own, when one is configured (`sched_setaffinity`).
//!
//! A step that is refused is reported with the fix and the process goes on
//! without it: a stack that runs without real-time scheduling is better
//! than one that does not run.

/// What one process asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Realtime {
    /// SCHED_FIFO priority, 1 (lowest) to 99.
    pub priority: i32,
    /// The CPU to pin the process to, if any.
    pub cpu: Option<usize>,
}

/// What was granted, step by step: `Ok(what)` or `Err(why, with the fix)`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Granted {
    pub scheduler: Result<String, String>,
    pub memory: Result<String, String>,
    pub affinity: Option<Result<String, String>>,
}

impl Granted {
    /// One line per step, for the process's log.
    pub fn lines(&self) -> Vec<String> {
        let line = |r: &Result<String, String>| match r {
            Ok(s) => format!("ok: {s}"),
            Err(s) => format!("refused: {s}"),
        };
        let mut out = vec![line(&self.scheduler), line(&self.memory)];
        out.extend(self.affinity.as_ref().map(line));
        out
    }

    pub fn all_granted(&self) -> bool {
        self.scheduler.is_ok() && self.memory.is_ok() && self.affinity.as_ref().is_none_or(|a| a.is_ok())
    }
}

fn os_error() -> std::io::Error {
    std::io::Error::last_os_error()
}

impl Realtime {
    /// Applies the settings to the calling process (all its threads started later inherit them).
    pub fn enter(&self) -> Granted {
        Granted { scheduler: self.scheduler(), memory: lock_memory(), affinity: self.cpu.map(pin_to) }
    }

    fn scheduler(&self) -> Result<String, String> {
        if !(1..=99).contains(&self.priority) {
            return Err(format!("SCHED_FIFO priority {} is not 1..99; fix [realtime] in the config", self.priority));
        }
        let param = libc::sched_param { sched_priority: self.priority };
        // SAFETY: a valid sched_param for this process (pid 0).
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
            return Ok(format!("SCHED_FIFO priority {}", self.priority));
        }
        let e = os_error();
        Err(format!(
            "SCHED_FIFO priority {}: {e}; run as root, give the program CAP_SYS_NICE \
             (setcap cap_sys_nice+ep), or allow your user an rtprio (limits.conf: `@realtime - rtprio 95`)",
            self.priority
        ))
    }
}

fn lock_memory() -> Result<String, String> {
    // SAFETY: plain flags.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        return Ok("memory locked (mlockall)".into());
    }
    let e = os_error();
    Err(format!(
        "mlockall: {e}; raise the memlock limit (`ulimit -l unlimited`, limits.conf `memlock`) or give CAP_IPC_LOCK"
    ))
}

fn pin_to(cpu: usize) -> Result<String, String> {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cpu >= cpus {
        return Err(format!("CPU {cpu}: this machine has CPUs 0..{}; fix [realtime] cpu in the config", cpus - 1));
    }
    // SAFETY: a zeroed cpu_set_t is an empty set; CPU_SET writes inside it (cpu < CPU_SETSIZE).
    let ok = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    };
    if ok {
        Ok(format!("pinned to CPU {cpu}"))
    } else {
        Err(format!("pinning to CPU {cpu}: {}", os_error()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_are_refused_with_the_fix() {
        let g = Realtime { priority: 150, cpu: Some(4096) }.scheduler();
        assert!(g.unwrap_err().contains("not 1..99"));
        assert!(pin_to(4096).unwrap_err().contains("this machine has CPUs"));
    }
}
