//! `bound report`: plots and figures of a run from its LCM log.
//!
//! Speed against command, pitch, hip height against the planner's reference
//! (front and rear pairs), and the vertical ground force of each pair over
//! the last strides, as PNG files, and `gait.gif`, the robot seen from the side
//! over the last strides ([`crate::gait_gif`]), and `figures.json`: the experiment's figures
//! of the run ([`bound_stack::figures_json`]), summed up on stderr. Times are the messages' own (simulated)
//! time stamps, so a log recorded over LCM plots like one written in process.

use crate::legend;
use anyhow::{Context, Result};
pub use bound_stack::evaluation::read_series;
use bound_stack::evaluation::read_series_from;
use bound_stack::evaluation::Series;
use bound_stack::motion::MotionSource;
use clap::Args;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The font the plots use, from Debian's fonts-dejavu-core.
const FONT_FILE: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
const SIZE: (u32, u32) = (960, 480);
/// The GRF plot shows this much of the end of the run, s.
const GRF_WINDOW_S: f64 = 1.0;

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// An LCM log of a run (bound run --log, bound log record, lcm-logger).
    log: PathBuf,
    /// Where the PNG files and figures.json go.
    #[arg(long, default_value = ".")]
    out: PathBuf,
    /// The settings the run used over config/bound.toml (for the gait period and gravity
    /// its figures need; e.g. config/experiment/paper.toml for the experiment's logs).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Where the trunk's and the feet's motion come from: `truth` (SIM_TRUTH, a simulated
    /// run's) or `estimate` (wbc's STATE_ESTIMATE, with the ground forces the motors'
    /// torques hold: all a real robot's log has). Default: the truth where the log has it.
    #[arg(long, value_enum)]
    motion: Option<Motion>,
}

/// `--motion`'s values.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Motion {
    Truth,
    Estimate,
}

impl From<Motion> for MotionSource {
    fn from(m: Motion) -> MotionSource {
        match m {
            Motion::Truth => MotionSource::Truth,
            Motion::Estimate => MotionSource::Estimate,
        }
    }
}

pub(crate) fn register_font() -> Result<()> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        let bytes = std::fs::read(FONT_FILE)
            .map_err(|e| format!("cannot read {FONT_FILE} ({e}): install fonts-dejavu-core"))?;
        plotters::style::register_font("sans-serif", FontStyle::Normal, Box::leak(bytes.into_boxed_slice()))
            .map_err(|_| format!("{FONT_FILE} is not a usable font"))
    })
    .clone()
    .map_err(anyhow::Error::msg)
}

fn range(series: &[&[(f64, f64)]]) -> (f64, f64, f64, f64) {
    let pts = series.iter().flat_map(|s| s.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let pad = ((y1 - y0) * 0.05).max(1e-3);
    (x0, x1.max(x0 + 1e-3), y0 - pad, y1 + pad)
}

/// A named line of a plot: points drawn as dots where `dots`.
pub type Line<'a> = (&'a str, &'a [(f64, f64)], RGBColor, bool);

/// One PNG with several named lines.
fn plot(path: &Path, title: &str, y_label: &str, lines: &[Line]) -> Result<()> {
    panels(path, SIZE, &[(title, y_label, lines)])
}

/// One PNG of `size` with panels stacked top to bottom, each `(title, y label, lines)`,
/// against time.
pub fn panels(path: &Path, size: (u32, u32), panels: &[(&str, &str, &[Line])]) -> Result<()> {
    panels_against(path, size, "time (s)", panels)
}

/// [`panels`] against `x_label` instead of time.
pub fn panels_against(path: &Path, size: (u32, u32), x_label: &str, panels: &[(&str, &str, &[Line])]) -> Result<()> {
    register_font()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, (title, y_label, lines)) in areas.iter().zip(panels) {
        panel(area, title, x_label, y_label, lines)?;
    }
    root.present().with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Margin around a panel's chart, px.
const PANEL_MARGIN_PX: u32 = 12;
/// Height of the panel's x labels and of its caption, px.
const X_LABEL_PX: u32 = 40;
const CAPTION_PX: u32 = 30;
/// Width of the y labels, px.
const Y_LABEL_PX: u32 = 60;

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let all: Vec<&[(f64, f64)]> = lines.iter().map(|l| l.1).filter(|l| !l.is_empty()).collect();
    if all.is_empty() {
        return Ok(());
    }
    let (x0, x1, y0, y1) = range(&all);
    let (w, h) = area.dim_in_pixel();
    let plot_px = (
        w.saturating_sub(2 * PANEL_MARGIN_PX + Y_LABEL_PX),
        h.saturating_sub(2 * PANEL_MARGIN_PX + X_LABEL_PX + CAPTION_PX),
    );
    let labels: Vec<&str> = lines.iter().map(|l| l.0).collect();
    let shapes: Vec<(&[(f64, f64)], bool)> = lines.iter().map(|l| (l.1, l.3)).collect();
    let placement = legend::place(&shapes, &labels, (x0, x1, y0, y1), plot_px);
    let beside_px = match placement {
        legend::Placement::Beside { width_px } => width_px + PANEL_MARGIN_PX,
        legend::Placement::Inside(_) => 0,
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(PANEL_MARGIN_PX)
        .margin_right(PANEL_MARGIN_PX + beside_px)
        .x_label_area_size(X_LABEL_PX)
        .y_label_area_size(Y_LABEL_PX)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).label_style(("sans-serif", 14)).draw()?;
    for (name, data, color, dots) in lines {
        let style = ShapeStyle::from(color).stroke_width(2);
        if *dots {
            chart
                .draw_series(data.iter().map(|&p| Circle::new(p, 1, style.filled())))?
                .label(*name)
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, style.filled()));
        } else {
            chart
                .draw_series(LineSeries::new(data.iter().copied(), style))?
                .label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
    }
    let corner = match placement {
        legend::Placement::Inside(corner) => corner,
        legend::Placement::Beside { .. } => return legend_beside(area, lines, beside_px),
    };
    let position = match corner {
        legend::Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
        legend::Corner::UpperRight => SeriesLabelPosition::UpperRight,
        legend::Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
        legend::Corner::LowerRight => SeriesLabelPosition::LowerRight,
    };
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

