//! `bound view` in a real headless browser (Debian's chromium): from a log, the page loads,
//! draws the robot (checked in its screenshot and in what the page reports it drew); live
//! under `bound launch sim`, it keeps up with the bus.

use bound_tests::live::{bus, heartbeats, start, user, Proc};
use bound_tests::wait::START;
use bound_tests::{bound, bound_on, exclusive, require_private_netns};
use bound_types::bound::{SimTruth, UserCommand};
use bound_types::channels;
use std::io::{BufRead, Read, Write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";
/// The flags a headless Chromium needs on a machine with no network and no display.
const HEADLESS: [&str; 9] = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
];
/// The page's colours (page.html): the truth's trunk and its near legs.
const TRUNK_RGB: [u8; 3] = [0x34, 0x49, 0x5e];
const NEAR_LEG_RGB: [u8; 3] = [0x1f, 0x3c, 0x96];

fn require_chromium() {
    assert!(Path::new(CHROMIUM).exists(), "{CHROMIUM} is missing: ./bound test installs Debian's chromium");
}

/// `bound view ARGS --addr 127.0.0.1:0`, and the address it serves on (its first line).
fn view(cmd: &mut Command) -> (Proc, String) {
    let mut child = cmd.args(["--addr", "127.0.0.1:0"]).stdout(Stdio::piped()).stdin(Stdio::null()).spawn().unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let url = line.trim().strip_prefix("view: ").unwrap_or_else(|| panic!("view said {line:?}")).to_string();
    (Proc(child), url.trim_end_matches('/').to_string())
}

/// GET `path` from the view, as JSON (HTTP/1.0 over loopback).
fn get_json(base: &str, path: &str) -> serde_json::Value {
    let host = base.strip_prefix("http://").unwrap();
    let mut s = std::net::TcpStream::connect(host).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(s, "GET {path} HTTP/1.0\r\nHost: {host}\r\n\r\n").unwrap();
    let mut reply = String::new();
    s.read_to_string(&mut reply).unwrap();
    let (head, body) = reply.split_once("\r\n\r\n").unwrap();
    assert!(head.starts_with("HTTP/1.") && head.contains(" 200 "), "{head}");
    serde_json::from_str(body).unwrap_or_else(|e| panic!("{path}: {e}: {body}"))
}

/// How a screenshot waits for the page to draw.
enum Wait {
    /// This much of the page's own (virtual) time: for a log, which loads once.
    Virtual(u32),
}

/// A screenshot of `url`, within 60 s or the test fails.
fn screenshot(url: &str, png: &Path, wait: Wait) {
    let profile = tempfile::tempdir().unwrap();
    let Wait::Virtual(ms) = wait;
    let waiting = format!("--virtual-time-budget={ms}");
    let out = bound_tests::output_within(
        Command::new(CHROMIUM)
            .args(HEADLESS)
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .args(["--window-size=1300,700", &waiting])
            .arg(format!("--screenshot={}", png.display()))
            .arg(url),
        Duration::from_secs(60),
    );
    assert!(png.exists(), "chromium wrote no screenshot: {}", String::from_utf8_lossy(&out.stderr));
}

/// A headless Chromium showing `url` until dropped, as a page in front of its user (not
/// slowed down as a tab in the background).
fn browse(url: &str) -> (Proc, tempfile::TempDir) {
    let profile = tempfile::tempdir().unwrap();
    let child = Command::new(CHROMIUM)
        .args(HEADLESS)
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg("--window-size=1300,700")
        .args(["--disable-background-timer-throttling", "--disable-renderer-backgrounding"])
        .arg(url)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    (Proc(child), profile)
}

