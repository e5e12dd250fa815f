//! Transport faults, injected where a message leaves a process, seeded.
//!
//! A fault spec says, per channel, how often a message is lost,
//! duplicated, delayed or overtaken:
//!
//! ```text
//! drop=0.05,seed=7                       every channel: 5 % lost
//! drop=0.05;LEG_PLAN:drop=0.2,delay_ms=3 plans: 20 % lost, the rest 3 ms late
//! A1_STATE:dup=0.01;*:reorder=0.02       states doubled 1 %; 2 % of all overtaken
//! ```
//!
//! Rules are separated by `;`; a rule is `[CHANNEL:]key=value,...` and a
//! rule without a channel (or with `*`) covers every channel but
//! `SIM_TRUTH` (the simulator's measurement, not part of the robot) and the
//! loss notices. A named rule replaces the general one for its channel.
//! Keys: `drop`, `dup`, `reorder` (probabilities 0..1), `delay_ms`,
//! `jitter_ms` (uniform extra delay 0..jitter), `reorder_ms` (how late an
//! overtaken message comes, default 2), and `seed` (global).
//!
//! Each channel draws from its own generator, seeded from the seed and the
//! channel's name, once per message in publishing order: in lockstep, where
//! the order of messages is fixed, the same spec loses the same messages.
//!
//! A lost message is announced on `<CHANNEL>_LOST` (its own bytes, so its
//! type and tick are known). Nothing reads these in real time; the lockstep
//! loops do, so a lost message means there what it means in real time (go
//! on with the last one) instead of a wait for the full lockstep timeout.
//! `bound spy` shows them, counted per channel.

use std::collections::BTreeMap;
use std::str::FromStr;
use std::time::Duration;

/// The environment variable every bound process reads its fault spec from.
pub const FAULTS_ENV: &str = "BOUND_FAULTS";
/// What a loss notice's channel adds to the channel of the lost message.
pub const LOST_SUFFIX: &str = "_LOST";
/// Channels a general rule leaves alone: the simulator's ground truth is measurement.
const EXEMPT: &[&str] = &["SIM_TRUTH"];
/// How late an overtaken message comes by default, ms.
const DEFAULT_REORDER_MS: f64 = 2.0;

/// The loss-notice channel of `channel`.
pub fn lost_channel(channel: &str) -> String {
    format!("{channel}{LOST_SUFFIX}")
}

/// What happens to one channel's messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelFaults {
    pub drop: f64,
    pub dup: f64,
    pub reorder: f64,
    pub delay_ms: f64,
    pub jitter_ms: f64,
    pub reorder_ms: f64,
}

impl Default for ChannelFaults {
    fn default() -> Self {
        ChannelFaults {
            drop: 0.0,
            dup: 0.0,
            reorder: 0.0,
            delay_ms: 0.0,
            jitter_ms: 0.0,
            reorder_ms: DEFAULT_REORDER_MS,
        }
    }
}

impl ChannelFaults {
    fn any(&self) -> bool {
        self.drop > 0.0 || self.dup > 0.0 || self.reorder > 0.0 || self.delay_ms > 0.0 || self.jitter_ms > 0.0
    }
}

/// A parsed fault spec.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultSpec {
    pub general: Option<ChannelFaults>,
    pub channels: BTreeMap<String, ChannelFaults>,
    pub seed: u64,
}

/// A spec that does not parse, with what was wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("bad fault spec '{spec}': {why} (e.g. `drop=0.05,seed=7` or `LEG_PLAN:drop=0.2;*:dup=0.01`)")]
pub struct FaultSpecError {
    pub spec: String,
    pub why: String,
}

impl FaultSpec {
    /// The spec in `$BOUND_FAULTS`, if set and not empty.
    pub fn from_env() -> Result<Option<FaultSpec>, FaultSpecError> {
        match std::env::var(FAULTS_ENV) {
            Ok(s) if !s.trim().is_empty() => s.parse().map(Some),
            _ => Ok(None),
        }
    }

    /// The faults of `channel` (none for loss notices).
    pub fn of(&self, channel: &str) -> ChannelFaults {
        if channel.ends_with(LOST_SUFFIX) {
            return ChannelFaults::default();
        }
        match self.channels.get(channel) {
            Some(c) => *c,
            None if EXEMPT.contains(&channel) => ChannelFaults::default(),
            None => self.general.unwrap_or_default(),
        }
    }

