//! The robustness suite: short runs off the path the controller was tuned on.
//!
//! Each [`Cell`] is one run in one engine: the robot stands, bounds with the
//! command ramping (or stepping) to its speed, meets one disturbance (a command
//! step, a turn, terrain, a payload, friction, a motor unlike the one the planner
//! is told, the A1's sensor and actuator conditions, a push), and holds the
//! command. A cell passes when the robot does not fall and holds the speed
//! within [`SPEED_TOLERANCE`] (at least [`SPEED_TOLERANCE_FLOOR_MPS`]).

use crate::evaluation::quantile;
use crate::{CommandStep, Metrics, Scenario, Stack};
use bound_planner::command_shaping::Shaper;
use bound_planner::PlannerConfig;
use bound_sim::Engine;
use bound_types::bound::{SimControl, UserCommand};
use serde::Serialize;

/// A real A1 as far as sourced (config/experiment/a1.toml): the suite's "a1" cells, and the
/// experiments' `--conditions a1`.
pub const A1_CONDITIONS: &str = include_str!("../../config/experiment/a1.toml");

/// A cell holds its speed within this fraction of the command (the 10 %).
pub const SPEED_TOLERANCE: f64 = 0.10;
/// ... and never tighter than this, m/s (a command of 0 m/s).
pub const SPEED_TOLERANCE_FLOOR_MPS: f64 = 0.10;
/// Standing before bounding, s.
const STAND_S: f64 = 1.0;
/// The command's time ramp where a cell does not step it, m/s².
const RAMP_MPS2: f64 = 1.0;
/// Holding the final command, s: the speed is measured over the last MEASURE_S of it.
const HOLD_S: f64 = 5.0;
const MEASURE_S: f64 = 3.0;
/// Bounding in place before a step from rest, s.
const IN_PLACE_S: f64 = 2.0;
/// Longer than any shaped command takes to reach its target, s (a bound on the search).
const MAX_SHAPING_LAG_S: f64 = 30.0;
/// The time step of the terrain placement's look-ahead, s.
const TERRAIN_DT_S: f64 = 0.001;
/// How long a push lasts, s.
const PUSH_S: f64 = 0.1;
/// Terrain strips: their width, and how far past the run's end they reach, m.
const STRIP_WIDTH_M: f64 = 1.2;
const STRIP_SPARE_M: f64 = 3.0;
/// A slope's ramp, m (10 degrees: 1.06 m of rise).
const RAMP_LENGTH_M: f64 = 6.0;

/// What a cell does to the run besides its command.
#[derive(Debug, Clone, PartialEq)]
pub enum Disturbance {
    /// Config over the suite's base (terrain, payload, friction, motors, conditions).
    Config(String),
    /// A push on the trunk once the command is held: impulse N s along world (x, y).
    Push { impulse_ns: [f64; 2] },
    /// Nothing but the command itself (steps, turns).
    None,
}

/// One scenario of the suite, in one engine.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// The family: "command", "turn", "rough", "steps", "slope", "payload", "friction",
    /// "motor", "a1", "push".
    pub group: &'static str,
    /// What it is, e.g. "rough 4 cm at 3 m/s".
    pub name: String,
    /// Forward speed the command ends at, m/s.
    pub speed_mps: f64,
    pub yaw_radps: f64,
    /// Ramp to the speed by time, or steps (a step at 0 s: straight from bounding in place).
    pub command: Command,
    pub disturbance: Disturbance,
}

/// How the command reaches its end.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// The time ramp at RAMP_MPS2 to the cell's speed and yaw rate.
    Ramp,
    /// Bound in place, then at once the cell's speed and yaw rate.
    StepFromRest,
    /// The ramp to `from_mps`, held 2 s, then at once the cell's speed.
    StepFrom { from_mps: f64 },
}

impl Cell {
    /// When the final command is in force, s after bounding began.
    fn final_command_at_s(&self) -> f64 {
        match self.command {
            Command::Ramp => self.speed_mps.abs() / RAMP_MPS2,
            Command::StepFromRest => IN_PLACE_S,
            Command::StepFrom { from_mps } => from_mps / RAMP_MPS2 + 2.0,
        }
    }

    /// The run's length, s from the start: the final command is held HOLD_S once the
    /// planner's shaped command has reached it.
    pub fn duration_s(&self, planner: &PlannerConfig, dt: f64) -> f64 {
        STAND_S + self.final_command_at_s() + self.shaping_lag_s(planner, dt) + HOLD_S
    }