/// Pixels of each colour in a PNG.
fn count_colours(png: &Path, colours: &[[u8; 3]]) -> Vec<usize> {
    let decoder = png::Decoder::new(std::fs::File::open(png).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let step = info.color_type.samples();
    let px = buf[..info.buffer_size()].chunks(step);
    let mut counts = vec![0; colours.len()];
    for p in px {
        for (c, n) in colours.iter().zip(&mut counts) {
            *n += usize::from(p[..3] == c[..]);
        }
    }
    counts
}

#[test]
fn a_log_replays_in_a_headless_browser() {
    require_private_netns();
    require_chromium();
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.lcm");
    let ran =
        bound().args(["run", "--speed", "1", "--stand", "1", "--duration", "2", "--log"]).arg(&log).output().unwrap();
    assert!(ran.status.success(), "{}", String::from_utf8_lossy(&ran.stderr));
    let (_view, url) = view(bound().arg("view").arg(&log));
    let info = get_json(&url, "/api/info");
    assert_eq!(info["mode"], "log");
    let scenes = get_json(&url, "/api/log")["scenes"].as_array().unwrap().len();
    // 3 s of run at one scene per 20 ms ([view] log_scene_period_s).
    assert!((140..=152).contains(&scenes), "{scenes} scenes");
    let png = dir.path().join("log.png");
    screenshot(&format!("{url}/?t=2.5"), &png, Wait::Virtual(3000));
    let [trunk, legs] = count_colours(&png, &[TRUNK_RGB, NEAR_LEG_RGB])[..] else { unreachable!() };
    let stats = get_json(&url, "/api/stats");
    let page = &stats["pages"][0];
    eprintln!("log: {scenes} scenes; screenshot: {trunk} trunk and {legs} leg pixels; the page says {page}");
    // The trunk box is 0.267 x 0.114 m at 500 px/m, side and top: thousands of pixels each.
    assert!(trunk > 8000, "the trunk is drawn: {trunk} px");
    assert!(legs > 500, "the legs are drawn: {legs} px");
    assert!(page["frames"].as_u64().unwrap() >= 1, "{stats}");
    assert!(page["painted"].as_u64().unwrap() > 5000, "the side view was drawn: {stats}");
    assert!((page["t_s"].as_f64().unwrap() - 2.5).abs() < 0.03, "opened at ?t=2.5: {stats}");
    // Opened without ?t it plays from the start at 1x: 2.5 s later it has drawn about 2 s
    // of the run (it reports every 10th frame).
    let browser = browse(&url);
    // The behaviour under test: the page plays for 2.5 s of wall time.
    std::thread::sleep(Duration::from_millis(2500));
    let stats = get_json(&url, "/api/stats");
    drop(browser);
    let seeker = page["page"].clone();
    let pages = stats["pages"].as_array().unwrap();
    let played = pages.iter().find(|p| p["page"] != seeker).map(|p| p["t_s"].as_f64().unwrap()).expect("a second page");
    let first_t = get_json(&url, "/api/log")["scenes"][0]["t_s"].as_f64().unwrap();
    eprintln!("playing: from {first_t:.2} s, the page reported drawing {played:.2} s: {stats}");
    assert!(played - first_t > 1.0 && played - first_t < 3.0, "it played: {stats}");
    if let Ok(keep) = std::env::var("BOUND_VIEW_SCREENSHOT") {
        std::fs::copy(&png, keep).unwrap();
    }
}

#[test]
fn the_live_view_keeps_up_with_the_bus() {
    require_private_netns();
    require_chromium();
    let _machine = exclusive();
    let url = "udpm://239.255.76.67:17678?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let lcm = bus(url);
    let truths = lcm.subscribe::<SimTruth>(channels::SIM_TRUTH, 65_536).unwrap();
    let statuses = lcm.subscribe::<bound_types::bound::ProcessStatus>(channels::BOUND_STATUS, 4096).unwrap();
    // The bundled launch starts the view on 127.0.0.1:8077 (this namespace's own loopback).
    let said = dir.path().join("launch.err");
    let launch_err = std::fs::File::create(&said).unwrap();
    let launch = start(bound_on(url).args(["launch", "sim", "--run-dir"]).arg(dir.path()).stderr(launch_err));
    let launch_pid = launch.0.id();
    let base = "http://127.0.0.1:8077";
    bound_tests::wait::port_answers("127.0.0.1:8077", bound_tests::wait::START);
    let browser = browse(&format!("{base}/"));
    let stand = || {
        let end = Instant::now() + Duration::from_secs(3);
        while Instant::now() < end {
            lcm.publish(channels::USER_COMMAND, &user(UserCommand::MODE_STAND, 0.0)).unwrap();
            // An operator's 20 Hz stream of commands (pacing, not a wait).
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    // The sim's time now, s (the newest SIM_TRUTH).
    let sim_now = || {
        lcm.pump();
        while truths.try_recv().is_ok() {}
        lcm.recv_timeout(&truths, START).expect("SIM_TRUTH").msg.utime as f64 * 1e-6
    };
    stand();
    let first = get_json(base, "/api/stats");
    let sim_t1 = sim_now();
    stand();
    let second = get_json(base, "/api/stats");
    let sim_t = sim_now();
    let view_status = heartbeats(&lcm, &statuses, 1.2).remove("view");
    let (p1, p2) = (&first["pages"][0], &second["pages"][0]);
    eprintln!(
        "live: first {first}\n  then {second}\n  sim at {sim_t:.2} s; view heartbeat {:?}",
        view_status.as_ref().map(|s| &s.detail)
    );
    let frames = |p: &serde_json::Value| p["frames"].as_u64().unwrap();
    let t = |p: &serde_json::Value| p["t_s"].as_f64().unwrap();
    // The page reports every 10th frame; at [view] fps 30, 3 s is about 90 frames.
    let fps = (frames(p2) - frames(p1)) as f64 / 3.0;
    eprintln!("live: the page drew {fps:.0} frames per second ([view] fps 30)");
    // How many frames software rendering manages beside the real-time sim is the machine's
    // figure (17-30 measured on an idle one); that it goes on drawing is the view's.
    assert!(frames(p2) > frames(p1), "the page kept drawing: {} then {}", frames(p1), frames(p2));
    // The robot's time moves in the page as in the sim (which a loaded machine slows).
    let (page_dt, sim_dt) = (t(p2) - t(p1), sim_t - sim_t1);
    assert!(
        (page_dt - sim_dt).abs() < 1.0,
        "the page drew {page_dt:.2} s of the robot's time, the sim ran {sim_dt:.2} s"
    );
    assert!((sim_t - t(p2)).abs() < 1.0, "close behind the sim: page {} s, sim {sim_t:.2} s", t(p2));
    assert!(p2["painted"].as_u64().unwrap() > 5000, "it drew the robot: {second}");
    let detail = view_status.expect("the view's heartbeat").detail;
    assert!(detail.contains("http://127.0.0.1:8077/ (1 watching)"), "{detail}");
    drop(browser);
    let png = dir.path().join("live.png");
    // A live page polls for ever, and virtual time can stall behind it (seen once in CI):
    // ?frames=N has it stop after N frames, a still.
    screenshot(&format!("{base}/?frames=15"), &png, Wait::Virtual(5000));
    let [trunk, _] = count_colours(&png, &[TRUNK_RGB, NEAR_LEG_RGB])[..] else { unreachable!() };
    eprintln!("live screenshot: {trunk} trunk pixels");
    assert!(trunk > 8000, "the live page drew the trunk: {trunk} px");
    drop(launch);
    let said = std::fs::read_to_string(&said).unwrap();
    // The suite runs isolated (BOUND_ISOLATED): the launch says how to reach the view and the bus.
    let pid = launch_pid;
    let reach = format!("sudo nsenter -t {pid} -n <browser> http://127.0.0.1:8077/");
    let drive = format!("launch: drive it with `sudo nsenter -t {pid} -n ./bound teleop`");
    for line in ["launch: watch it at http://127.0.0.1:8077/ (bound view)", reach.as_str(), drive.as_str()] {
        assert!(said.contains(line), "the launch says {line:?}:\n{said}");
    }
}
