//! `bound status`: each process's health, from the heartbeats on BOUND_STATUS.

use anyhow::{bail, Result};
use bound_bus::Lcm;
use bound_types::bound::ProcessStatus;
use bound_types::channels;
use clap::Args;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// A process whose last heartbeat is older than this is shown as silent, s.
const SILENT_S: f64 = 2.0;

#[derive(Args, Debug)]
pub struct StatusArgs {
    /// Listen this long before answering, s (heartbeats come twice a second).
    #[arg(long, default_value_t = 1.2, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    wait: f64,
    /// Keep listening and redraw every second until Ctrl-C.
    #[arg(long)]
    watch: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// The latest heartbeat of each process (by name and pid) and when it came.
#[derive(Default)]
struct Seen {
    last: BTreeMap<(String, i32), (ProcessStatus, Instant)>,
}

pub(crate) fn state_name(s: i8) -> &'static str {
    match s {
        ProcessStatus::STARTING => "starting",
        ProcessStatus::RUNNING => "running",
        ProcessStatus::DEGRADED => "DEGRADED",
        ProcessStatus::STOPPING => "stopping",
        ProcessStatus::FAILED => "FAILED",
        _ => "?",
    }
}

impl Seen {
    fn rows(&self) -> Vec<(&ProcessStatus, f64)> {
        self.last.values().map(|(s, at)| (s, at.elapsed().as_secs_f64())).collect()
    }

    fn table(&self) -> String {
        let mut out = format!(
            "{:<10} {:>7} {:<9} {:>8} {:>8} {:>6}  detail / counters\n",
            "process", "pid", "state", "loop Hz", "overruns", "age s"
        );
        for (s, age) in self.rows() {
            let state = if age > SILENT_S { "SILENT" } else { state_name(s.state) };
            let counters: Vec<String> = s
                .counter_names
                .iter()
                .zip(&s.counter_values)
                .filter(|(_, v)| **v != 0)
                .map(|(n, v)| format!("{n}={v}"))
                .collect();
            out += &format!(
                "{:<10} {:>7} {:<9} {:>8.1} {:>8} {:>6.1}  {}\n{:>54}{}\n",
                s.name,
                s.pid,
                state,
                s.loop_hz,
                s.overruns,
                age,
                s.detail,
                "",
                counters.join(" ")
            );
        }
        out
    }

    fn json(&self) -> serde_json::Value {
        let procs: Vec<serde_json::Value> = self
            .rows()
            .into_iter()
            .map(|(s, age)| {
                let counters: serde_json::Map<String, serde_json::Value> =
                    s.counter_names.iter().zip(&s.counter_values).map(|(n, v)| (n.clone(), (*v).into())).collect();
                serde_json::json!({
                    "name": s.name, "pid": s.pid,
                    "state": if age > SILENT_S { "silent" } else { state_name(s.state) },
                    "detail": s.detail, "loop_hz": s.loop_hz, "overruns": s.overruns,
                    "age_s": age, "counters": counters,
                })
            })
            .collect();
        serde_json::json!({ "processes": procs })
    }
}

pub fn run(url: Option<&str>, args: StatusArgs) -> Result<()> {
    let lcm = Lcm::from_env_polled(url)?;
    let rx = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 1024)?;
    let stop = if args.watch { Some(crate::stop_flag()?) } else { None };
    let mut seen = Seen::default();
    let listen = |seen: &mut Seen, for_s: f64| {
        let end = Instant::now() + Duration::from_secs_f64(for_s);
        while let Some(left) = end.checked_duration_since(Instant::now()) {
            if let Some(r) = lcm.recv_timeout(&rx, left) {
                seen.last.insert((r.msg.name.clone(), r.msg.pid), (r.msg, Instant::now()));
            }
        }
    };
    listen(&mut seen, args.wait);
    let print = |seen: &Seen| {
        if args.json {
            println!("{}", seen.json());
        } else {
            print!("{}", seen.table());
        }
    };
    if let Some(stop) = stop {
        while !stop.load(std::sync::atomic::Ordering::Relaxed) {
            print!("\x1b[2J\x1b[H");
            print(&seen);
            listen(&mut seen, 1.0);
        }
        return Ok(());
    }
    if seen.last.is_empty() {
        bail!(
            "no process heard on {} within {:.1} s on {}: start the stack with `bound launch sim`, or check --lcm-url / --isolated",
            channels::BOUND_STATUS,
            args.wait,
            lcm.url()
        );
    }
    print(&seen);
    Ok(())
}
