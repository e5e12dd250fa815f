//! Lost messages between the stack's processes, seeded.
//!
//! In the running system each hop is a multicast datagram that can be lost.
//! [`Loss`] drops each hop of a tick with its own probability, from a seeded
//! generator, so a lossy run repeats exactly. What a loss means is what the
//! processes do in real time when a message does not come:
//! - a state lost on the way to wbc: wbc does not answer that tick; the robot
//!   (the sim) keeps acting on the last command, the planner gets no estimate;
//! - a command lost on the way to the robot: the robot keeps the last one;
//! - an estimate lost on the way to the planner: no plan that tick;
//! - a plan lost on the way to wbc: wbc goes on with the last plan (until it
//!   is too old: `[wbc] plan_stale_ms`);
//! - a user command lost: each process keeps the last one it heard.

/// Loss probability of each hop, 0..1, and the seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loss {
    pub state: f64,
    pub command: f64,
    pub estimate: f64,
    pub plan: f64,
    pub user: f64,
    pub seed: u64,
}

impl Loss {
    /// Every hop lost with probability `p`.
    pub fn every_channel(p: f64, seed: u64) -> Loss {
        Loss { state: p, command: p, estimate: p, plan: p, user: p, seed }
    }
}

/// Counts of what was lost.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Lost {
    pub states: u64,
    pub commands: u64,
    pub estimates: u64,
    pub plans: u64,
    pub user_commands: u64,
}

/// A seeded coin for each hop (splitmix64: small, fast, and the same everywhere).
#[derive(Debug, Clone)]
pub(crate) struct Coin {
    state: u64,
}

impl Coin {
    pub(crate) fn new(seed: u64) -> Coin {
        Coin { state: seed }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// True with probability `p`.
    pub(crate) fn lost(&mut self, p: f64) -> bool {
        p > 0.0 && (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_coin_is_seeded_and_fair() {
        let (mut a, mut b) = (Coin::new(5), Coin::new(5));
        let n = 100_000;
        let hits = (0..n).filter(|_| a.lost(0.1)).count();
        assert!((hits as f64 / n as f64 - 0.1).abs() < 0.005, "{hits} of {n}");
        let mut a = Coin::new(5);
        assert!((0..1000).all(|_| a.lost(0.3) == b.lost(0.3)), "the same seed, the same losses");
        assert!(!(0..1000).any(|_| a.lost(0.0)));
    }
}
