//! Child processes of `bound run --over-lcm` and `bound launch`: each one's
//! output in a file of the run folder, and a stop that asks before it kills.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// How long a process gets to stop after SIGINT before it is killed.
const STOP_GRACE: Duration = Duration::from_secs(3);

/// A running child.
pub(crate) struct Child {
    pub name: String,
    pub child: std::process::Child,
    pub log: PathBuf,
}

impl Child {
    /// `Some(status)` once it has exited.
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.child.try_wait().ok().flatten()
    }
}

/// Starts `program` (this `bound` when `None`) with `args`, appending its
/// output to `dir/<name>.log`.
pub(crate) fn spawn(dir: &Path, name: &str, program: Option<&str>, args: &[String]) -> Result<Child> {
    let exe = match program {
        Some(p) => PathBuf::from(p),
        None => std::env::current_exe().context("cannot find this program to start the processes")?,
    };
    let log = dir.join(format!("{name}.log"));
    let out = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log)
        .with_context(|| format!("cannot create {}", log.display()))?;
    let child = std::process::Command::new(&exe)
        .args(args)
        .stdout(out.try_clone()?)
        .stderr(out)
        .stdin(Stdio::null())
        .spawn()
        .with_context(|| format!("cannot start {name} ({})", exe.display()))?;
    Ok(Child { name: name.to_string(), child, log })
}

/// Asks every child to stop (SIGINT, as Ctrl-C), waits, then kills what is left.
pub(crate) fn terminate(children: &mut [Child]) {
    for c in children.iter_mut() {
        if c.exited().is_none() {
            // SAFETY: kill(2) on a pid this process started and has not reaped yet.
            unsafe {
                libc::kill(c.child.id() as libc::pid_t, libc::SIGINT);
            }
        }
    }
    for c in children.iter_mut() {
        let end = Instant::now() + STOP_GRACE;
        while c.exited().is_none() && Instant::now() < end {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = c.child.kill();
        let _ = c.child.wait();
    }
}
