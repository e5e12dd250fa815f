//! `bound teleop`: drive the robot from the keyboard or a gamepad, in the
//! terminal (over ssh and in tmux), with live telemetry.
//!
//! [`Teleop`] is the operator's intent, changed by keys ([`Teleop::key`]) or
//! gamepad events ([`gamepad::Layout::apply`]) and sent as `USER_COMMAND` at a
//! steady rate (`[teleop] send_period_ms`), so a process that joins late, or a
//! lost datagram, is caught up within one period. Every command carries the
//! deadman (`[teleop] deadman_ms`): if they stop coming (teleop killed, ssh
//! cut, the network gone), wbc and the planner stand the robot, or damp it on
//! the real robot (planner/src/deadman.rs). The screen ([`tui`]) shows what
//! was asked, what the robot does (`STATE_ESTIMATE`) and each process's
//! health (`BOUND_STATUS`).
//!
//! Keys: space or `x` damping (the e-stop), `s` stand, `b` bound; `1` `2` `3`
//! CoM, LIP, SLIP (`t` the next one); up/`w` and down/`z` speed, `0` speed 0;
//! left/`a` and right/`d` yaw rate (left turns left), `r` and `f` standing
//! height up and down; `q` or Esc quits, sending stand first if the robot was
//! asked to bound.

pub mod gamepad;
pub mod tui;

use bound_types::bound::UserCommand;
use serde::Deserialize;
use std::time::Duration;

/// `[teleop]` of config/bound.toml (its gamepad layout aside).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TeleopConfig {
    pub send_period_ms: u64,
    pub deadman_ms: i32,
    pub speed_step_mps: f32,
    pub yaw_step_radps: f32,
    pub height_step_m: f32,
    pub max_yaw_rate_radps: f32,
    pub gamepad: gamepad::Layout,
}

impl TeleopConfig {
    pub fn from_config(c: &bound_config::Config) -> anyhow::Result<TeleopConfig> {
        let t: TeleopConfig = c.section("teleop")?;
        anyhow::ensure!(t.send_period_ms > 0, "[teleop] send_period_ms must be > 0");
        anyhow::ensure!(
            i64::from(t.deadman_ms) > 2 * t.send_period_ms as i64,
            "[teleop] deadman_ms ({}) must be more than two send periods ({} ms), or one lost datagram stops the robot",
            t.deadman_ms,
            t.send_period_ms
        );
        Ok(t)
    }

    pub fn send_period(&self) -> Duration {
        Duration::from_millis(self.send_period_ms)
    }
}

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
    pub yaw_rate_radps: f32,
    /// The standing hip height asked for, m; 0: the stand pose's own.
    pub body_height_m: f32,
    cfg: TeleopConfig,
    /// `[planner] max_speed_mps`.
    max_speed_mps: f32,
    /// `[planner] body_height_range_m`.
    height_range_m: [f32; 2],
    /// The stand pose's hip height (the model's), m: where the height keys start from.
    stand_height_m: f32,
}

impl Teleop {
    /// Damping, SLIP, still, from the bundled config.
    pub fn from_config(c: &bound_config::Config, stand_height_m: f64) -> anyhow::Result<Teleop> {
        let planner = bound_planner::PlannerConfig::from_config(c)?;
        let cfg = TeleopConfig::from_config(c)?;
        anyhow::ensure!(
            f64::from(cfg.max_yaw_rate_radps) <= planner.max_yaw_rate_radps,
            "[teleop] max_yaw_rate_radps must be within [planner] max_yaw_rate_radps ({})",
            planner.max_yaw_rate_radps
        );
        Ok(Teleop {
            mode: UserCommand::MODE_DAMPING,
            template_id: UserCommand::TEMPLATE_SLIP,
            vx_mps: 0.0,
            yaw_rate_radps: 0.0,
            body_height_m: 0.0,
            cfg,
            max_speed_mps: planner.max_speed_mps as f32,
            height_range_m: planner.body_height_range_m.map(|h| h as f32),
            stand_height_m: stand_height_m as f32,
        })
    }

    pub fn config(&self) -> &TeleopConfig {
        &self.cfg
    }