/// The legend of `lines` in the panel's right margin, `width_px` wide, from the plot's top.
fn legend_beside<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    lines: &[Line],
    width_px: u32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (w, _) = area.dim_in_pixel();
    let x = (w - width_px) as i32;
    let top = (PANEL_MARGIN_PX + CAPTION_PX) as i32;
    for (k, (name, _, color, dots)) in lines.iter().enumerate() {
        let y = top + (legend::ROW_PX as i32) * k as i32 + legend::ROW_PX as i32 / 2;
        let style = ShapeStyle::from(color).stroke_width(2);
        if *dots {
            area.draw(&Circle::new((x + 10, y), 3, style.filled()))?;
        } else {
            area.draw(&PathElement::new(vec![(x, y), (x + 20, y)], style))?;
        }
        area.draw(&Text::new(name.to_string(), (x + 28, y - 8), ("sans-serif", 14).into_font()))?;
    }
    Ok(())
}

/// The speed plot's name for the measured speed.
fn speed_label(source: MotionSource) -> &'static str {
    match source {
        MotionSource::Truth => "true",
        MotionSource::Estimate => "estimated",
    }
}

/// Writes the four plots of a run into `out`; returns their paths.
pub fn plots(log: &Path, out: &Path) -> Result<Vec<PathBuf>> {
    plots_of(&read_series(log)?, log, out)
}

/// [`plots`] from the run's series, already read from `log` (which the gait GIF reads again).
fn plots_of(s: &Series, log: &Path, out: &Path) -> Result<Vec<PathBuf>> {
    register_font()?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let end = s.speed.last().map_or(0.0, |p| p.0);
    let tail = |v: &[(f64, f64)]| v.iter().copied().filter(|p| p.0 >= end - GRF_WINDOW_S).collect::<Vec<_>>();
    let (gf, gr) = (tail(&s.grf_front), tail(&s.grf_rear));
    let files = [out.join("speed.png"), out.join("pitch.png"), out.join("hip_height.png"), out.join("grf.png")];
    plot(
        &files[0],
        "Forward speed against the command",
        "m/s",
        &[("commanded", &s.t_cmd, RED, false), (speed_label(s.motion_source), &s.speed, BLUE, false)],
    )?;
    plot(&files[1], "Trunk pitch", "rad", &[("pitch", &s.pitch, BLUE, false)])?;
    let mut hips: Vec<(&str, &[(f64, f64)], RGBColor, bool)> = vec![
        ("front hips", &s.hip_front, BLUE, false),
        ("rear hips", &s.hip_rear, GREEN, false),
        ("front reference", &s.hip_ref_front, RED, true),
        ("rear reference", &s.hip_ref_rear, MAGENTA, true),
    ];
    if s.ground.iter().any(|g| g.1 != 0.0) {
        // Terrain: the ground the hips ran over.
        hips.push(("ground below the trunk", &s.ground, BLACK, false));
    }
    plot(&files[2], "Hip height against the planner's reference (stance)", "m", &hips)?;
    plot(
        &files[3],
        "Vertical ground force per leg pair (last second)",
        "N",
        &[("front pair", &gf, BLUE, false), ("rear pair", &gr, GREEN, false)],
    )?;
    let gif = out.join("gait.gif");
    crate::gait_gif::write(log, s.motion_source, &gif)?;
    Ok(files.into_iter().chain([gif]).collect())
}

