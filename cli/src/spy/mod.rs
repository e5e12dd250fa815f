//! `bound spy`: what is on the bus, channel by channel.
//!
//! Types are recognised by fingerprint against bound's schema (plus any
//! `--types` files) and decoded field by field. A malformed message of a
//! known type is counted and never stops the spy.

mod gui;
mod tui;

use crate::schema::{Catalog, Decoded};
use anyhow::Result;
use bound_bus::{Lcm, RawMessage};
use clap::Args;
use serde_json::{json, Value};
use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Messages queued between the receive thread and the spy; a burst beyond
/// this drops the oldest (counted by the bus).
const QUEUE: usize = 100_000;
/// Window of the live rate and bandwidth figures, microseconds.
const RATE_WINDOW_US: i64 = 1_000_000;

#[derive(Args, Debug)]
pub struct SpyArgs {
    /// Listen once, print a summary, and exit (instead of the live view).
    #[arg(long)]
    once: bool,
    /// With --once: one JSON object per channel per line.
    #[arg(long)]
    json: bool,
    /// With --once: how long to listen.
    #[arg(long, default_value_t = 2.0, value_name = "N", value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
    seconds: f64,
    /// With --once: stop as soon as this many messages have been heard (all channels
    /// together), or after --seconds, whichever comes first.
    #[arg(long, value_name = "N", requires = "once")]
    count: Option<u64>,
    /// Start Debian's graphical lcm-spy with bound's types.
    #[arg(long)]
    gui: bool,
    /// With --gui: only build the types jar and print its path.
    #[arg(long, requires = "gui")]
    jar_only: bool,
    /// Only channels matching this regex.
    #[arg(long, default_value = ".*")]
    channels: String,
    /// Also decode the types of these .lcm files.
    #[arg(long = "types", value_name = "FILE.lcm")]
    extra: Vec<PathBuf>,
}

/// What the spy knows of one channel.
#[derive(Debug, Default)]
pub struct ChannelView {
    pub type_name: Option<String>,
    pub count: u64,
    pub bytes: u64,
    /// Known fingerprint, body did not decode.
    pub malformed: u64,
    /// Messages with no known fingerprint.
    pub unknown: u64,
    pub first_utime: i64,
    pub last_utime: i64,
    recent: VecDeque<(i64, usize)>,
    pub last: Option<Value>,
    pub last_error: Option<String>,
}

impl ChannelView {
    /// Mean rate between the first and last message heard.
    pub fn mean_hz(&self) -> f64 {
        let span = (self.last_utime - self.first_utime) as f64 * 1e-6;
        if self.count < 2 || span <= 0.0 {
            0.0
        } else {
            (self.count - 1) as f64 / span
        }
    }

    /// Rate and bandwidth (bytes/s) over the last second before `now_utime`.
    pub fn live_rates(&self, now_utime: i64) -> (f64, f64) {
        let from = now_utime - RATE_WINDOW_US;
        let (n, bytes) = self.recent.iter().filter(|(t, _)| *t >= from).fold((0, 0), |(n, b), (_, s)| (n + 1, b + s));
        let secs = RATE_WINDOW_US as f64 * 1e-6;
        (n as f64 / secs, bytes as f64 / secs)
    }
}

/// Every channel heard, decoded against a catalog of types.
pub struct SpyModel {
    catalog: Catalog,
    pub channels: BTreeMap<String, ChannelView>,
}

impl SpyModel {
    pub fn new(catalog: Catalog) -> Self {
        SpyModel { catalog, channels: BTreeMap::new() }
    }

    pub fn ingest(&mut self, m: RawMessage) {
        let view = self.channels.entry(m.channel).or_default();
        if view.count == 0 {
            view.first_utime = m.recv_utime;
        }
        view.count += 1;
        view.bytes += m.data.len() as u64;
        view.last_utime = m.recv_utime;
        view.recent.push_back((m.recv_utime, m.data.len()));
        while view.recent.front().is_some_and(|(t, _)| *t < m.recv_utime - RATE_WINDOW_US) {
            view.recent.pop_front();
        }
        match self.catalog.decode(&m.data) {
            Decoded::Message { type_name, value } => {
                view.type_name = Some(type_name);
                view.last = Some(value);
            }
            Decoded::Malformed { type_name, error } => {
                view.type_name = Some(type_name);
                view.malformed += 1;
                view.last_error = Some(error);
            }
            Decoded::Unknown => view.unknown += 1,
        }
    }

    /// The `--once --json` line of a channel.
    pub fn json_line(name: &str, v: &ChannelView) -> Value {
        json!({
            "channel": name,
            "type": v.type_name,
            "count": v.count,
            "hz": (v.mean_hz() * 100.0).round() / 100.0,
            "bytes": v.bytes,
            "malformed": v.malformed,
            "unknown": v.unknown,
            "last": v.last,
        })
    }
}

pub fn run(url: Option<&str>, args: SpyArgs) -> Result<()> {
    if args.gui {
        return gui::run(url, &args.extra, args.jar_only);
    }
    let model = SpyModel::new(Catalog::load(&args.extra)?);
    let lcm = Lcm::from_env(url)?;
    let rx = lcm.subscribe_raw(&args.channels, QUEUE)?;
    if args.once {
        eprintln!("listening on {} for {} s", lcm.url(), args.seconds);
        once(model, &rx, &args)
    } else {
        tui::run(model, &lcm, &rx)
    }
}

fn once(mut model: SpyModel, rx: &crossbeam_channel::Receiver<RawMessage>, args: &SpyArgs) -> Result<()> {
    let end = Instant::now() + Duration::from_secs_f64(args.seconds.max(0.0));
    let heard_all = |m: &SpyModel| args.count.is_some_and(|n| m.channels.values().map(|c| c.count).sum::<u64>() >= n);
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        if heard_all(&model) {
            break;
        }
        match rx.recv_timeout(left) {
            Ok(m) => model.ingest(m),
            Err(_) => break,
        }
    }
    for (name, view) in &model.channels {
        if args.json {
            println!("{}", SpyModel::json_line(name, view));
        } else {
            println!(
                "{name:<24} {:<28} {:>8} msgs {:>9.1} Hz {:>6} malformed",
                view.type_name.as_deref().unwrap_or("?"),
                view.count,
                view.mean_hz(),
                view.malformed
            );
        }
    }
    if model.channels.is_empty() && !args.json {
        eprintln!("nothing heard in {} s on this bus", args.seconds);
    }
    Ok(())
}
