//! `bound model`: what the stack believes about the robot, from the URDF.

use anyhow::{Context, Result};
use bound_model::{stand_q_all, Leg, Robot, STAND_Q_RAD};
use clap::{Args, Subcommand};
use nalgebra::Vector3;
use serde_json::{json, Value};
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct ModelArgs {
    /// Use this URDF instead of the bundled model/a1.urdf.
    #[arg(long, global = true, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Print the standing model as JSON, or write it to FILE.
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    json: Option<Option<PathBuf>>,
    #[command(subcommand)]
    action: Option<ModelAction>,
}

#[derive(Subcommand, Debug)]
enum ModelAction {
    /// Foot position (body frame) for joint angles.
    Fk {
        #[arg(long)]
        leg: Leg,
        /// Hip, thigh and calf angles, rad (negative values are fine).
        #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["Q0", "Q1", "Q2"], value_parser = crate::arg_checks::finite)]
        q: Vec<f64>,
        #[arg(long)]
        json: bool,
    },
    /// Joint angles for a foot position (body frame).
    Ik {
        #[arg(long)]
        leg: Leg,
        /// Foot target x, y, z in the body frame, m.
        #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["X", "Y", "Z"], value_parser = crate::arg_checks::finite)]
        p: Vec<f64>,
        #[arg(long)]
        json: bool,
    },
    /// The slowest an ideal stance can turn the joints: trunk level, hips at a constant
    /// height, the foot still, the stance centred under the hip (bound_planner::joint_speed).
    /// For each forward speed and stance time, the hip height (within `[planner]
    /// body_height_range_m`, 0.20-0.36 m) whose stance turns
    /// the fastest joint slowest, against the URDF's velocity limit.
    Stance {
        #[arg(long, default_value = "RR")]
        leg: Leg,
        /// Forward speeds, m/s.
        #[arg(long, num_args = 1.., default_values_t = [2.0, 3.0, 3.3, 3.6, 4.0], value_parser = crate::arg_checks::finite)]
        speed: Vec<f64>,
        /// Stance times, s (the authors' 0.104).
        #[arg(long, num_args = 1.., default_values_t = [0.06, 0.075, 0.09, 0.104], value_parser = crate::arg_checks::finite)]
        stance_s: Vec<f64>,
        #[arg(long)]
        json: bool,
    },
    /// How far the planner raises each pair's hip template with the cosine pitch's mean at
    /// each steady speed (`[planner] hip_height_with_pitch`), and the share of it the joints
    /// allow (`hip_rise_within_joint_limits`: a steady swing within the URDF's velocity
    /// limit; bound_planner::hip_rise).
    HipRise {
        /// Hip template: lip or slip (CoM driving never rises).
        #[arg(long, default_value = "slip", value_parser = ["lip", "slip"])]
        template: String,
        /// Forward speeds, m/s.
        #[arg(long, num_args = 1.., default_values_t = [1.0, 2.0, 3.0, 3.5, 3.65, 3.7, 3.75, 3.8, 3.85, 4.0], value_parser = crate::arg_checks::non_negative)]
        speed: Vec<f64>,
        #[command(flatten)]
        planner: PlannerSettings,
        #[arg(long)]
        json: bool,
    },
    /// The gait the planner runs at each steady speed: stride period (`[planner]
    /// period_sweep_max_m`, for the templates in `period_templates`), each pair's stance and
    /// swing (`stance_sweep_max_m`), the two flights, the hip's travel over a stance foot, and
    /// the slowest an ideal level stance of that length turns the rear joints (as `bound model
    /// stance`; bound_planner::gait).
    Gait {
        /// Hip template: com, lip or slip.
        #[arg(long, default_value = "slip", value_parser = ["com", "lip", "slip"])]
        template: String,
        /// Forward speeds, m/s.
        #[arg(long, num_args = 1.., default_values_t = [1.0, 2.0, 2.5, 3.0, 3.3, 3.6, 4.0], value_parser = crate::arg_checks::non_negative)]
        speed: Vec<f64>,
        #[command(flatten)]
        planner: PlannerSettings,
        #[arg(long)]
        json: bool,
    },
}

