//! The terminal of `bound teleop`: keys (and gamepad events) in, USER_COMMAND
//! out every `[teleop] send_period_ms`, and a screen of what was asked, what the
//! robot does and each process's health.

use super::gamepad::{self, JsEvent};
use super::{Action, Teleop};
use anyhow::{Context, Result};
use bound_bus::{Lcm, Received};
use bound_types::bound::{ProcessStatus, StateEstimate, UserCommand};
use bound_types::channels;
use crossbeam_channel::Receiver;
use crossterm::event::{self, Event, KeyCode, KeyEventKind};
use ratatui::layout::{Constraint, Layout};
use ratatui::widgets::{Block, Borders, Paragraph, Row, Table};
use ratatui::Frame;
use std::collections::BTreeMap;
use std::time::Instant;

/// A process unheard for this long is shown SILENT, s (as `bound status`).
const SILENT_S: f64 = 2.0;

/// What the screen shows besides the intent.
#[derive(Default)]
struct Telemetry {
    estimate: Option<StateEstimate>,
    processes: BTreeMap<String, (Instant, ProcessStatus)>,
}

impl Telemetry {
    fn take(&mut self, estimates: &Receiver<Received<StateEstimate>>, statuses: &Receiver<Received<ProcessStatus>>) {
        if let Some(e) = estimates.try_iter().last() {
            self.estimate = Some(e.msg);
        }
        for s in statuses.try_iter() {
            self.processes.insert(s.msg.name.clone(), (Instant::now(), s.msg));
        }
    }
}

/// The gamepad's events, and what became of it.
struct Pad {
    events: Receiver<std::io::Result<JsEvent>>,
    layout: gamepad::Layout,
    /// Why it stopped, once it has.
    ended: Option<String>,
}

impl Pad {
    /// Applies what the pad sent; true if the intent changed. A pad that goes away
    /// while the robot is asked to move makes it stand (the link is the operator's hand).
    fn take(&mut self, teleop: &mut Teleop) -> bool {
        let mut changed = false;
        for e in self.events.try_iter() {
            match e {
                Ok(e) => changed |= self.layout.apply(teleop, e) == Action::Changed,
                Err(why) => {
                    self.ended = Some(why.to_string());
                    if teleop.mode == UserCommand::MODE_BOUND {
                        teleop.key('s');
                        teleop.key('0');
                        changed = true;
                    }
                }
            }
        }
        changed
    }
}

pub fn run(lcm: &Lcm, mut teleop: Teleop, gamepad: Option<std::path::PathBuf>) -> Result<()> {
    let estimates = lcm.subscribe::<StateEstimate>(channels::STATE_ESTIMATE, 64)?;
    let statuses = lcm.subscribe::<ProcessStatus>(channels::BOUND_STATUS, 256)?;
    let mut telemetry = Telemetry::default();
    let mut pad = gamepad.map(|device| {
        let (tx, events) = crossbeam_channel::unbounded();
        gamepad::spawn_reader(device, tx);
        Pad { events, layout: teleop.config().gamepad.clone(), ended: None }
    });
    let period = teleop.config().send_period();
    // The screen is redrawn at least this often, for the telemetry and the gamepad.
    let redraw = period.min(std::time::Duration::from_millis(20));
    let mut terminal =
        ratatui::try_init().context("cannot open the terminal: bound teleop needs one (ssh -t, tmux)")?;
    let result = (|| -> Result<()> {
        let mut next_send = Instant::now();
        loop {
            let now = Instant::now();
            let pad_changed = pad.as_mut().is_some_and(|p| p.take(&mut teleop));
            if now >= next_send || pad_changed {
                lcm.publish(channels::USER_COMMAND, &teleop.command(bound_bus::now_utime()))?;
                next_send = now + period;
            }
            telemetry.take(&estimates, &statuses);
            terminal.draw(|f| draw(f, &teleop, &telemetry, lcm, pad.as_ref()))?;
            let wait = next_send.saturating_duration_since(Instant::now()).min(redraw);
            if !event::poll(wait)? {
                continue;
            }
            let Event::Key(k) = event::read()? else { continue };
            if k.kind != KeyEventKind::Press {
                continue;
            }
            let c = match k.code {
                KeyCode::Char(c) => c,
                KeyCode::Up => '↑',
                KeyCode::Down => '↓',
                KeyCode::Left => '←',
                KeyCode::Right => '→',
                KeyCode::Esc => 'q',
                _ => continue,
            };
            match teleop.key(c) {
                Action::Quit => return Ok(()),
                // Sent at once: a stop must not wait for the next period.
                Action::Changed => {
                    lcm.publish(channels::USER_COMMAND, &teleop.command(bound_bus::now_utime()))?;
                    next_send = Instant::now() + period;
                }
                Action::Ignored => {}
            }
        }
    })();
    ratatui::restore();
    if teleop.mode == UserCommand::MODE_BOUND {
        // Leaving while bounding: ask the robot to stand rather than leave it running.
        teleop.key('s');
        teleop.key('0');
        lcm.publish(channels::USER_COMMAND, &teleop.command(bound_bus::now_utime()))?;
        eprintln!("teleop: quit while bounding; sent stand");
    }
    result
}

