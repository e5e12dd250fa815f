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
