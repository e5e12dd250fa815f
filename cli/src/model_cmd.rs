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