    /// Applies one key (a character, or an arrow as `↑ ↓ ← →`).
    pub fn key(&mut self, k: char) -> Action {
        let (dv, dw, dh) = (self.cfg.speed_step_mps, self.cfg.yaw_step_radps, self.cfg.height_step_m);
        match k {
            ' ' | 'x' => {
                self.mode = UserCommand::MODE_DAMPING;
                self.vx_mps = 0.0;
                self.yaw_rate_radps = 0.0;
            }
            's' => self.mode = UserCommand::MODE_STAND,
            'b' => self.mode = UserCommand::MODE_BOUND,
            '1' => self.template_id = UserCommand::TEMPLATE_COM,
            '2' => self.template_id = UserCommand::TEMPLATE_LIP,
            '3' => self.template_id = UserCommand::TEMPLATE_SLIP,
            't' => self.template_id = (self.template_id + 1) % 3,
            'w' | '↑' => return self.set_speed(stepped(self.vx_mps + dv, dv)),
            'z' | '↓' => return self.set_speed(stepped(self.vx_mps - dv, dv)),
            '0' => return self.set_speed(0.0),
            'a' | '←' => return self.set_yaw_rate(stepped(self.yaw_rate_radps + dw, dw)),
            'd' | '→' => return self.set_yaw_rate(stepped(self.yaw_rate_radps - dw, dw)),
            'r' => return self.set_height(stepped(self.height_or_stand() + dh, dh)),
            'f' => return self.set_height(stepped(self.height_or_stand() - dh, dh)),
            'q' => return Action::Quit,
            _ => return Action::Ignored,
        }
        Action::Changed
    }

    /// Asks for this forward speed (never backwards, at most `[planner] max_speed_mps`).
    pub fn set_speed(&mut self, vx_mps: f32) -> Action {
        self.vx_mps = vx_mps.clamp(0.0, self.max_speed_mps);
        Action::Changed
    }

    /// Asks for this yaw rate (within `[teleop] max_yaw_rate_radps`).
    pub fn set_yaw_rate(&mut self, radps: f32) -> Action {
        let max = self.cfg.max_yaw_rate_radps;
        self.yaw_rate_radps = radps.clamp(-max, max);
        Action::Changed
    }

    fn height_or_stand(&self) -> f32 {
        if self.body_height_m > 0.0 {
            self.body_height_m
        } else {
            self.stand_height_m
        }
    }

    /// Asks for this standing hip height (within `[planner] body_height_range_m`).
    fn set_height(&mut self, m: f32) -> Action {
        self.body_height_m = m.clamp(self.height_range_m[0], self.height_range_m[1]);
        Action::Changed
    }

    /// The command to send now.
    pub fn command(&self, utime: i64) -> UserCommand {
        UserCommand {
            utime,
            mode: self.mode,
            template_id: self.template_id,
            vx_mps: self.vx_mps,
            yaw_rate_radps: self.yaw_rate_radps,
            body_height_m: self.body_height_m,
            deadman_ms: self.cfg.deadman_ms,
            ..Default::default()
        }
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

    /// The standing height as shown, m.
    pub fn height_shown_m(&self) -> f32 {
        self.height_or_stand()
    }
}

/// `v` rounded to a whole number of `step`s, so repeated presses do not drift.
fn stepped(v: f32, step: f32) -> f32 {
    (v / step).round() * step
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A teleop with the bundled config, but this top speed.
    pub(crate) fn teleop(max_speed_mps: f32) -> Teleop {
        let mut t = Teleop::from_config(&bound_config::Config::defaults(), 0.34).unwrap();
        t.max_speed_mps = max_speed_mps;
        t
    }

    #[test]
    fn keys_drive_the_command() {
        let mut t = teleop(6.0);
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
        assert_eq!(c.deadman_ms, 300, "every command carries the deadman ([teleop] deadman_ms)");
        assert_eq!(t.key('q'), Action::Quit);
        assert_eq!(t.key('?'), Action::Ignored);
    }

    #[test]
    fn yaw_and_height_keys_step_within_their_ranges() {
        let mut t = teleop(6.0);
        t.key('a');
        t.key('←');
        assert!((t.command(0).yaw_rate_radps - 0.2).abs() < 1e-6, "left turns left (positive)");
        for _ in 0..50 {
            t.key('d');
        }
        assert_eq!(t.yaw_rate_radps, -1.0, "[teleop] max_yaw_rate_radps");
        assert_eq!(t.command(0).body_height_m, 0.0, "the stand pose's own height until asked");
        t.key('r');
        assert!((t.command(0).body_height_m - 0.36).abs() < 1e-6, "{}", t.body_height_m);
        for _ in 0..50 {
            t.key('f');
        }
        assert_eq!(t.body_height_m, 0.2, "[planner] body_height_range_m");
        t.key(' ');
        assert_eq!(t.yaw_rate_radps, 0.0, "the e-stop also stops the turn");
    }

    #[test]
    fn a_deadman_shorter_than_two_send_periods_is_refused() {
        let c = bound_config::Config::with_overrides("[teleop]\ndeadman_ms = 90\n", "test").unwrap();
        let e = TeleopConfig::from_config(&c).unwrap_err().to_string();
        assert!(e.contains("deadman_ms (90) must be more than two send periods"), "{e}");
    }

    #[test]
    fn the_speed_stays_in_range() {
        let mut t = teleop(2.5);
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
