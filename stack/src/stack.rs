//! The loop: state in, command and estimate out, a plan when scheduled, one physics step.

use bound_model::Robot;
use bound_planner::{PlanSchedule, Planner, PlannerConfig};
use bound_sim::{Sim, SimConfig};
use bound_types::bound::{A1Command, A1State, LegPlan, SimTruth, StateEstimate, UserCommand};
use bound_wbc::{Wbc, WbcConfig};

#[derive(Debug, thiserror::Error)]
pub enum StackError {
    #[error(transparent)]
    Config(#[from] bound_config::ConfigError),
    #[error(transparent)]
    Sim(#[from] bound_sim::SimError),
}

/// What one tick of the stack did.
#[derive(Debug, Clone)]
pub struct Tick {
    /// The operator's command of this tick.
    pub user: UserCommand,
    /// The state the tick answered.
    pub state: A1State,
    pub command: A1Command,
    pub estimate: StateEstimate,
    /// The plan made at this tick, when the schedule has one.
    pub plan: Option<LegPlan>,
    /// The truth at the answered state.
    pub truth: SimTruth,
}

/// Sim, wbc and planner stepped together (see the crate docs).
pub struct Stack {
    pub sim: Sim,
    pub wbc: Wbc,
    pub planner: Planner,
    schedule: PlanSchedule,
    state: A1State,
    plan: Option<LegPlan>,
}

impl Stack {
    /// The stack of `cfg` (engine, gains, rates) on `robot`.
    pub fn from_config(cfg: &bound_config::Config, robot: &Robot) -> Result<Stack, StackError> {
        let sim = Sim::new(SimConfig::from_config(cfg)?, robot.clone())?;
        let wbc = Wbc::new(WbcConfig::from_config(cfg)?, robot.clone());
        let planner = Planner::new(PlannerConfig::from_config(cfg)?, robot);
        Ok(Stack::new(sim, wbc, planner, PlanSchedule::from_config(cfg)?))
    }

    /// The defaults on the bundled A1, in `engine`.
    pub fn a1_in(engine: bound_sim::Engine) -> Stack {
        let cfg = bound_config::Config::defaults()
            .overlaid(&format!("[sim]\nengine = \"{}\"\n", engine.name()), "a1_in")
            .expect("the engine key exists");
        Stack::from_config(&cfg, &Robot::a1()).expect("the bundled configuration runs")
    }

    pub fn new(sim: Sim, wbc: Wbc, planner: Planner, schedule: PlanSchedule) -> Stack {
        let state = sim.state();
        Stack { sim, wbc, planner, schedule, state, plan: None }
    }

    /// The state the next tick answers.
    pub fn state(&self) -> &A1State {
        &self.state
    }

    /// The plan wbc tracks now.
    pub fn plan(&self) -> Option<&LegPlan> {
        self.plan.as_ref()
    }

    /// One tick under the operator's `user` command.
    pub fn step(&mut self, user: &UserCommand) -> Tick {
        let state = std::mem::take(&mut self.state);
        let (command, estimate) = self.wbc.step(&state, self.plan.as_ref(), user);
        let plan = self.schedule.plans_at(estimate.tick).then(|| self.planner.step(&estimate, user));
        if let Some(p) = &plan {
            self.plan = Some(p.clone());
        }
        let truth = self.sim.truth();
        self.state = self.sim.step(&command);
        Tick { user: user.clone(), state, command, estimate, plan, truth }
    }

    /// Starts again from the sim's state now (after a reset of the sim), keeping
    /// wbc and the planner as they are (they see the state source jump).
    pub fn resync(&mut self) {
        self.state = self.sim.state();
    }
}
