//! The ground a run has been over, as a side-view profile: what `bound view` and
//! `gait.gif` draw under the robot instead of a flat line.
//!
//! Nothing outside the simulator knows the terrain, so the profile is learnt from
//! SIM_TRUTH as it comes: the terrain's height under the trunk (`ground_z_m`, exact, where
//! a foot's contact would be off by its penetration). Heights are kept in bins of
//! [`BIN_M`] along world x, the newest sample of a bin winning; what lies ahead of the
//! robot is drawn once it has been there (a whole log's profile is known from its start).

use bound_bus::log::LogReader;
use bound_types::bound::SimTruth;
use bound_types::channels;
use lcm_codec::Message;
use std::collections::BTreeMap;
use std::path::Path;

/// Width of one bin of the profile along world x, m.
pub const BIN_M: f64 = 0.02;

/// Ground heights along world x, m.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GroundProfile {
    /// Bin index (x / BIN_M, rounded) to the ground's height there, m.
    bins: BTreeMap<i64, f64>,
}

impl GroundProfile {
    /// The ground at `x_m` is `z_m` high.
    pub fn add(&mut self, x_m: f64, z_m: f64) {
        if x_m.is_finite() && z_m.is_finite() {
            self.bins.insert((x_m / BIN_M).round() as i64, z_m);
        }
    }

    /// What one SIM_TRUTH says of the ground: its height under the trunk.
    pub fn add_truth(&mut self, t: &SimTruth) {
        self.add(t.p_world_m[0], t.ground_z_m);
    }

    /// The ground of a whole LCM log, from its SIM_TRUTH (empty without a sim; a message
    /// that does not decode is skipped).
    pub fn from_log(log: &Path) -> std::io::Result<GroundProfile> {
        let mut g = GroundProfile::default();
        for ev in LogReader::open(log)? {
            let ev = ev.map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()))?;
            if ev.channel == channels::SIM_TRUTH {
                if let Ok(t) = SimTruth::decode(&ev.data) {
                    g.add_truth(&t);
                }
            }
        }
        Ok(g)
    }

    /// Whether anything but flat ground (height 0) has been seen.
    pub fn is_flat(&self) -> bool {
        self.bins.values().all(|&z| z.abs() < FLAT_M)
    }

    /// The profile from `from_m` to `to_m` along x, as drawn: (x, z) points in x order, m,
    /// one a bin seen between, and at each end the nearest height seen carried out to it.
    /// Empty when nothing has been seen.
    pub fn between(&self, from_m: f64, to_m: f64) -> Vec<[f32; 2]> {
        let (lo, hi) = ((from_m / BIN_M).floor() as i64, (to_m / BIN_M).ceil() as i64);
        let inside: Vec<[f32; 2]> =
            self.bins.range(lo..=hi).map(|(&k, &z)| [(k as f64 * BIN_M) as f32, z as f32]).collect();
        let before = self.bins.range(..lo).next_back().map(|(_, &z)| z as f32);
        let after = self.bins.range(hi + 1..).next().map(|(_, &z)| z as f32);
        let first = before.or(inside.first().map(|p| p[1])).or(after);
        let last = after.or(inside.last().map(|p| p[1])).or(before);
        let (Some(first), Some(last)) = (first, last) else {
            return Vec::new();
        };
        let mut out = vec![[from_m as f32, first]];
        out.extend(inside);
        out.push([to_m as f32, last]);
        out
    }
}

/// Heights within this of 0 count as flat ground, m (a foot's centre is measured, and a
/// sphere on a box rolls a little).
const FLAT_M: f64 = 0.003;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_profile_keeps_the_heights_seen_in_x_order_the_newest_winning() {
        let mut g = GroundProfile::default();
        assert!(g.is_flat() && g.between(-1.0, 1.0).is_empty());
        g.add(0.50, 0.05);
        g.add(0.10, 0.0);
        g.add(0.505, 0.04);
        g.add(f64::NAN, 1.0);
        assert_eq!(g.between(0.0, 1.0), vec![[0.0, 0.0], [0.1, 0.0], [0.5, 0.04], [1.0, 0.04]]);
        // Past what was seen, the nearest height is carried out to the ends.
        assert_eq!(g.between(0.2, 0.4), vec![[0.2, 0.0], [0.4, 0.04]]);
        assert_eq!(g.between(2.0, 3.0), vec![[2.0, 0.04], [3.0, 0.04]]);
        assert!(!g.is_flat());
    }

    #[test]
    fn a_truth_gives_the_ground_under_the_trunk() {
        let mut g = GroundProfile::default();
        g.add_truth(&SimTruth { p_world_m: [1.0, 0.0, 0.3], ground_z_m: 0.03, ..Default::default() });
        assert_eq!(g.between(0.9, 1.1), vec![[0.9, 0.03], [1.0, 0.03], [1.1, 0.03]]);
    }
}