/// Where `bound model gait` and `bound model hip-rise` take the planner's settings from.
#[derive(Args, Debug)]
struct PlannerSettings {
    /// Settings over config/bound.toml.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// The motor curve the gait is planned for (default: `[planner] gait_motor`, the
    /// simulated motors'): gazebo (the paper conditions), linear (the A1's) or none.
    #[arg(long, value_parser = ["gazebo", "linear", "none"])]
    motor: Option<String>,
}

/// The planner's settings (config/bound.toml under `--config`, the gait planned for `--motor`
/// when one is named) and the template named `name`.
fn planner_and_template(
    settings: &PlannerSettings,
    name: &str,
) -> Result<(bound_planner::PlannerConfig, bound_planner::templates::Template)> {
    let mut merged = bound_config::Config::load(settings.config.as_deref())?;
    if let Some(m) = &settings.motor {
        merged = merged.overlaid(&format!("[planner]\ngait_motor = \"{m}\"\n"), "--motor")?;
    }
    let cfg = bound_planner::PlannerConfig::from_config(&merged)?;
    let template =
        bound_planner::templates::Template::from_id(crate::run_cmd::template_id(name)?).context("a known template")?;
    Ok((cfg, template))
}

/// The motor curve `cfg`'s gait is planned for, by its config name.
fn motor_name(cfg: &bound_planner::PlannerConfig) -> String {
    cfg.gait_motor_model.map_or("?", |m| m.name()).to_string()
}

/// One steady speed of [`gait_table`]: times in s, sweeps in m, the ideal stance's rad/s.
fn gait_row(robot: &Robot, cfg: &bound_planner::PlannerConfig, gait: &bound_planner::gait::Gait, v: f64) -> Value {
    let stance = [gait.stance_s(0), gait.stance_s(1)];
    let period = gait.period_now_s();
    // Front stance, flight, rear stance, flight: the offsets put the rear's touchdown at
    // offsets[2] of the stride.
    let rear_start = cfg.offsets[2] * period;
    let flights = [rear_start - stance[0], period - rear_start - stance[1]];
    let ideal = bound_planner::joint_speed::slowest_level_stance(robot, Leg::RR, v, stance[1], cfg.body_height_range_m);
    json!({
        "speed_mps": v,
        "period_s": period,
        "stance_s": { "front": stance[0], "rear": stance[1] },
        "swing_s": { "front": gait.swing_s(0), "rear": gait.swing_s(1) },
        "flights_s": flights,
        "sweep_m": { "front": v * stance[0], "rear": v * stance[1] },
        "rear_ideal_stance_radps": ideal.map(|(_, peak)| peak),
    })
}

fn gait_table(robot: &Robot, template: &str, speeds: &[f64], settings: &PlannerSettings, json_out: bool) -> Result<()> {
    let (cfg, template) = planner_and_template(settings, template)?;
    let mut gait = bound_planner::gait::Gait::for_template(&cfg, template);
    let rows: Vec<Value> = speeds
        .iter()
        .map(|&v| {
            gait.follow_speed(v, None);
            gait_row(robot, &cfg, &gait, v)
        })
        .collect();
    if json_out {
        println!(
            "{}",
            json!({ "template": template.name(), "gait_motor": motor_name(&cfg), "velocity_limit_radps": robot.velocity_limit_radps(), "speeds": rows })
        );
        return Ok(());
    }
    println!(
        "{}: the planner's gait at steady speeds, for the {} motor (velocity limit {:.1} rad/s, URDF)",
        template.name(),
        motor_name(&cfg),
        robot.velocity_limit_radps()
    );
    println!(
        "  speed m/s  period s  stance front / rear s  flights s      sweep front / rear m  rear ideal stance rad/s"
    );
    for r in &rows {
        let f = |k: &str, sub: &str| r[k][sub].as_f64().unwrap_or(f64::NAN);
        let ideal = r["rear_ideal_stance_radps"].as_f64().map_or("unreachable".to_string(), |p| format!("{p:.1}"));
        println!(
            "  {:9.2}  {:8.3}  {:.3} / {:.3}          {:.3} / {:.3}  {:.3} / {:.3}         {ideal}",
            r["speed_mps"].as_f64().unwrap_or(f64::NAN),
            r["period_s"].as_f64().unwrap_or(f64::NAN),
            f("stance_s", "front"),
            f("stance_s", "rear"),
            r["flights_s"][0].as_f64().unwrap_or(f64::NAN),
            r["flights_s"][1].as_f64().unwrap_or(f64::NAN),
            f("sweep_m", "front"),
            f("sweep_m", "rear"),
        );
    }
    Ok(())
}

