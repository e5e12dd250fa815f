//! `bound view [LOG]`: the robot in the browser, live from the bus or replayed
//! from a log.
//!
//! A local web server (127.0.0.1 by default; the page and everything it needs
//! are inside this binary, `page.html`, so no network is involved) serves the
//! page and, as JSON, the scenes of [`bound_stack::scene`]: live, the newest at
//! `[view] fps` from the bus; from a log, all of them at once for play, pause
//! and seek in the page. Each page reports what it drew (`/api/drawn`), which
//! `/api/stats` and the view's heartbeat on BOUND_STATUS show: the operator
//! (and the browser test) can see that someone is watching and what they see.

use anyhow::{Context, Result};
use bound_bus::Lcm;
use bound_stack::scene::{scenes_from_log, SceneBuilder};
use bound_types::bound::ProcessStatus;
use bound_types::{channels, HeartbeatClock};
use serde::Serialize;
use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const PAGE: &str = include_str!("page.html");
/// Where the view is served unless `--addr` says otherwise.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8077";
/// Live scenes kept for pages that poll late.
const KEPT_SCENES: usize = 256;
/// Request threads: a few pages and the operator's curl at once.
const WORKERS: usize = 4;
/// A page unheard for this long is no longer counted as watching, s.
const PAGE_GONE_S: f64 = 3.0;

#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {
    /// Replay this log (play, pause and seek in the page) instead of the live bus.
    log: Option<PathBuf>,
    /// Where to serve the page: 127.0.0.1 keeps it on this machine (port 0 picks a free one).
    #[arg(long, default_value = DEFAULT_ADDR, value_name = "ADDR:PORT")]
    addr: String,
    /// Settings over config/bound.toml ([view]).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Use this URDF instead of the bundled model/a1.urdf.
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
}

/// `[view]` of config/bound.toml.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ViewConfig {
    fps: f64,
    log_scene_period_s: f64,
}

/// What a page said it drew.
#[derive(Debug, Clone, Serialize)]
struct PageReport {
    page: String,
    frames: u64,
    seq: u64,
    t_s: f64,
    /// Pixels of the side view not white, at its last report.
    painted: u64,
    #[serde(skip)]
    heard: Option<Instant>,
}

#[derive(Default)]
struct State {
    /// Live: the newest scenes, numbered from 1, as JSON.
    live: VecDeque<(u64, String)>,
    seq: u64,
    /// Live: each process's last heartbeat, as a line.
    processes: BTreeMap<String, String>,
    pages: BTreeMap<String, PageReport>,
}

struct Server {
    http: tiny_http::Server,
    state: Mutex<State>,
    info: String,
    /// From a log: all its scenes, as JSON.
    log_json: Option<String>,
}

pub fn run(url: Option<&str>, args: ViewArgs) -> Result<()> {
    let cfg = bound_config::Config::load(args.config.as_deref())?;
    let vc: ViewConfig = cfg.section("view")?;
    anyhow::ensure!(vc.fps > 0.0 && vc.fps <= 120.0, "[view] fps must be in (0, 120], not {}", vc.fps);
    let robot = crate::load_robot(args.urdf.as_deref())?;
    let http = tiny_http::Server::http(&args.addr).map_err(|e| {
        anyhow::anyhow!("cannot serve the view on {}: {e} (another `bound view`? try --addr 127.0.0.1:0)", args.addr)
    })?;
    let addr = http.server_addr().to_ip().context("the view server has no IP address")?;
    let stop = crate::stop_flag()?;
    let (info, log_json, lcm) = match &args.log {
        Some(log) => {
            let got = scenes_from_log(log, robot.clone(), vc.log_scene_period_s)
                .with_context(|| format!("cannot read {}", log.display()))?;
            anyhow::ensure!(!got.scenes.is_empty(), "{} has no A1_STATE or STATE_ESTIMATE to draw", log.display());
            eprintln!(
                "view: {} scenes from {} ({:.1} s; {} undecodable messages dropped)",
                got.scenes.len(),
                log.display(),
                got.scenes.last().map_or(0.0, |s| s.t_s) - got.scenes[0].t_s,
                got.undecodable
            );
            let info = serde_json::json!({"mode": "log", "source": log.display().to_string(), "fps": vc.fps});
            (info, Some(serde_json::to_string(&serde_json::json!({"scenes": got.scenes}))?), None)
        }
        None => {
            let lcm = Lcm::from_env(url)?;
            let info = serde_json::json!({"mode": "live", "source": lcm.url().to_string(), "fps": vc.fps});
            (info, None, Some(lcm))
        }
    };
    // The first line out is the address, for people and for scripts (port 0).
    println!("view: http://{addr}/");
    let server = Arc::new(Server { http, state: Mutex::default(), info: info.to_string(), log_json });
    let workers: Vec<_> = (0..WORKERS)
        .map(|_| {
            let (server, stop) = (Arc::clone(&server), Arc::clone(&stop));
            std::thread::spawn(move || serve(&server, &stop))
        })
        .collect();
    let result = match &lcm {
        Some(lcm) => watch_bus(lcm, &server, SceneBuilder::new(robot), &vc, &addr.to_string(), &stop),
        None => {
            while !stop.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(100));
            }
            Ok(())
        }
    };
    stop.store(true, Ordering::Relaxed);
    server.http.unblock();
    for w in workers {
        let _ = w.join();
    }
    result
}