    /// How long after the final command the planner's shaped command reaches it, s
    /// ([`bound_planner::command_shaping`]): its shapers stepped over the cell's commands.
    fn shaping_lag_s(&self, planner: &PlannerConfig, dt: f64) -> f64 {
        let sc = self.scenario(dt, 0);
        let (speed, yaw) = (planner.speed_shaping(), planner.yaw_shaping());
        let (mut vx, mut yaw_rate) = (Shaper::default(), Shaper::default());
        let first = (sc.stand_s / dt).ceil() as i64;
        let final_at_s = self.final_command_at_s();
        let mut tick = first;
        loop {
            let cmd = sc.user(tick);
            let since_s = (tick - first) as f64 * dt;
            let (vx_cmd, yaw_cmd) = (f64::from(cmd.vx_mps), f64::from(cmd.yaw_rate_radps));
            let vx_on = vx.step(vx_cmd, dt, &speed) == vx_cmd;
            let on = yaw_rate.step(yaw_cmd, dt, &yaw) == yaw_cmd && vx_on;
            if (on && since_s >= final_at_s) || since_s > final_at_s + MAX_SHAPING_LAG_S {
                return (since_s - final_at_s).max(0.0);
            }
            tick += 1;
        }
    }

    fn scenario(&self, dt: f64, draw: u32) -> Scenario {
        let stand_s = STAND_S + f64::from(draw) * dt;
        let at_s = self.final_command_at_s();
        let step = |vx_mps| CommandStep { at_s, vx_mps, yaw_radps: self.yaw_radps };
        let (speed, yaw_rate, steps) = match self.command {
            Command::Ramp => (self.speed_mps, self.yaw_radps, vec![]),
            Command::StepFromRest => (0.0, 0.0, vec![step(self.speed_mps)]),
            Command::StepFrom { from_mps } => (from_mps, 0.0, vec![step(self.speed_mps)]),
        };
        Scenario {
            template: UserCommand::TEMPLATE_SLIP,
            speed,
            ramp: RAMP_MPS2,
            stand_s,
            dt,
            yaw_rate,
            steps,
            ..Default::default()
        }
    }

    /// Where a terrain should begin: where the planner's shaped command, following the
    /// ramp to `speed_mps`, reaches it (at least 1 m out), m.
    fn terrain_start_m(speed_mps: f64, planner: &PlannerConfig) -> f64 {
        let limits = planner.speed_shaping();
        let (mut shaper, mut x_m, mut t_s) = (Shaper::default(), 0.0, 0.0);
        while shaper.value() != speed_mps && t_s < speed_mps / RAMP_MPS2 + MAX_SHAPING_LAG_S {
            t_s += TERRAIN_DT_S;
            x_m += shaper.step((t_s * RAMP_MPS2).min(speed_mps), TERRAIN_DT_S, &limits) * TERRAIN_DT_S;
        }
        x_m.max(1.0)
    }

    /// How far the run goes, m (an upper bound): from the terrain's start `start_m`, the
    /// hold and a spare.
    fn reach_m(speed_mps: f64, start_m: f64) -> f64 {
        start_m + speed_mps * HOLD_S + STRIP_SPARE_M
    }
}