fn hip_rise_table(
    robot: &Robot,
    template: &str,
    speeds: &[f64],
    settings: &PlannerSettings,
    json_out: bool,
) -> Result<()> {
    let (cfg, template) = planner_and_template(settings, template)?;
    let mut rise = bound_planner::hip_rise::HipRise::for_body(&bound_planner::BodyModel::from_robot(robot, &cfg));
    let mut rows = Vec::new();
    if !json_out {
        println!(
            "{}: hip template rise with the pitch's mean, front / rear, for the {} motor",
            template.name(),
            motor_name(&cfg)
        );
        println!("  speed m/s  whole rise cm  share allowed  rise cm");
    }
    for &v in speeds {
        let pairs: Vec<(f64, f64)> = (0..2).map(|pi| rise.at_steady_speed(&cfg, robot, template, pi, v)).collect();
        if json_out {
            let pair =
                |(full, share): (f64, f64)| json!({ "whole_rise_m": full, "share": share, "rise_m": full * share });
            rows.push(json!({ "speed_mps": v, "front": pair(pairs[0]), "rear": pair(pairs[1]) }));
        } else {
            let [(ff, fs), (rf, rs)] = [pairs[0], pairs[1]];
            // cm, with a zero printed as 0 (not -0).
            let cm = |m: f64| if m == 0.0 { 0.0 } else { m * 100.0 };
            println!(
                "  {v:9.2}  {:+5.2} / {:+5.2}  {fs:5.3} / {rs:5.3}  {:+5.2} / {:+5.2}",
                cm(ff),
                cm(rf),
                cm(ff * fs),
                cm(rf * rs)
            );
        }
    }
    if json_out {
        println!("{}", json!({ "template": template.name(), "gait_motor": motor_name(&cfg), "speeds": rows }));
    }
    Ok(())
}

fn stance_table(robot: &Robot, leg: Leg, speeds: &[f64], stances: &[f64], json_out: bool) -> Result<()> {
    // Hip heights tried: the planner's range for the trunk's height.
    let heights = bound_planner::PlannerConfig::defaults().body_height_range_m;
    let limit = robot.leg_velocity_limit_radps(leg);
    let mut rows = Vec::new();
    if !json_out {
        println!("{leg}: slowest ideal level stance (velocity limit {limit:.1} rad/s, URDF)");
        println!("  speed m/s  stance s  sweep m  best hip height m  fastest joint rad/s");
    }
    for &v in speeds {
        for &t in stances {
            let sweep = v.abs() * t;
            let best = bound_planner::joint_speed::slowest_level_stance(robot, leg, v, t, heights);
            if json_out {
                rows.push(json!({
                    "speed_mps": v, "stance_s": t, "sweep_m": sweep,
                    "hip_height_m": best.map(|b| b.0), "peak_joint_speed_radps": best.map(|b| b.1),
                }));
            } else {
                match best {
                    Some((h, peak)) => println!(
                        "  {v:9.2}  {t:8.3}  {sweep:7.3}  {h:17.2}  {peak:8.1}{}",
                        if peak > limit { "  past the limit" } else { "" }
                    ),
                    None => println!("  {v:9.2}  {t:8.3}  {sweep:7.3}  out of the leg's reach at every height"),
                }
            }
        }
    }
    if json_out {
        println!("{}", json!({ "leg": leg.to_string(), "velocity_limit_radps": limit, "stances": rows }));
    }
    Ok(())
}