fn draw(f: &mut Frame, t: &Teleop, telemetry: &Telemetry, lcm: &Lcm, pad: Option<&Pad>) {
    let [top, middle, help] =
        Layout::vertical([Constraint::Length(7), Constraint::Min(4), Constraint::Length(4)]).areas(f.area());
    let (vx, pitch) = telemetry.estimate.as_ref().map_or((f64::NAN, f64::NAN), |e| {
        let [w, x, y, z] = e.quat.map(f64::from);
        (f64::from(e.v_world_mps[0]), (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin())
    });
    let height = if t.body_height_m > 0.0 { "" } else { " (stand pose)" };
    let pad_line = match pad {
        None => "none (--gamepad /dev/input/js0)".to_string(),
        Some(Pad { ended: Some(why), .. }) => format!("LOST: {why}"),
        Some(_) => "connected".to_string(),
    };
    let lines = [
        format!(" asked: {}  template {}  speed {:.1} m/s", t.mode_name(), t.template_name(), t.vx_mps),
        format!("        yaw rate {:+.1} rad/s  standing height {:.2} m{height}", t.yaw_rate_radps, t.height_shown_m()),
        format!(" robot: speed {vx:.2} m/s (estimate)  pitch {pitch:.3} rad"),
        format!(" gamepad: {pad_line}   deadman {} ms", t.config().deadman_ms),
        format!(" bus: {}", lcm.url()),
    ];
    f.render_widget(
        Paragraph::new(lines.join("\n")).block(Block::default().borders(Borders::ALL).title(" bound teleop ")),
        top,
    );
    let rows = telemetry.processes.iter().map(|(name, (heard, s))| {
        let silent = heard.elapsed().as_secs_f64() > SILENT_S;
        let state = if silent { "SILENT".to_string() } else { crate::status_cmd::state_name(s.state).to_string() };
        Row::new(vec![name.clone(), state, format!("{:.0}", s.loop_hz), s.detail.clone()])
    });
    let widths = [Constraint::Length(12), Constraint::Length(10), Constraint::Length(8), Constraint::Min(20)];
    let table = Table::new(rows, widths)
        .header(Row::new(["process", "state", "Hz", "detail"]))
        .block(Block::default().borders(Borders::ALL).title(" processes (BOUND_STATUS) "));
    f.render_widget(table, middle);
    f.render_widget(
        Paragraph::new(
            " space/x damping (e-stop)  s stand  b bound  1 CoM 2 LIP 3 SLIP  t next template\n up/w faster  down/z slower  0 speed 0  left/a right/d turn  r/f stand higher/lower\n q quit",
        ),
        help,
    );
}