/// The suite's cells (the same in each engine). `draw` changes the seeds of what is random
/// (rough tiles); the terrain lies where a planner with `planner`'s command shaping has
/// reached the cell's speed.
pub fn cells(draw: u32, planner: &PlannerConfig) -> Vec<Cell> {
    let mut out = Vec::new();
    let mut add = |group, name: String, speed_mps, yaw_radps, command, disturbance| {
        out.push(Cell { group, name, speed_mps, yaw_radps, command, disturbance })
    };
    for v in [2.0, 3.0] {
        add("command", format!("step 0 -> {v} m/s"), v, 0.0, Command::StepFromRest, Disturbance::None);
        add("command", format!("step {v} -> 0 m/s"), 0.0, 0.0, Command::StepFrom { from_mps: v }, Disturbance::None);
    }
    add("command", "reversal 1 -> -1 m/s".into(), -1.0, 0.0, Command::StepFrom { from_mps: 1.0 }, Disturbance::None);
    for v in [1.0, 2.0, 3.0] {
        for w in [0.5, 1.0] {
            add("turn", format!("turn {w} rad/s at {v} m/s"), v, w, Command::Ramp, Disturbance::None);
        }
    }
    for v in [2.0, 3.0] {
        let start = Cell::terrain_start_m(v, planner);
        let reach = Cell::reach_m(v, start);
        for cm in [2.0, 4.0] {
            let t = format!(
                "[sim.terrain]\nkind = \"rough\"\nheight_m = {}\ntile_m = 0.2\nseed = {}\nstart_m = {start}\nlength_m = {}\nwidth_m = {STRIP_WIDTH_M}\n",
                cm / 100.0,
                draw + 1,
                reach - start
            );
            add("rough", format!("rough {cm} cm at {v} m/s"), v, 0.0, Command::Ramp, Disturbance::Config(t));
        }
        for cm in [3.0f64, 5.0, -3.0, -5.0] {
            let t = format!(
                "[sim.terrain]\nkind = \"steps\"\nheight_m = {}\ncount = 1\ntread_m = 1.0\nstart_m = {start}\nwidth_m = {STRIP_WIDTH_M}\n",
                cm / 100.0
            );
            let way = if cm > 0.0 { "up and down" } else { "down and up" };
            add(
                "steps",
                format!("step {} cm {way} at {v} m/s", cm.abs()),
                v,
                0.0,
                Command::Ramp,
                Disturbance::Config(t),
            );
        }
        for deg in [10.0, -10.0] {
            let t = format!(
                "[sim.terrain]\nkind = \"slope\"\nangle_deg = {deg}\nlength_m = {RAMP_LENGTH_M}\nstart_m = {start}\nwidth_m = {STRIP_WIDTH_M}\n"
            );
            add("slope", format!("slope {deg} deg at {v} m/s"), v, 0.0, Command::Ramp, Disturbance::Config(t));
        }
        for (kg, x) in [(5.0, 0.0), (3.0, 0.1), (3.0, -0.1)] {
            let c = format!("[sim]\npayload_kg = {kg}\npayload_offset_m = [{x}, 0.0, 0.0]\n");
            add(
                "payload",
                format!("payload {kg} kg at x {x:+} m, {v} m/s"),
                v,
                0.0,
                Command::Ramp,
                Disturbance::Config(c),
            );
        }
        for mu in [0.4, 0.6, 1.0] {
            let c = format!("[sim]\nfriction = {mu}\n");
            add("friction", format!("friction {mu} at {v} m/s"), v, 0.0, Command::Ramp, Disturbance::Config(c));
        }
        for (real, told) in [("gazebo", "linear"), ("linear", "gazebo")] {
            let c = format!("[sim]\nactuator = \"{real}\"\n[planner]\ngait_motor = \"{told}\"\n");
            let name = format!("motor {real}, planned for {told}, {v} m/s");
            add("motor", name, v, 0.0, Command::Ramp, Disturbance::Config(c));
        }
        for scale in [0.8, 1.2] {
            let c = format!("[sim]\nmotor_torque_scale = {scale}\n");
            let name = format!("motor torque x{scale}, {v} m/s");
            add("motor", name, v, 0.0, Command::Ramp, Disturbance::Config(c));
        }
        let a1 = Disturbance::Config(A1_CONDITIONS.to_string());
        add("a1", format!("A1 conditions at {v} m/s"), v, 0.0, Command::Ramp, a1);
    }
    for (name, impulse_ns) in [("forward", [20.0, 0.0]), ("sideways", [0.0, 20.0])] {
        let p = Disturbance::Push { impulse_ns };
        add("push", format!("push 20 N s {name} at 3 m/s"), 3.0, 0.0, Command::Ramp, p);
    }
    out
}

/// What one cell did.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CellResult {
    pub group: String,
    pub name: String,
    pub engine: String,
    pub draw: u32,
    pub cmd_speed_mps: f64,
    pub cmd_yaw_radps: f64,
    pub fell: bool,
    pub fell_at_s: Option<f64>,
    /// Mean speed along the heading over the last MEASURE_S (up to a fall), m/s.
    pub speed_mps: f64,
    pub yaw_rate_radps: f64,
    /// The fastest joint's |dq| per tick while bounding, its 99.9th percentile, rad/s.
    pub joint_speed_p999_radps: f64,
    pub passed: bool,
}

/// Whether `speed_mps` holds `cmd_mps` (see the module docs).
pub fn holds_speed(cmd_mps: f64, speed_mps: f64) -> bool {
    (speed_mps - cmd_mps).abs() <= (SPEED_TOLERANCE * cmd_mps.abs()).max(SPEED_TOLERANCE_FLOOR_MPS)
}