    /// Whether any message may be delayed (the publisher then needs a delay line).
    pub fn delays(&self) -> bool {
        self.general
            .iter()
            .chain(self.channels.values())
            .any(|c| c.reorder > 0.0 || c.delay_ms > 0.0 || c.jitter_ms > 0.0)
    }
}

impl FromStr for FaultSpec {
    type Err = FaultSpecError;

    fn from_str(spec: &str) -> Result<FaultSpec, FaultSpecError> {
        let bad = |why: String| FaultSpecError { spec: spec.to_string(), why };
        let mut out = FaultSpec::default();
        for rule in spec.split(';').map(str::trim).filter(|r| !r.is_empty()) {
            let (channel, body) = match rule.split_once(':') {
                Some((c, b)) => (Some(c.trim()), b),
                None => (None, rule),
            };
            let mut faults = ChannelFaults::default();
            for pair in body.split(',').map(str::trim).filter(|p| !p.is_empty()) {
                let (k, v) = pair.split_once('=').ok_or_else(|| bad(format!("'{pair}' is not key=value")))?;
                let num: f64 = v.trim().parse().map_err(|_| bad(format!("{k}={v}: not a number")))?;
                let probability = |x: f64| {
                    if (0.0..=1.0).contains(&x) {
                        Ok(x)
                    } else {
                        Err(bad(format!("{k}={v}: a probability is 0..1")))
                    }
                };
                let millis = |x: f64| {
                    if x.is_finite() && (0.0..=10_000.0).contains(&x) {
                        Ok(x)
                    } else {
                        Err(bad(format!("{k}={v}: a delay is 0..10000 ms")))
                    }
                };
                match k.trim() {
                    "drop" => faults.drop = probability(num)?,
                    "dup" => faults.dup = probability(num)?,
                    "reorder" => faults.reorder = probability(num)?,
                    "delay_ms" => faults.delay_ms = millis(num)?,
                    "jitter_ms" => faults.jitter_ms = millis(num)?,
                    "reorder_ms" => faults.reorder_ms = millis(num)?,
                    "seed" => {
                        out.seed = v.trim().parse().map_err(|_| bad(format!("seed={v}: not a whole number")))?;
                    }
                    other => {
                        return Err(bad(format!(
                            "unknown key '{other}' (known: drop, dup, reorder, delay_ms, jitter_ms, reorder_ms, seed)"
                        )))
                    }
                }
            }
            match channel {
                None | Some("*") => out.general = Some(faults),
                Some(c) if crate::wire::valid_channel(c) && !c.is_empty() => {
                    out.channels.insert(c.to_string(), faults);
                }
                Some(c) => return Err(bad(format!("'{c}' is not a channel name"))),
            }
        }
        if out.general.is_none() && out.channels.is_empty() {
            return Err(bad("no rule".into()));
        }
        Ok(out)
    }
}

/// What to do with one message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fate {
    /// Send it now, once.
    Send,
    /// Lose it.
    Drop,
    /// Send it twice.
    Duplicate,
    /// Send it this much later.
    Delay(Duration),
}

/// A seeded generator (splitmix64: small, fast, and the same everywhere).
#[derive(Debug, Clone)]
pub struct Coin {
    state: u64,
}

