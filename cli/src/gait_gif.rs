//! `gait.gif`: a side view of the robot over the last strides of a run, at real
//! speed: trunk, legs through the model's kinematics, feet (filled in contact) and
//! the ground force on each foot as an arrow. The camera follows the trunk; the
//! ground's tick marks show the speed.

use anyhow::{Context, Result};
use bound_model::{Leg, Robot};
use bound_stack::evaluation::{read_gait, GaitFrame};
use bound_stack::ground_profile::GroundProfile;
use bound_stack::motion::MotionSource;
use nalgebra::Vector3;
use plotters::prelude::*;
use std::path::Path;

/// The end of the run drawn, s: about four strides of the authors' 260 ms gait.
const WINDOW_S: f64 = 1.2;
/// One frame per this much simulated time, s, shown for as long: real speed.
const FRAME_S: f64 = 0.04;
const SIZE: (u32, u32) = (640, 320);
/// Pixels per metre.
const SCALE_PX_PER_M: f64 = 400.0;
/// The ground's height in the picture, px from the top.
const GROUND_PX: i32 = 280;
/// Ground-force arrows: metres per newton.
const FORCE_M_PER_N: f64 = 0.0004;
const FOOT_RADIUS_PX: i32 = 5;
/// Spacing of the ground's tick marks, m.
const TICK_M: f64 = 0.1;

/// Writes the GIF of `log` to `path`, its motion from `source`; the number of frames.
pub fn write(log: &Path, source: MotionSource, path: &Path) -> Result<usize> {
    let frames = read_gait(log, source, WINDOW_S, FRAME_S)?;
    anyhow::ensure!(!frames.is_empty(), "{} has no states and truths to draw", log.display());
    let robot = Robot::a1();
    // The sim's ground, in the truth's frame: drawn under a truth's motion only (an
    // estimate's x has an origin of its own).
    let ground = match source {
        MotionSource::Truth => {
            GroundProfile::from_log(log).with_context(|| format!("cannot read {}", log.display()))?
        }
        MotionSource::Estimate => GroundProfile::default(),
    };
    let delay_ms = (FRAME_S * 1e3).round() as u32;
    let root = BitMapBackend::gif(path, SIZE, delay_ms)
        .with_context(|| format!("cannot write {}", path.display()))?
        .into_drawing_area();
    for f in &frames {
        root.fill(&WHITE)?;
        draw_frame(&root, &robot, f, &ground)?;
        root.present().with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(frames.len())
}

/// World x, z (m) to pixels, the camera centred on `centre_x`.
fn to_px(centre_x: f64, p: &Vector3<f64>) -> (i32, i32) {
    let x = f64::from(SIZE.0) / 2.0 + (p.x - centre_x) * SCALE_PX_PER_M;
    let y = f64::from(GROUND_PX) - p.z * SCALE_PX_PER_M;
    (x.round() as i32, y.round() as i32)
}

fn draw_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    robot: &Robot,
    f: &GaitFrame,
    ground: &GroundProfile,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let cx = f.p_world_m.x;
    let world = |body: Vector3<f64>| f.p_world_m + f.rotation * body;
    // Ground and its ticks.
    let grey = RGBColor(150, 150, 150);
    let half_view_m = f64::from(SIZE.0) / 2.0 / SCALE_PX_PER_M;
    let profile = ground.between(cx - half_view_m, cx + half_view_m);
    let line: Vec<(i32, i32)> = if ground.is_flat() || profile.len() < 2 {
        vec![(0, GROUND_PX), (SIZE.0 as i32, GROUND_PX)]
    } else {
        profile.iter().map(|g| to_px(cx, &Vector3::new(f64::from(g[0]), 0.0, f64::from(g[1])))).collect()
    };
    root.draw(&PathElement::new(line, grey.stroke_width(2)))?;
    let mut tick = ((cx - half_view_m) / TICK_M).floor() * TICK_M;
    while tick <= cx + half_view_m {
        let (x, _) = to_px(cx, &Vector3::new(tick, 0.0, 0.0));
        root.draw(&PathElement::new(vec![(x, GROUND_PX), (x, GROUND_PX + 8)], grey.stroke_width(1)))?;
        tick += TICK_M;
    }
    // The far legs (left) first, then the trunk, then the near legs (right).
    let (far, near) = (RGBColor(120, 140, 200), RGBColor(20, 50, 150));
    for leg in [Leg::FL, Leg::RL] {
        draw_leg(root, robot, f, leg, far, &world, cx)?;
    }
    let trunk = bound_stack::scene::trunk_size_m(robot);
    let (l, h) = (trunk.x / 2.0, trunk.z / 2.0);
    let corners: Vec<(i32, i32)> =
        [(l, h), (l, -h), (-l, -h), (-l, h)].iter().map(|&(x, z)| to_px(cx, &world(Vector3::new(x, 0.0, z)))).collect();
    root.draw(&Polygon::new(corners.clone(), RGBColor(230, 230, 230).filled()))?;
    let mut outline = corners.clone();
    outline.push(corners[0]);
    root.draw(&PathElement::new(outline, BLACK.stroke_width(2)))?;
    // The front of the trunk marked.
    root.draw(&Circle::new(to_px(cx, &world(Vector3::new(l - 0.02, 0.0, 0.0))), 3, BLACK.filled()))?;
    for leg in [Leg::FR, Leg::RR] {
        draw_leg(root, robot, f, leg, near, &world, cx)?;
    }
    let speed = format!("t {:.2} s", f.t_s);
    root.draw(&Text::new(speed, (10, 10), ("sans-serif", 16).into_font().color(&BLACK)))?;
    root.draw(&Text::new(
        "feet filled in contact; arrows: ground force".to_string(),
        (10, 30),
        ("sans-serif", 13).into_font().color(&grey),
    ))?;
    Ok(())
}

fn draw_leg<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    robot: &Robot,
    f: &GaitFrame,
    leg: Leg,
    colour: RGBColor,
    world: &dyn Fn(Vector3<f64>) -> Vector3<f64>,
    cx: f64,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let i = leg.index();
    let q = [f.q[3 * i], f.q[3 * i + 1], f.q[3 * i + 2]];
    let points = robot.leg(leg).joint_points(q).map(world);
    let px: Vec<(i32, i32)> = points[1..].iter().map(|p| to_px(cx, p)).collect();
    // The hip's housing: the trunk's end to the thigh joint, then the thigh and the calf.
    let x_end = bound_stack::scene::trunk_size_m(robot).x / 2.0 * robot.leg(leg).hip_position().x.signum();
    let trunk_end = to_px(cx, &world(Vector3::new(x_end, 0.0, 0.0)));
    root.draw(&PathElement::new(vec![trunk_end, px[0]], BLACK.stroke_width(3)))?;
    root.draw(&Circle::new(px[0], 5, BLACK.filled()))?;
    root.draw(&PathElement::new(px.clone(), colour.stroke_width(4)))?;
    let foot = px[px.len() - 1];
    let style = if f.contact[i] { RED.filled() } else { colour.stroke_width(2) };
    root.draw(&Circle::new(foot, FOOT_RADIUS_PX, style))?;
    let force = f.f_foot_world_n[i];
    if force.norm() > 1.0 {
        let tip = to_px(cx, &(points[3] + force * FORCE_M_PER_N));
        root.draw(&PathElement::new(vec![foot, tip], RGBColor(200, 120, 0).stroke_width(2)))?;
    }
    Ok(())
}