/// The run's figures (`bound_stack::evaluation::figures`, the experiment's own) with the
/// gait period, gravity and actuator of `config` (the run's settings; the defaults without
/// one), as written to `figures.json`.
pub fn figures_of(s: &Series, config: Option<&Path>) -> Result<serde_json::Value> {
    let cfg = bound_config::Config::load(config)?;
    let settings = bound_stack::evaluation::FigureSettings::from_config(&cfg)?;
    let f = bound_stack::evaluation::figures(s, s.fell_at_s, s.bounding_from_s(), &settings);
    Ok(bound_stack::figures_json(&f))
}

/// Three lines for a person: speed, joints, templates; a fourth with what turned the
/// joints past the limit, if any did.
fn figures_text(f: &serde_json::Value) -> String {
    let causes = crate::experiment_cmd::causes_note(&f["joint_speed_over_limit_causes_radps"]);
    let past = causes.map_or(String::new(), |c| format!("\npast the limit, by cause: {c}"));
    let joints: String = [("thigh", "front"), ("thigh", "rear"), ("calf", "front"), ("calf", "rear")]
        .iter()
        .filter_map(|(joint, pair)| stance_torque_note(joint, pair, &f[format!("stance_{joint}_torque_{pair}_nm")]))
        .collect();
    format!("{}{past}{joints}", three_lines(f))
}

/// "\nrear thighs in stance: asked 27.8 N m (forward 11.9, vertical 15.9) against 15.4
/// available at 11.3 rad/s, gave 14.0; driving at the motor's curve 94 % of the time,
/// braking at the effort 0 %".
fn stance_torque_note(joint: &str, pair: &str, t: &serde_json::Value) -> Option<String> {
    let n = |k: &str| t[k].as_f64().map(|x| format!("{x:.1}"));
    let pct = |k: &str| t[k].as_f64().map(|x| format!("{:.0} %", 100.0 * x));
    let joints = if joint == "calf" { "calves" } else { "thighs" };
    Some(format!(
        "\n{pair} {joints} in stance: asked {} N m (forward {}, vertical {}) against {} available at {} rad/s, gave {}; driving at the motor's curve {} of the time, braking at the effort {}",
        n("asked")?,
        n("forward")?,
        n("vertical")?,
        n("available")?,
        n("speed_radps")?,
        n("given")?,
        pct("at_curve_share")?,
        pct("at_effort_share")?,
    ))
}

fn three_lines(f: &serde_json::Value) -> String {
    let n = |k: &str, d: usize| f[k].as_f64().map_or("-".to_string(), |x| format!("{x:.d$}"));
    let cm = |k: &str| f[k].as_f64().map_or("-".to_string(), |x| format!("{:.1}", 100.0 * x));
    let pct = |k: &str| f[k].as_f64().map_or("-".to_string(), |x| format!("{:.1} %", 100.0 * x));
    let fell = f["fell_at_s"].as_f64().map_or("no fall".to_string(), |t| format!("fell at {t:.1} s"));
    format!(
        "speed: top tracked {} m/s (command {}), highest stride {} m/s, {fell}\n\
         joints: p99.9 {} rad/s (swing {}, stance {}), over the limit {} of the window ({} at touchdowns)\n\
         stance: hips {} / {} cm off the template (front / rear), feet land at {} / {} m/s ({} / {} landings per foot and stride), CoT {}",
        n("top_speed_mps", 2),
        n("top_command_mps", 2),
        n("reached_mps", 2),
        n("joint_speed_p999_radps", 1),
        n("joint_speed_p999_swing_radps", 1),
        n("joint_speed_p999_stance_radps", 1),
        pct("joint_speed_over_limit_share"),
        pct("joint_speed_over_limit_at_touchdown_share"),
        cm("hip_rmse_front_m"),
        cm("hip_rmse_rear_m"),
        n("touchdown_foot_speed_front_mps", 2),
        n("touchdown_foot_speed_rear_mps", 2),
        n("touchdowns_per_stride_front", 1),
        n("touchdowns_per_stride_rear", 1),
        n("cot", 2),
    )
}

pub fn run(args: ReportArgs) -> Result<()> {
    let series = read_series_from(&args.log, args.motion.map(MotionSource::from))?;
    if series.motion_source == MotionSource::Estimate {
        eprintln!(
            "{}: the motion is wbc's estimate (STATE_ESTIMATE) and the ground forces the motors' torques hold, not the simulator's truth",
            args.log.display()
        );
    }
    for f in plots_of(&series, &args.log, &args.out)? {
        println!("{}", f.display());
    }
    let figures = figures_of(&series, args.config.as_deref())?;
    let path = args.out.join("figures.json");
    std::fs::write(&path, serde_json::to_string_pretty(&figures)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!("{}", path.display());
    eprintln!("{}", figures_text(&figures));
    Ok(())
}
