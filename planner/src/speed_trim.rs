//! An outer loop on the forward speed (ours; the authors have none).
//!
//! The templates drive the hip at the commanded speed, and the body PD pulls the CoM toward
//! that target only in stance. Whatever a stride loses that the stance does not make up
//! (touchdown impacts, a trunk pitched less nose-up than the authors', a stance shortened by
//! [`crate::gait`]) leaves the robot running below its command by a steady error.
//! [`SpeedTrim`] integrates the error of the stride-averaged speed and adds it to the speed
//! the templates and footholds are given, within `speed_trim_max_mps` of the command: an
//! integral term over the proportional one of the body PD. The command is averaged the same
//! way as the speed before the two are compared, so that a ramp the robot follows (the average
//! lagging it by a stride) does not read as a loss and wind the trim up into an overshoot.

/// The speed loop's state: the stride-averaged forward speed and the trim added to the command.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedTrim {
    /// Integral gain, 1/s: how fast the trim grows per m/s of error; 0 turns the loop off.
    pub gain_per_s: f64,
    /// The largest trim, m/s, either way.
    pub max_mps: f64,
    /// The averaging time constant of the measured speed, s (one stride: the bound's speed
    /// ripples at the stride frequency).
    pub average_s: f64,
    /// Below this commanded speed the trim decays to zero instead of integrating, m/s.
    pub min_command_mps: f64,
    average_mps: Option<f64>,
    average_command_mps: Option<f64>,
    trim_mps: f64,
}

impl SpeedTrim {
    pub fn new(gain_per_s: f64, max_mps: f64, average_s: f64, min_command_mps: f64) -> Self {
        Self {
            gain_per_s,
            max_mps,
            average_s,
            min_command_mps,
            average_mps: None,
            average_command_mps: None,
            trim_mps: 0.0,
        }
    }

    /// Forgets the averaged speed and the trim (a gait starting over, standing).
    pub fn reset(&mut self) {
        self.average_mps = None;
        self.average_command_mps = None;
        self.trim_mps = 0.0;
    }

    /// The stride-averaged forward speed, m/s (None before the first step or with the loop off).
    pub fn average_mps(&self) -> Option<f64> {
        self.average_mps
    }

    /// The trim now, m/s.
    pub fn trim_mps(&self) -> f64 {
        self.trim_mps
    }

    /// One step of `dt_s`: averages `measured_mps`, integrates the command's error, and
    /// returns the speed to give the templates, `command_mps + trim`, m/s.
    pub fn step(&mut self, command_mps: f64, measured_mps: f64, dt_s: f64) -> f64 {
        if self.gain_per_s <= 0.0 || !measured_mps.is_finite() || !command_mps.is_finite() {
            return command_mps;
        }
        let dt_s = dt_s.max(0.0);
        let blend = (dt_s / self.average_s.max(dt_s)).min(1.0);
        let average = follow(&mut self.average_mps, measured_mps, blend);
        let average_command = follow(&mut self.average_command_mps, command_mps, blend);
        if command_mps.abs() < self.min_command_mps {
            // Slowing down to a stop: let the trim go rather than hold it.
            self.trim_mps *= 1.0 - blend;
        } else {
            self.trim_mps += self.gain_per_s * (average_command - average) * dt_s;
        }
        self.trim_mps = self.trim_mps.clamp(-self.max_mps, self.max_mps);
        command_mps + self.trim_mps
    }
}

/// One step of a first-order average toward `value` (`blend`: dt over the time constant); the
/// first value starts it.
fn follow(average: &mut Option<f64>, value: f64, blend: f64) -> f64 {
    let next = match *average {
        None => value,
        Some(a) => a + blend * (value - a),
    };
    *average = Some(next);
    next
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT_S: f64 = 0.002;

    /// A robot whose speed follows what it is given with a 0.3 s lag and falls short by `loss`.
    fn run(trim: &mut SpeedTrim, command: f64, loss_mps: f64, seconds: f64) -> f64 {
        let mut v = 0.0;
        for _ in 0..(seconds / DT_S) as usize {
            let given = trim.step(command, v, DT_S);
            v += (given - loss_mps - v) * DT_S / 0.3;
        }
        v
    }

    #[test]
    fn the_trim_makes_up_a_steady_loss() {
        let mut off = SpeedTrim::new(0.0, 0.5, 0.26, 0.1);
        let short = run(&mut off, 3.0, 0.3, 20.0);
        assert!((short - 2.7).abs() < 1e-3, "no loop: the loss stays, {short}");
        let mut on = SpeedTrim::new(1.0, 0.5, 0.26, 0.1);
        let tracked = run(&mut on, 3.0, 0.3, 20.0);
        assert!((tracked - 3.0).abs() < 0.01, "the loop makes it up: {tracked}");
        assert!((on.trim_mps() - 0.3).abs() < 0.01, "by trimming 0.3 m/s: {}", on.trim_mps());
    }

    #[test]
    fn a_ramp_followed_exactly_builds_no_trim() {
        // A robot at the command at every step, the command ramping at 0.25 m/s^2 to 3 m/s: the
        // stride average lags the ramp by 0.065 m/s, which compared with the command itself
        // would wind the trim up to its bound and overshoot at the top.
        let mut on = SpeedTrim::new(0.5, 0.1, 0.26, 0.1);
        let mut largest = 0.0_f64;
        for k in 0..(12.0 / DT_S) as usize {
            let command = (0.25 * k as f64 * DT_S).min(3.0);
            on.step(command, command, DT_S);
            largest = largest.max(on.trim_mps().abs());
        }
        assert!(largest < 1e-9, "trim {largest} m/s with no loss");
    }

    #[test]
    fn the_trim_stays_within_its_bound() {
        let mut on = SpeedTrim::new(2.0, 0.2, 0.26, 0.1);
        let v = run(&mut on, 3.0, 0.5, 20.0);
        assert!((on.trim_mps() - 0.2).abs() < 1e-12, "{}", on.trim_mps());
        assert!((v - 2.7).abs() < 0.01, "a larger loss is made up only to the bound: {v}");
    }

    #[test]
    fn a_stop_lets_the_trim_go_and_a_reset_forgets_it() {
        let mut on = SpeedTrim::new(1.0, 0.5, 0.26, 0.1);
        run(&mut on, 3.0, 0.3, 20.0);
        for _ in 0..2000 {
            on.step(0.0, 0.0, DT_S);
        }
        assert!(on.trim_mps().abs() < 1e-3, "{}", on.trim_mps());
        run(&mut on, 3.0, 0.3, 5.0);
        on.reset();
        assert_eq!(on.trim_mps(), 0.0);
        assert_eq!(on.step(2.0, 1.0, DT_S), 2.0 + 1.0 * (2.0 - 1.0) * DT_S, "first step: the average is the speed");
    }

    #[test]
    fn an_off_loop_or_a_bad_speed_passes_the_command_through() {
        let mut off = SpeedTrim::new(0.0, 0.5, 0.26, 0.1);
        assert_eq!(off.step(2.5, 1.0, DT_S), 2.5);
        let mut on = SpeedTrim::new(1.0, 0.5, 0.26, 0.1);
        assert_eq!(on.step(2.5, f64::NAN, DT_S), 2.5);
        assert_eq!(on.trim_mps(), 0.0);
    }
}