fn v3(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

fn standing_json(robot: &Robot) -> Value {
    let mp = robot.mass_properties(&stand_q_all());
    let i = mp.inertia_com_kgm2;
    let feet: Vec<Value> = Leg::ALL.iter().map(|&l| v3(&robot.foot_position(l, STAND_Q_RAD))).collect();
    json!({
        "robot": robot.name,
        "total_mass_kg": mp.total_mass_kg,
        "com_m": v3(&mp.com_m),
        "inertia_com_kgm2": (0..3).map(|r| json!([i[(r, 0)], i[(r, 1)], i[(r, 2)]])).collect::<Vec<_>>(),
        "stand_q": stand_q_all().to_vec(),
        "stand_feet_body_m": feet,
    })
}

fn print_standing(robot: &Robot) {
    let mp = robot.mass_properties(&stand_q_all());
    println!(
        "robot {}: {} links, {} joints, total mass {:.3} kg",
        robot.name,
        robot.links.len(),
        robot.joints.len(),
        mp.total_mass_kg
    );
    println!("standing (q = {STAND_Q_RAD:?} rad per leg):");
    println!("  CoM (body) {:+.4} {:+.4} {:+.4} m", mp.com_m.x, mp.com_m.y, mp.com_m.z);
    let i = mp.inertia_com_kgm2;
    for r in 0..3 {
        println!("  I_com {} {:+.5} {:+.5} {:+.5} kg m^2", ["x", "y", "z"][r], i[(r, 0)], i[(r, 1)], i[(r, 2)]);
    }
    for leg in Leg::ALL {
        let p = robot.foot_position(leg, STAND_Q_RAD);
        println!("  {leg} foot {:+.4} {:+.4} {:+.4} m", p.x, p.y, p.z);
    }
}

pub fn run(args: ModelArgs) -> Result<()> {
    let robot = crate::load_robot(args.urdf.as_deref())?;
    match args.action {
        None => match args.json {
            None => print_standing(&robot),
            Some(None) => println!("{}", standing_json(&robot)),
            Some(Some(file)) => {
                std::fs::write(&file, standing_json(&robot).to_string() + "\n")
                    .with_context(|| format!("cannot write {}", file.display()))?;
                eprintln!("wrote {}", file.display());
            }
        },
        Some(ModelAction::Fk { leg, q, json }) => {
            let p = robot.foot_position(leg, [q[0], q[1], q[2]]);
            if json {
                println!("{}", json!({ "foot_body_m": v3(&p) }));
            } else {
                println!("{leg} foot {:+.6} {:+.6} {:+.6} m (body frame)", p.x, p.y, p.z);
            }
        }
        Some(ModelAction::Stance { leg, speed, stance_s, json }) => {
            if let Some(bad) = stance_s.iter().find(|&&t| t <= 0.0) {
                anyhow::bail!("--stance-s {bad}: a stance time must be > 0 s");
            }
            stance_table(&robot, leg, &speed, &stance_s, json)?;
        }
        Some(ModelAction::HipRise { template, speed, planner, json }) => {
            hip_rise_table(&robot, &template, &speed, &planner, json)?;
        }
        Some(ModelAction::Gait { template, speed, planner, json }) => {
            gait_table(&robot, &template, &speed, &planner, json)?;
        }
        Some(ModelAction::Ik { leg, p, json }) => {
            let q = robot.inverse_kinematics(leg, &Vector3::new(p[0], p[1], p[2]))?;
            if json {
                println!("{}", json!({ "q_rad": q.to_vec() }));
            } else {
                println!("{leg} q {:+.6} {:+.6} {:+.6} rad", q[0], q[1], q[2]);
            }
        }
    }
    Ok(())
}
