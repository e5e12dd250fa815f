//! The live terminal view of `bound spy`: a channel table and the selected
//! channel's last message, field by field. Works over ssh and in tmux.

use super::{ChannelView, SpyModel};
use anyhow::{Context, Result};
use bound_bus::{Lcm, RawMessage};
use crossbeam_channel::Receiver;
use crossterm::event::{self, Event, KeyCode, KeyEventKind};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Borders, Paragraph, Row, Table, TableState};
use ratatui::Frame;
use serde_json::Value;
use std::time::Duration;

/// Screen refresh period.
const REFRESH: Duration = Duration::from_millis(100);

pub fn run(mut model: SpyModel, lcm: &Lcm, rx: &Receiver<RawMessage>) -> Result<()> {
    let mut terminal =
        ratatui::try_init().context("cannot open the terminal (use --once --json where there is none)")?;
    let mut table = TableState::default().with_selected(Some(0));
    let result = (|| -> Result<()> {
        loop {
            for m in rx.try_iter() {
                model.ingest(m);
            }
            let malformed = lcm.stats().malformed_datagrams;
            terminal.draw(|f| draw(f, &model, &mut table, lcm, malformed))?;
            if event::poll(REFRESH)? {
                if let Event::Key(k) = event::read()? {
                    if k.kind != KeyEventKind::Press {
                        continue;
                    }
                    let n = model.channels.len().max(1);
                    let i = table.selected().unwrap_or(0);
                    match k.code {
                        KeyCode::Char('q') | KeyCode::Esc => return Ok(()),
                        KeyCode::Down | KeyCode::Char('j') => table.select(Some((i + 1) % n)),
                        KeyCode::Up | KeyCode::Char('k') => table.select(Some((i + n - 1) % n)),
                        _ => {}
                    }
                }
            }
        }
    })();
    ratatui::restore();
    result
}

fn draw(f: &mut Frame, model: &SpyModel, table: &mut TableState, lcm: &Lcm, malformed_datagrams: u64) {
    let now = bound_bus::now_utime();
    let rows_needed = model.channels.len() as u16 + 3;
    let [top, bottom, status] = Layout::vertical([
        Constraint::Length(rows_needed.clamp(4, f.area().height / 2)),
        Constraint::Min(3),
        Constraint::Length(1),
    ])
    .areas(f.area());
    let rows = model.channels.iter().map(|(name, v)| {
        let (hz, bw) = v.live_rates(now);
        Row::new(vec![
            name.clone(),
            v.type_name.clone().unwrap_or_else(|| "?".into()),
            v.count.to_string(),
            format!("{hz:.1}"),
            format!("{:.1}", bw / 1024.0),
            (v.malformed + v.unknown).to_string(),
        ])
    });
    let widths = [
        Constraint::Percentage(25),
        Constraint::Percentage(30),
        Constraint::Length(10),
        Constraint::Length(9),
        Constraint::Length(9),
        Constraint::Length(10),
    ];
    let t = Table::new(rows, widths)
        .header(
            Row::new(["channel", "type", "msgs", "Hz", "KiB/s", "undecoded"])
                .style(Style::new().add_modifier(Modifier::BOLD)),
        )
        .row_highlight_style(Style::new().add_modifier(Modifier::REVERSED))
        .block(Block::default().borders(Borders::ALL).title(" bound spy "));
    f.render_stateful_widget(t, top, table);

    let selected = table.selected().and_then(|i| model.channels.iter().nth(i));
    let (title, lines) = match selected {
        Some((name, v)) => (format!(" {name} "), message_lines(v)),
        None => (" waiting for traffic ".to_string(), vec![]),
    };
    f.render_widget(Paragraph::new(lines).block(Block::default().borders(Borders::ALL).title(title)), bottom);
    f.render_widget(
        Paragraph::new(format!(
            " {}  |  malformed datagrams {malformed_datagrams}  |  up/down: select  q: quit",
            lcm.url()
        )),
        status,
    );
}

fn message_lines(v: &ChannelView) -> Vec<Line<'static>> {
    let mut lines = Vec::new();
    if let Some(e) = &v.last_error {
        lines.push(Line::from(format!("last decode error: {e}")));
    }
    match &v.last {
        Some(value) => flatten(value, "", &mut lines),
        None if v.unknown > 0 => {
            lines.push(Line::from("unknown type: no known fingerprint (add its .lcm with --types)"))
        }
        None => {}
    }
    lines
}

/// One line per field; lists of numbers stay on one line.
fn flatten(value: &Value, indent: &str, out: &mut Vec<Line<'static>>) {
    let Value::Object(map) = value else { return };
    for (k, v) in map {
        match v {
            Value::Object(_) => {
                out.push(Line::from(format!("{indent}{k}:")));
                flatten(v, &format!("{indent}  "), out);
            }
            Value::Array(items) if items.iter().any(|i| i.is_object()) => {
                for (i, item) in items.iter().enumerate() {
                    out.push(Line::from(format!("{indent}{k}[{i}]:")));
                    flatten(item, &format!("{indent}  "), out);
                }
            }
            other => out.push(Line::from(format!("{indent}{k}: {other}"))),
        }
    }
}
