//! Whether a stance foot still carries load: a foot that has pressed on the ground in this
//! stance and then reads below its contact threshold for a while has left the ground before
//! its scheduled lift-off. Driving that leg with the plan's stance force only swings it
//! through the air (`[wbc] unloaded_stance_ms`).

/// One leg's load over its current stance.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoadWatch {
    /// The foot read at or over its threshold at least once in this stance.
    loaded: bool,
    /// Ticks in a row below the threshold since it was loaded.
    unloaded_ticks: u32,
}

impl LoadWatch {
    /// A new stance (or a swing): nothing seen yet.
    pub fn reset(&mut self) {
        *self = LoadWatch::default();
    }

    /// One stance tick's foot force against the threshold (raw sensor units); returns for how
    /// many ticks in a row the foot has been unloaded after carrying load (0 while loaded, or
    /// before the first load: a foot landing late is not unloaded).
    pub fn observe(&mut self, force_raw: f64, threshold_raw: f64) -> u32 {
        if force_raw >= threshold_raw {
            self.loaded = true;
            self.unloaded_ticks = 0;
        } else if self.loaded {
            self.unloaded_ticks = self.unloaded_ticks.saturating_add(1);
        }
        self.unloaded_ticks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_foot_is_unloaded_only_after_it_carried_load() {
        let mut w = LoadWatch::default();
        // Landing late: no load yet, never unloaded.
        assert_eq!(w.observe(0.0, 10.0), 0);
        assert_eq!(w.observe(9.9, 10.0), 0);
        // Loaded, then off the ground: counts up; a new load starts the count again.
        assert_eq!(w.observe(10.0, 10.0), 0);
        assert_eq!(w.observe(2.0, 10.0), 1);
        assert_eq!(w.observe(0.0, 10.0), 2);
        assert_eq!(w.observe(50.0, 10.0), 0);
        assert_eq!(w.observe(0.0, 10.0), 1);
        w.reset();
        assert_eq!(w.observe(0.0, 10.0), 0);
    }
}