/// Runs `cell` in `engine` on `base` (config/bound.toml and the conditions), draw `draw`.
pub fn run_cell(
    cell: &Cell,
    engine: Engine,
    base: &bound_config::Config,
    draw: u32,
) -> Result<CellResult, crate::StackError> {
    let mut cfg = engine.in_config(base.clone(), "robustness engine")?;
    if let Disturbance::Config(text) = &cell.disturbance {
        cfg = cfg.overlaid(text, &format!("robustness cell '{}'", cell.name))?;
    }
    let mut stack = Stack::from_config(&cfg, &bound_model::Robot::a1())?;
    let dt = stack.sim.config().dt_s;
    let sc = cell.scenario(dt, draw);
    let end_s = cell.duration_s(stack.planner.config(), dt) + f64::from(draw) * dt;
    let push_at_s = end_s - HOLD_S + 1.0;
    let mut m = Metrics::from(end_s - MEASURE_S);
    let mut pushed = false;
    let mut fastest = Vec::new();
    for _ in 0..(end_s / dt).round() as u64 {
        let t_s = stack.state().tick as f64 * dt;
        if let (Disturbance::Push { impulse_ns }, false) = (&cell.disturbance, pushed) {
            if t_s >= push_at_s {
                let f = impulse_ns.map(|j| (j / PUSH_S) as f32);
                let push = SimControl {
                    command: SimControl::PUSH,
                    push_force_world_n: [f[0], f[1], 0.0],
                    push_duration_s: PUSH_S as f32,
                    ..Default::default()
                };
                stack.sim.control(&push).expect("a push is always accepted");
                pushed = true;
            }
        }
        let user = sc.user(stack.state().tick);
        let t = stack.step(&user);
        if user.mode == UserCommand::MODE_BOUND {
            fastest.push(t.state.dq.iter().map(|d| f64::from(d.abs())).fold(0.0, f64::max));
        }
        if !m.observe(t.state.tick as f64 * dt, &t.truth, &t.estimate) {
            break;
        }
    }
    let fell = m.fell_at.is_some();
    let speed = m.mean_speed_mps();
    Ok(CellResult {
        group: cell.group.to_string(),
        name: cell.name.clone(),
        engine: engine.name().to_string(),
        draw,
        cmd_speed_mps: cell.speed_mps,
        cmd_yaw_radps: cell.yaw_radps,
        fell,
        fell_at_s: m.fell_at,
        speed_mps: speed,
        yaw_rate_radps: m.mean_yaw_rate_radps(),
        joint_speed_p999_radps: quantile(fastest, 0.999),
        passed: !fell && holds_speed(cell.speed_mps, speed),
    })
}

/// Every `cells` × `engines` × draw, on `workers` threads; `done` hears of each as it ends.
/// Results come back in cell order, engine by engine, draw by draw.
pub fn run_all(
    cells: &[(Cell, u32)],
    engines: &[Engine],
    base: &bound_config::Config,
    workers: usize,
    done: &(dyn Fn(&CellResult) + Sync),
) -> Result<Vec<CellResult>, crate::StackError> {
    let jobs: Vec<(&Cell, u32, Engine)> =
        cells.iter().flat_map(|(c, d)| engines.iter().map(move |&e| (c, *d, e))).collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new((0..jobs.len()).map(|_| None).collect::<Vec<_>>());
    std::thread::scope(|s| {
        for _ in 0..workers.max(1) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(&(cell, draw, engine)) = jobs.get(k) else { break };
                let r = run_cell(cell, engine, base, draw);
                if let Ok(r) = &r {
                    done(r);
                }
                results.lock().expect("no worker panics holding it")[k] = Some(r);
            });
        }
    });
    results.into_inner().expect("workers done").into_iter().map(|r| r.expect("every job ran")).collect()
}

/// The suite's summary: every cell's result and the counts.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub conditions: String,
    pub engines: Vec<String>,
    pub draws: u32,
    pub speed_tolerance: f64,
    pub speed_tolerance_floor_mps: f64,
    pub passed: usize,
    pub total: usize,
    pub cells: Vec<CellResult>,
}

