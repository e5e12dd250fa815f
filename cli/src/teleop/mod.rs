//! `bound teleop`: drive the robot from the keyboard, in the terminal (over ssh
//! and in tmux), with live telemetry.
//!
//! [`Teleop`] is the operator's intent, changed by keys ([`Teleop::key`]) and
//! sent as `USER_COMMAND` at a steady rate ([`SEND_PERIOD`]), so a process that
//! joins late, or a lost datagram, is caught up within one period. The screen
//! ([`tui`]) shows what was asked, what the robot does (`STATE_ESTIMATE`) and
//! each process's health (`BOUND_STATUS`).
//!
//! Keys: space or `x` damping (the e-stop), `s` stand, `b` bound; `1` `2` `3`
//! CoM, LIP, SLIP; up/`w` and down/`z` speed ±0.1 m/s, `0` speed 0; `q` or Esc
//! quits, sending stand first if the robot was asked to bound. (No yaw or
//! height keys: the planner does not use `yaw_rate_radps` or `body_height_m`
//! yet, and a key that does nothing would mislead.)

pub mod tui;

use bound_types::bound::UserCommand;
use std::time::Duration;

/// How often the command is sent, whether or not a key was pressed.
pub const SEND_PERIOD: Duration = Duration::from_millis(50);
/// One press of the speed keys, m/s.
const SPEED_STEP_MPS: f32 = 0.1;

/// What a key did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Changed,
    Quit,
    Ignored,
}

/// The operator's intent.
#[derive(Debug, Clone, PartialEq)]
pub struct Teleop {
    pub mode: i8,
    pub template_id: i8,
    pub vx_mps: f32,
    /// `[planner] max_speed_mps`.
    pub max_speed_mps: f32,
}

impl Teleop {
    /// Damping, SLIP, still.
    pub fn new(max_speed_mps: f32) -> Teleop {
        Teleop { mode: UserCommand::MODE_DAMPING, template_id: UserCommand::TEMPLATE_SLIP, vx_mps: 0.0, max_speed_mps }
    }

    /// Applies one key (a character, or an arrow as `↑ ↓ ← →`).
    pub fn key(&mut self, k: char) -> Action {
        match k {
            ' ' | 'x' => {
                self.mode = UserCommand::MODE_DAMPING;
                self.vx_mps = 0.0;
            }
            's' => self.mode = UserCommand::MODE_STAND,
            'b' => self.mode = UserCommand::MODE_BOUND,
            '1' => self.template_id = UserCommand::TEMPLATE_COM,
            '2' => self.template_id = UserCommand::TEMPLATE_LIP,
            '3' => self.template_id = UserCommand::TEMPLATE_SLIP,
            'w' | '↑' => self.vx_mps = (self.vx_mps + SPEED_STEP_MPS).min(self.max_speed_mps),
            'z' | '↓' => self.vx_mps = (self.vx_mps - SPEED_STEP_MPS).max(0.0),
            '0' => self.vx_mps = 0.0,
            'q' => return Action::Quit,
            _ => return Action::Ignored,
        }
        // Speeds are rounded to the step, so repeated presses do not drift.
        self.vx_mps = ((self.vx_mps / SPEED_STEP_MPS).round() * SPEED_STEP_MPS).min(self.max_speed_mps);
        Action::Changed
    }

    /// The command to send now.
    pub fn command(&self, utime: i64) -> UserCommand {
        UserCommand { utime, mode: self.mode, template_id: self.template_id, vx_mps: self.vx_mps, ..Default::default() }
    }

    pub fn mode_name(&self) -> &'static str {
        match self.mode {
            UserCommand::MODE_DAMPING => "damping",
            UserCommand::MODE_STAND => "stand",
            _ => "bound",
        }
    }

    pub fn template_name(&self) -> &'static str {
        match self.template_id {
            UserCommand::TEMPLATE_COM => "CoM",
            UserCommand::TEMPLATE_LIP => "LIP",
            _ => "SLIP",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_drive_the_command() {
        let mut t = Teleop::new(6.0);
        assert_eq!(t.command(0).mode, UserCommand::MODE_DAMPING, "it starts damping");
        t.key('s');
        t.key('b');
        for _ in 0..20 {
            t.key('w');
        }
        let c = t.command(7);
        assert_eq!((c.mode, c.template_id, c.utime), (UserCommand::MODE_BOUND, UserCommand::TEMPLATE_SLIP, 7));
        assert!((c.vx_mps - 2.0).abs() < 1e-6, "{}", c.vx_mps);
        t.key('2');
        assert_eq!(t.command(0).template_id, UserCommand::TEMPLATE_LIP);
        t.key('z');
        assert!((t.vx_mps - 1.9).abs() < 1e-6);
        t.key(' ');
        let c = t.command(0);
        assert_eq!((c.mode, c.vx_mps), (UserCommand::MODE_DAMPING, 0.0), "the e-stop also zeroes the speed");
        assert_eq!(t.key('q'), Action::Quit);
        assert_eq!(t.key('?'), Action::Ignored);
    }

    #[test]
    fn the_speed_stays_in_range() {
        let mut t = Teleop::new(2.5);
        for _ in 0..100 {
            t.key('w');
        }
        assert_eq!(t.vx_mps, 2.5);
        for _ in 0..100 {
            t.key('z');
        }
        assert_eq!(t.vx_mps, 0.0);
    }
}
