//! `bound log`: record, play and inspect LCM log files (the format of
//! `lcm-logger` and `lcm-logplayer`, so their files work both ways).

use crate::schema::{Catalog, Decoded};
use crate::stop_flag;
use anyhow::{bail, Context, Result};
use bound_bus::log::{LogReader, LogWriter};
use bound_bus::Lcm;
use clap::Subcommand;
use indicatif::{ProgressBar, ProgressStyle};
use regex::Regex;
use serde_json::json;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Messages queued between the receive thread and the log writer.
const RECORD_QUEUE: usize = 100_000;

#[derive(Subcommand, Debug)]
pub enum LogCommand {
    /// Record the bus to FILE until Ctrl-C (or --seconds); the file goes to disk every 100 ms.
    Record {
        file: PathBuf,
        /// Only channels matching this regex.
        #[arg(long, default_value = ".*")]
        channels: String,
        /// Stop after this many seconds.
        #[arg(long, value_parser = crate::arg_checks::positive, allow_negative_numbers = true)]
        seconds: Option<f64>,
    },
    /// Replay FILE onto the bus with its original timing.
    Play {
        file: PathBuf,
        /// Time scale: 2 plays twice as fast; 0 as fast as possible.
        #[arg(long, default_value_t = 1.0, value_parser = crate::arg_checks::non_negative, allow_negative_numbers = true)]
        speed: f64,
        /// Only channels matching this regex.
        #[arg(long, default_value = ".*")]
        channels: String,
    },
    /// Channels, counts, rates, duration, and how many messages decode.
    Info {
        file: PathBuf,
        /// One JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Also decode the types of these .lcm files.
        #[arg(long = "types", value_name = "FILE.lcm")]
        extra: Vec<PathBuf>,
    },
}

pub fn run(url: Option<&str>, cmd: LogCommand) -> Result<()> {
    match cmd {
        LogCommand::Record { file, channels, seconds } => record(url, &file, &channels, seconds),
        LogCommand::Play { file, speed, channels } => play(url, &file, speed, &channels),
        LogCommand::Info { file, json, extra } => info(&file, json, &extra),
    }
}

fn spinner(template: &str) -> ProgressBar {
    let pb = ProgressBar::new_spinner();
    pb.set_style(ProgressStyle::with_template(template).expect("valid template"));
    pb.enable_steady_tick(Duration::from_millis(200));
    pb
}

/// How often a recording goes to disk, so that a file being recorded can be read (and a
/// recorder that is killed loses at most this much): lcm-logger's default flush interval.
const FLUSH_INTERVAL: Duration = Duration::from_millis(100);

fn record(url: Option<&str>, file: &Path, channels: &str, seconds: Option<f64>) -> Result<()> {
    let lcm = Lcm::from_env(url)?;
    let rx = lcm.subscribe_raw(channels, RECORD_QUEUE)?;
    let mut log = LogWriter::create(file).with_context(|| format!("cannot create {}", file.display()))?;
    let stop = stop_flag()?;
    eprintln!("recording {} to {}", lcm.url(), file.display());
    let end = seconds.map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    let pb = spinner("{spinner} recording {msg} ({elapsed}), Ctrl-C to stop");
    let mut bytes = 0u64;
    let mut flushed = Instant::now();
    while !stop.load(Ordering::Relaxed) && end.is_none_or(|e| Instant::now() < e) {
        if let Ok(m) = rx.recv_timeout(Duration::from_millis(50)) {
            log.write(m.recv_utime, &m.channel, &m.data)?;
            bytes += m.data.len() as u64;
            pb.set_message(format!(
                "{} events, {:.1} MiB to {}",
                log.events(),
                bytes as f64 / 1048576.0,
                file.display()
            ));
        }
        if flushed.elapsed() >= FLUSH_INTERVAL {
            log.flush()?;
            flushed = Instant::now();
        }
    }
    for m in rx.try_iter() {
        log.write(m.recv_utime, &m.channel, &m.data)?;
    }
    log.flush()?;
    pb.finish_and_clear();
    let dropped: u64 = lcm.stats().channels.values().map(|c| c.dropped).sum();
    eprintln!(
        "recorded {} events to {}{}",
        log.events(),
        file.display(),
        if dropped > 0 { format!(" ({dropped} dropped: the writer fell behind)") } else { String::new() }
    );
    Ok(())
}

/// Counts the bytes read through it, for progress.
struct Counting<R> {
    inner: R,
    read: Arc<AtomicU64>,
}

impl<R: Read> Read for Counting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.read.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
}

/// A log being read, its size in bytes, and the bytes read so far (for the progress bar).
type OpenLog = (LogReader<Counting<std::io::BufReader<std::fs::File>>>, u64, Arc<AtomicU64>);

fn open_log(file: &Path) -> Result<OpenLog> {
    let f = std::fs::File::open(file).with_context(|| format!("cannot open {}", file.display()))?;
    let size = f.metadata()?.len();
    let read = Arc::new(AtomicU64::new(0));
    let reader = LogReader::new(Counting { inner: std::io::BufReader::new(f), read: Arc::clone(&read) });
    Ok((reader, size, read))
}