impl Summary {
    pub fn new(conditions: &str, engines: &[Engine], draws: u32, cells: Vec<CellResult>) -> Summary {
        Summary {
            conditions: conditions.into(),
            engines: engines.iter().map(|e| e.name().to_string()).collect(),
            draws,
            speed_tolerance: SPEED_TOLERANCE,
            speed_tolerance_floor_mps: SPEED_TOLERANCE_FLOOR_MPS,
            passed: cells.iter().filter(|c| c.passed).count(),
            total: cells.len(),
            cells,
        }
    }

    /// One row per cell (and draw), one column per engine: pass or fail, the speed held,
    /// the yaw rate where it turns, the joints' p99.9.
    pub fn markdown(&self) -> String {
        let mut md = format!(
            "# Robustness suite ({} conditions)\n\n{} of {} runs pass (no fall, speed within {:.0} % or {:.1} m/s).\n\n| cell | draw |",
            self.conditions,
            self.passed,
            self.total,
            100.0 * self.speed_tolerance,
            self.speed_tolerance_floor_mps
        );
        for e in &self.engines {
            md.push_str(&format!(" {e} |"));
        }
        md.push_str("\n|---|---|");
        md.push_str(&"---|".repeat(self.engines.len()));
        md.push('\n');
        for (name, draw) in self.rows() {
            md.push_str(&format!("| {name} | {draw} |"));
            for e in &self.engines {
                md.push_str(&format!(" {} |", self.result(name, draw, e).map_or("-".into(), cell_text)));
            }
            md.push('\n');
        }
        md
    }

    /// Each cell and draw once, in run order: a row of the table and of the grid.
    pub fn rows(&self) -> Vec<(&str, u32)> {
        let mut rows: Vec<(&str, u32)> = Vec::new();
        for c in &self.cells {
            if !rows.contains(&(c.name.as_str(), c.draw)) {
                rows.push((c.name.as_str(), c.draw));
            }
        }
        rows
    }

    /// The result of cell `name`, draw `draw`, in `engine`.
    pub fn result(&self, name: &str, draw: u32, engine: &str) -> Option<&CellResult> {
        self.cells.iter().find(|c| c.name == name && c.draw == draw && c.engine == engine)
    }
}

fn cell_text(c: &CellResult) -> String {
    let verdict = if c.passed { "pass" } else { "**fail**" };
    let what = match c.fell_at_s {
        Some(t) => format!("fell at {t:.1} s"),
        None => format!("{:.2} m/s", c.speed_mps),
    };
    let yaw = if c.cmd_yaw_radps != 0.0 { format!(", {:.2} rad/s", c.yaw_rate_radps) } else { String::new() };
    format!("{verdict}: {what}{yaw}, joints {:.1} rad/s", c.joint_speed_p999_radps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_is_held_within_ten_percent_or_a_tenth_of_a_metre_per_second() {
        assert!(holds_speed(3.0, 2.75) && !holds_speed(3.0, 2.65));
        assert!(holds_speed(0.0, 0.08) && !holds_speed(0.0, -0.15));
        assert!(holds_speed(-1.0, -0.95) && !holds_speed(-1.0, 0.0));
    }

    #[test]
    fn every_cell_has_a_unique_name_and_a_config_the_defaults_accept() {
        let cells = cells(0, &PlannerConfig::defaults());
        let mut names: Vec<&str> = cells.iter().map(|c| c.name.as_str()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), cells.len(), "names repeat");
        for c in &cells {
            if let Disturbance::Config(text) = &c.disturbance {
                let cfg = bound_config::Config::defaults().overlaid(text, &c.name).unwrap();
                let sim = bound_sim::SimConfig::from_config(&cfg).unwrap();
                bound_sim::Terrain::build(&sim.terrain).unwrap_or_else(|e| panic!("{}: {e}", c.name));
            }
        }
        for g in ["command", "turn", "rough", "steps", "slope", "payload", "friction", "motor", "a1", "push"] {
            assert!(cells.iter().any(|c| c.group == g), "no {g} cell");
        }
    }

    #[test]
    fn a_step_from_rest_bounds_in_place_then_jumps() {
        let c = cells(0, &PlannerConfig::defaults()).into_iter().find(|c| c.name == "step 0 -> 3 m/s").unwrap();
        let sc = c.scenario(0.001, 0);
        let before = sc.user(((STAND_S + IN_PLACE_S) / 0.001) as i64 - 1);
        let after = sc.user(((STAND_S + IN_PLACE_S) / 0.001) as i64 + 1);
        assert_eq!((before.mode, before.vx_mps), (UserCommand::MODE_BOUND, 0.0));
        assert_eq!(after.vx_mps, 3.0);
    }
}