/// Live: scenes from the bus at `[view] fps`, and the view's own heartbeat.
fn watch_bus(
    lcm: &Lcm,
    server: &Server,
    mut builder: SceneBuilder,
    vc: &ViewConfig,
    addr: &str,
    stop: &AtomicBool,
) -> Result<()> {
    let drawn =
        [channels::A1_STATE, channels::SIM_TRUTH, channels::STATE_ESTIMATE, channels::LEG_PLAN, channels::USER_COMMAND];
    let rx = lcm.subscribe_raw(&drawn.map(regex::escape).join("|"), 65_536)?;
    let statuses = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 1024)?;
    let period = Duration::from_secs_f64(1.0 / vc.fps);
    let mut next = Instant::now();
    let (mut undecodable, mut made) = (0u64, 0u64);
    let mut heartbeat = HeartbeatClock::due_now();
    while !stop.load(Ordering::Relaxed) {
        // Messages until the next scene is due, and not one past it: behind a backlog (a
        // busy machine, 1 kHz channels), waiting for a quiet moment would draw no scene.
        if let Some(left) = next.checked_duration_since(Instant::now()).filter(|d| !d.is_zero()) {
            if let Some(m) = lcm.recv_timeout(&rx, left) {
                undecodable += u64::from(!builder.take(&m.channel, &m.data));
            }
            continue;
        }
        next += period;
        if next < Instant::now() {
            next = Instant::now() + period;
        }
        let mut st = server.state.lock().expect("view state");
        for s in statuses.try_iter().filter(|s| s.msg.name != "view") {
            let line = format!("{:<8} {:<9} {}", s.msg.name, crate::status_cmd::state_name(s.msg.state), s.msg.detail);
            st.processes.insert(s.msg.name, line);
        }
        if let Some(scene) = builder.scene() {
            made += 1;
            st.seq += 1;
            let seq = st.seq;
            st.live.push_back((seq, serde_json::to_string(&scene)?));
            if st.live.len() > KEPT_SCENES {
                st.live.pop_front();
            }
        }
        let watching =
            st.pages.values().filter(|p| p.heard.is_some_and(|h| h.elapsed().as_secs_f64() < PAGE_GONE_S)).count();
        let frames: u64 = st.pages.values().map(|p| p.frames).sum();
        drop(st);
        if let Some(hz) = heartbeat.due(made) {
            let counters = [
                ("scenes", made as i64),
                ("pages", watching as i64),
                ("frames_drawn", frames as i64),
                ("undecodable", undecodable as i64),
            ];
            let detail = format!("http://{addr}/ ({watching} watching)");
            lcm.publish(
                channels::BOUND_STATUS,
                &ProcessStatus::heartbeat("view", ProcessStatus::RUNNING, detail, hz, 0, &counters),
            )?;
        }
    }
    Ok(())
}

fn serve(server: &Server, stop: &AtomicBool) {
    while !stop.load(Ordering::Relaxed) {
        match server.http.recv_timeout(Duration::from_millis(200)) {
            Ok(Some(req)) => {
                let response = respond(server, req.url());
                let _ = req.respond(response);
            }
            Ok(None) => {}
            Err(_) => return,
        }
    }
}

type Response = tiny_http::Response<std::io::Cursor<Vec<u8>>>;

fn with_type(body: String, content_type: &str) -> Response {
    let header = tiny_http::Header::from_bytes("Content-Type", content_type).expect("a valid header");
    tiny_http::Response::from_string(body).with_header(header)
}

fn json(body: String) -> Response {
    with_type(body, "application/json")
}

fn respond(server: &Server, url: &str) -> Response {
    let (path, query) = url.split_once('?').unwrap_or((url, ""));
    let param = |name: &str| query.split('&').find_map(|kv| kv.strip_prefix(name)?.strip_prefix('='));
    match path {
        "/" | "/index.html" => with_type(PAGE.to_string(), "text/html; charset=utf-8"),
        "/api/info" => json(server.info.clone()),
        "/api/log" => match &server.log_json {
            Some(j) => json(j.clone()),
            None => not_found("live view: no log (start `bound view LOG` to replay one)"),
        },
        "/api/scenes" => {
            let after: u64 = param("after").and_then(|a| a.parse().ok()).unwrap_or(0);
            let st = server.state.lock().expect("view state");
            let scenes: Vec<String> =
                st.live.iter().filter(|(seq, _)| *seq > after).map(|(seq, s)| format!("[{seq},{s}]")).collect();
            let processes = serde_json::to_string(&st.processes.values().collect::<Vec<_>>()).unwrap_or_default();
            json(format!("{{\"seq\":{},\"scenes\":[{}],\"processes\":{processes}}}", st.seq, scenes.join(",")))
        }
        "/api/drawn" => {
            let number = |n: &str| param(n).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
            let Some(page) = param("page").filter(|p| p.len() <= 32) else {
                return not_found("/api/drawn needs page=ID");
            };
            let report = PageReport {
                page: page.to_string(),
                frames: number("frames") as u64,
                seq: number("seq") as u64,
                t_s: number("t"),
                painted: number("painted") as u64,
                heard: Some(Instant::now()),
            };
            server.state.lock().expect("view state").pages.insert(page.to_string(), report);
            tiny_http::Response::from_string(String::new()).with_status_code(204)
        }
        "/api/stats" => {
            let st = server.state.lock().expect("view state");
            let pages: Vec<&PageReport> = st.pages.values().collect();
            json(serde_json::json!({"scenes": st.seq, "pages": pages}).to_string())
        }
        _ => not_found("no such page: try / "),
    }
}

fn not_found(why: &str) -> Response {
    tiny_http::Response::from_string(why.to_string()).with_status_code(404)
}