fn play(url: Option<&str>, file: &Path, speed: f64, channels: &str) -> Result<()> {
    if !(speed >= 0.0) {
        bail!("--speed must be 0 (as fast as possible) or positive, not {speed}");
    }
    let filter = Regex::new(&format!("^(?:{channels})$")).context("bad --channels pattern")?;
    let (mut reader, size, read) = open_log(file)?;
    let lcm = Lcm::from_env(url)?;
    let stop = stop_flag()?;
    let pb = ProgressBar::new(size);
    pb.set_style(ProgressStyle::with_template("playing {bar:40} {percent}% {msg}").expect("valid template"));
    let start = Instant::now();
    let mut first_utime = None;
    let mut sent = 0u64;
    while let Some(ev) = reader.next_event()? {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if !filter.is_match(&ev.channel) {
            continue;
        }
        let t0 = *first_utime.get_or_insert(ev.utime);
        if speed > 0.0 {
            let due = Duration::from_secs_f64(((ev.utime - t0).max(0) as f64 * 1e-6) / speed);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        lcm.publish_raw(&ev.channel, &ev.data)?;
        sent += 1;
        pb.set_position(read.load(Ordering::Relaxed));
        pb.set_message(format!("{sent} events"));
    }
    pb.finish_and_clear();
    eprintln!("played {sent} events from {}{}", file.display(), read_health(&reader));
    Ok(())
}

fn read_health<R: Read>(r: &LogReader<R>) -> String {
    let mut notes = Vec::new();
    if r.resyncs > 0 {
        notes.push(format!("{} corrupt stretch(es), {} bytes skipped", r.resyncs, r.skipped_bytes));
    }
    if r.truncated {
        notes.push("the file ends inside an event".into());
    }
    if notes.is_empty() {
        String::new()
    } else {
        format!(" ({})", notes.join("; "))
    }
}

#[derive(Default)]
struct ChannelSummary {
    type_name: Option<String>,
    count: u64,
    bytes: u64,
    decoded: u64,
    malformed: u64,
    unknown: u64,
    first: i64,
    last: i64,
}

fn info(file: &Path, as_json: bool, extra: &[PathBuf]) -> Result<()> {
    let catalog = Catalog::load(extra)?;
    let (mut reader, _, _) = open_log(file)?;
    let mut channels: BTreeMap<String, ChannelSummary> = BTreeMap::new();
    let (mut first, mut last, mut events) = (i64::MAX, i64::MIN, 0u64);
    while let Some(ev) = reader.next_event()? {
        events += 1;
        first = first.min(ev.utime);
        last = last.max(ev.utime);
        let c = channels.entry(ev.channel).or_default();
        if c.count == 0 {
            c.first = ev.utime;
        }
        c.count += 1;
        c.bytes += ev.data.len() as u64;
        c.last = ev.utime;
        match catalog.decode(&ev.data) {
            Decoded::Message { type_name, .. } => {
                c.decoded += 1;
                c.type_name = Some(type_name);
            }
            Decoded::Malformed { type_name, .. } => {
                c.malformed += 1;
                c.type_name = Some(type_name);
            }
            Decoded::Unknown => c.unknown += 1,
        }
    }
    let duration = if events > 0 { (last - first) as f64 * 1e-6 } else { 0.0 };
    let hz = |c: &ChannelSummary| {
        let span = (c.last - c.first) as f64 * 1e-6;
        if c.count > 1 && span > 0.0 {
            (c.count - 1) as f64 / span
        } else {
            0.0
        }
    };
    if as_json {
        let list: Vec<_> = channels.iter().map(|(name, c)| json!({
            "channel": name, "type": c.type_name, "count": c.count, "bytes": c.bytes,
            "hz": (hz(c) * 100.0).round() / 100.0, "decoded": c.decoded, "malformed": c.malformed, "unknown": c.unknown,
        })).collect();
        println!(
            "{}",
            json!({
                "file": file.display().to_string(), "events": events, "duration_s": duration,
                "start_utime": if events > 0 { Some(first) } else { None },
                "corrupt_stretches": reader.resyncs, "skipped_bytes": reader.skipped_bytes, "truncated": reader.truncated,
                "channels": list,
            })
        );
        return Ok(());
    }
    println!("{}: {events} events over {duration:.3} s{}", file.display(), read_health(&reader));
    println!("{:<24} {:<28} {:>9} {:>10} {:>11} {:>9}", "channel", "type", "count", "Hz", "bytes", "decoded");
    for (name, c) in &channels {
        println!(
            "{name:<24} {:<28} {:>9} {:>10.1} {:>11} {:>9}",
            c.type_name.as_deref().unwrap_or("?"),
            c.count,
            hz(c),
            c.bytes,
            c.decoded
        );
    }
    Ok(())
}