impl Coin {
    pub fn new(seed: u64) -> Coin {
        Coin { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// True with probability `p`.
    pub fn hit(&mut self, p: f64) -> bool {
        p > 0.0 && self.unit() < p
    }
}

/// FNV-1a of a channel name, to give each channel its own stream.
fn channel_hash(channel: &str) -> u64 {
    channel.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// Counts of what the injector did, per channel.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FaultCounts {
    pub dropped: u64,
    pub duplicated: u64,
    pub delayed: u64,
    pub reordered: u64,
}

/// Decides each message's fate from a [`FaultSpec`].
#[derive(Debug, Clone)]
pub struct Injector {
    spec: FaultSpec,
    coins: BTreeMap<String, Coin>,
    pub counts: BTreeMap<String, FaultCounts>,
}

impl Injector {
    pub fn new(spec: FaultSpec) -> Injector {
        Injector { spec, coins: BTreeMap::new(), counts: BTreeMap::new() }
    }

    pub fn spec(&self) -> &FaultSpec {
        &self.spec
    }

    /// The fate of the next message on `channel`. Every message draws the same
    /// number of times whatever befalls it, so one fault does not shift the rest.
    pub fn fate(&mut self, channel: &str) -> Fate {
        let f = self.spec.of(channel);
        if !f.any() {
            return Fate::Send;
        }
        let seed = self.spec.seed;
        let coin = self.coins.entry(channel.to_string()).or_insert_with(|| Coin::new(seed ^ channel_hash(channel)));
        let (lose, double, overtaken, jitter) = (coin.hit(f.drop), coin.hit(f.dup), coin.hit(f.reorder), coin.unit());
        let counts = self.counts.entry(channel.to_string()).or_default();
        if lose {
            counts.dropped += 1;
            return Fate::Drop;
        }
        if double {
            counts.duplicated += 1;
            return Fate::Duplicate;
        }
        let mut late_ms = f.delay_ms + jitter * f.jitter_ms;
        if overtaken {
            counts.reordered += 1;
            late_ms += f.reorder_ms;
        }
        if late_ms > 0.0 {
            counts.delayed += 1;
            return Fate::Delay(Duration::from_secs_f64(late_ms * 1e-3));
        }
        Fate::Send
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_rules_per_channel() {
        let s: FaultSpec = "drop=0.05,seed=7;LEG_PLAN:drop=0.2,delay_ms=3".parse().unwrap();
        assert_eq!(s.seed, 7);
        assert_eq!(s.of("A1_STATE").drop, 0.05);
        assert_eq!((s.of("LEG_PLAN").drop, s.of("LEG_PLAN").delay_ms), (0.2, 3.0));
        assert_eq!(s.of("SIM_TRUTH"), ChannelFaults::default(), "the measurement is exempt from a general rule");
        assert_eq!(s.of("LEG_PLAN_LOST"), ChannelFaults::default(), "notices are never faulted");
        assert!(s.delays());
        let t: FaultSpec = "SIM_TRUTH:drop=0.5".parse().unwrap();
        assert_eq!(t.of("SIM_TRUTH").drop, 0.5, "a named rule reaches an exempt channel");
    }

    #[test]
    fn bad_specs_say_what_is_wrong() {
        let e = |s: &str| s.parse::<FaultSpec>().unwrap_err().to_string();
        assert!(e("drop=1.5").contains("probability is 0..1"), "{}", e("drop=1.5"));
        assert!(e("drop=x").contains("not a number"));
        assert!(e("lose=0.1").contains("unknown key 'lose'"));
        assert!(e("drop").contains("not key=value"));
        assert!(e("delay_ms=-1").contains("0..10000 ms"));
        assert!(e("").contains("no rule"));
    }

    #[test]
    fn fates_are_seeded_and_at_the_asked_rates() {
        let spec: FaultSpec = "drop=0.1,dup=0.05,reorder=0.05,seed=3".parse().unwrap();
        let (mut a, mut b) = (Injector::new(spec.clone()), Injector::new(spec));
        let n = 100_000;
        let fates: Vec<Fate> = (0..n).map(|_| a.fate("A1_STATE")).collect();
        assert!((0..n).all(|i| b.fate("A1_STATE") == fates[i]), "the same seed, the same fates");
        let c = a.counts["A1_STATE"];
        let rate = |k: u64| k as f64 / n as f64;
        assert!((rate(c.dropped) - 0.1).abs() < 0.005, "{c:?}");
        // A duplicate is drawn among the messages not lost, a reorder among those neither lost nor doubled.
        assert!((rate(c.duplicated) - 0.9 * 0.05).abs() < 0.004, "{c:?}");
        assert!((rate(c.reordered) - 0.9 * 0.95 * 0.05).abs() < 0.004, "{c:?}");
        assert_eq!(c.delayed, c.reordered, "only the overtaken ones are late");
        let mut other = Injector::new("drop=0.1,seed=3".parse().unwrap());
        let plan: Vec<Fate> = (0..1000).map(|_| other.fate("LEG_PLAN")).collect();
        let state: Vec<Fate> = (0..1000).map(|_| other.fate("A1_STATE")).collect();
        assert_ne!(plan, state, "each channel has its own stream");
    }

    #[test]
    fn a_clean_channel_is_never_touched() {
        let mut i = Injector::new("LEG_PLAN:drop=1".parse().unwrap());
        assert!((0..100).all(|_| i.fate("A1_STATE") == Fate::Send));
        assert!((0..100).all(|_| i.fate("LEG_PLAN") == Fate::Drop));
    }
}
