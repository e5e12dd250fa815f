//! The loop: state in, command and estimate out, a plan when scheduled, one physics step.

use crate::loss::Loss;
use bound_model::Robot;
use bound_planner::{PlanSchedule, Planner, PlannerConfig};
use bound_sim::{Sim, SimConfig};
use bound_types::bound::{A1Command, A1State, LegPlan, SimTruth, StateEstimate, UserCommand};
use bound_types::channels;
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
    /// Messages lost between the processes (none by default).
    loss: Option<Loss>,
    /// What each side last heard, for when a message is lost.
    last_command: A1Command,
    last_estimate: StateEstimate,
    user_at_wbc: UserCommand,
    user_at_planner: UserCommand,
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
        let cfg = engine.in_config(bound_config::Config::defaults(), "a1_in").expect("the engine key exists");
        Stack::from_config(&cfg, &Robot::a1()).expect("the bundled configuration runs")
    }

    pub fn new(sim: Sim, wbc: Wbc, planner: Planner, schedule: PlanSchedule) -> Stack {
        let state = sim.state();
        let damping = UserCommand { mode: UserCommand::MODE_DAMPING, ..Default::default() };
        Stack {
            sim,
            wbc,
            planner,
            schedule,
            state,
            plan: None,
            loss: None,
            // What the robot does before any command comes (as the sim process).
            last_command: A1Command { mode: A1Command::MODE_DAMPING, ..Default::default() },
            last_estimate: StateEstimate::default(),
            user_at_wbc: damping.clone(),
            user_at_planner: damping,
        }
    }

    /// This stack losing messages between its processes as `loss` says (see [`crate::Loss`]).
    pub fn with_loss(mut self, loss: Loss) -> Stack {
        self.loss = Some(loss);
        self
    }

    /// Messages lost so far, per channel (empty without a [`Loss`]).
    pub fn lost(&self) -> std::collections::BTreeMap<String, u64> {
        self.loss.as_ref().map(Loss::lost_per_channel).unwrap_or_default()
    }

    /// Whether the next message on `channel` is lost.
    fn lose(&mut self, channel: &str) -> bool {
        self.loss.as_mut().is_some_and(|l| l.lost(channel))
    }

    /// The state the next tick answers.
    pub fn state(&self) -> &A1State {
        &self.state
    }

    /// The plan wbc tracks now.
    pub fn plan(&self) -> Option<&LegPlan> {
        self.plan.as_ref()
    }

    /// One tick under the operator's `user` command (without a [`Loss`], nothing is lost
    /// and every process hears everything of this tick).
    pub fn step(&mut self, user: &UserCommand) -> Tick {
        let state = std::mem::take(&mut self.state);
        // Each message draws once, in the order its publisher sends it (as over the bus).
        if !self.lose(channels::USER_COMMAND) {
            self.user_at_wbc = user.clone();
            self.user_at_planner = user.clone();
        }
        let mut plan = None;
        // Lost, wbc never hears this state: it answers nothing, the robot keeps the last command.
        if !self.lose(channels::A1_STATE) {
            let (command, estimate) = self.wbc.step(&state, self.plan.as_ref(), &self.user_at_wbc);
            if !self.lose(channels::A1_COMMAND) {
                self.last_command = command;
            }
            let estimate_lost = self.lose(channels::STATE_ESTIMATE);
            if self.schedule.plans_at(estimate.tick) && !estimate_lost {
                let p = self.planner.step(&estimate, &self.user_at_planner);
                if !self.lose(channels::LEG_PLAN) {
                    self.plan = Some(p.clone());
                }
                plan = Some(p);
            }
            self.last_estimate = estimate;
        }
        let truth = self.sim.truth();
        let command = self.last_command.clone();
        self.state = self.sim.step(&command);
        Tick { user: user.clone(), state, command, estimate: self.last_estimate.clone(), plan, truth }
    }

    /// Starts again from the sim's state now (after a reset of the sim), keeping
    /// wbc and the planner as they are (they see the state source jump).
    pub fn resync(&mut self) {
        self.state = self.sim.state();
    }
}
