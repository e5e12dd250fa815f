//! bound's LCM message types.
//!
//! The `.lcm` files in `lcmtypes/` are the single source of truth; this
//! crate's build script turns them into Rust with `lcm-gen-rs`, byte- and
//! fingerprint-compatible with Debian's `lcm-gen`, so `lcm-spy`,
//! `lcm-logger` and C, Java or Python programs read the same traffic.
//!
//! Every type implements [`lcm_codec::Message`]:
//!
//! ```
//! use bound_types::bound::A1Command;
//! use lcm_codec::Message;
//! let cmd = A1Command { mode: A1Command::MODE_DAMPING, ..Default::default() };
//! let bytes = cmd.encode().unwrap();
//! assert_eq!(A1Command::decode(&bytes).unwrap(), cmd);
//! ```

// The generated code writes every field through one pattern, whatever its shape (`*&self.x`
// for a scalar as for an array element, `&` before an already borrowed array), and writes
// `Default` by hand for structs with constants; it is read by tests, not by people.
#[allow(clippy::deref_addrof, clippy::needless_borrow, clippy::derivable_impls)]
mod generated {
    include!(concat!(env!("OUT_DIR"), "/types.rs"));
}
pub use generated::*;

pub use lcm_codec::{DecodeError, EncodeError, Message, TypeInfo};

/// The channels of the stack and the type each carries (architecture.md).
pub mod channels {
    /// `bound.a1_state_t`, from the sim or the A1 driver, each physics step or UDP reply.
    pub const A1_STATE: &str = "A1_STATE";
    /// `bound.a1_command_t`, from wbc, one per `A1_STATE`.
    pub const A1_COMMAND: &str = "A1_COMMAND";
    /// `bound.state_estimate_t`, from wbc, 1 kHz.
    pub const STATE_ESTIMATE: &str = "STATE_ESTIMATE";
    /// `bound.leg_plan_t`, from the planner, 500 Hz.
    pub const LEG_PLAN: &str = "LEG_PLAN";
    /// `bound.user_command_t`, from the operator.
    pub const USER_COMMAND: &str = "USER_COMMAND";
    /// `bound.sim_truth_t`, from the sim, each physics step.
    pub const SIM_TRUTH: &str = "SIM_TRUTH";
    /// `bound.sim_control_t`, to the sim.
    pub const SIM_CONTROL: &str = "SIM_CONTROL";
    /// `bound.process_status_t`, every process's heartbeat.
    pub const BOUND_STATUS: &str = "BOUND_STATUS";
    /// `bound.driver_control_t`, to the A1 driver (arm, disarm).
    pub const DRIVER_CONTROL: &str = "DRIVER_CONTROL";
    /// `bound.launch_control_t`, to a running `bound launch` (swap the state source).
    pub const BOUND_LAUNCH: &str = "BOUND_LAUNCH";

    /// Every channel with the full name of its type.
    pub const ALL: &[(&str, &str)] = &[
        (A1_STATE, "bound.a1_state_t"),
        (A1_COMMAND, "bound.a1_command_t"),
        (STATE_ESTIMATE, "bound.state_estimate_t"),
        (LEG_PLAN, "bound.leg_plan_t"),
        (USER_COMMAND, "bound.user_command_t"),
        (SIM_TRUTH, "bound.sim_truth_t"),
        (SIM_CONTROL, "bound.sim_control_t"),
        (BOUND_STATUS, "bound.process_status_t"),
        (DRIVER_CONTROL, "bound.driver_control_t"),
        (BOUND_LAUNCH, "bound.launch_control_t"),
    ];
}

/// How often every bound process sends its heartbeat.
pub const HEARTBEAT_PERIOD: std::time::Duration = std::time::Duration::from_millis(500);

/// When a process's next heartbeat is due, and its loop rate since the last one.
#[derive(Debug, Clone)]
pub struct HeartbeatClock {
    last: std::time::Instant,
    count: u64,
}

impl HeartbeatClock {
    /// The first heartbeat one period from now.
    pub fn new() -> Self {
        HeartbeatClock { last: std::time::Instant::now(), count: 0 }
    }

    /// The first heartbeat due at once.
    pub fn due_now() -> Self {
        let now = std::time::Instant::now();
        HeartbeatClock { last: now.checked_sub(HEARTBEAT_PERIOD).unwrap_or(now), count: 0 }
    }

    /// With `count` loop iterations done so far: when a heartbeat is due, the
    /// iterations per second since the last one (and the period starts again);
    /// otherwise `None`.
    pub fn due(&mut self, count: u64) -> Option<f64> {
        let elapsed = self.last.elapsed();
        if elapsed < HEARTBEAT_PERIOD {
            return None;
        }
        let hz = count.saturating_sub(self.count) as f64 / elapsed.as_secs_f64();
        self.last = std::time::Instant::now();
        self.count = count;
        Some(hz)
    }
}

impl Default for HeartbeatClock {
    fn default() -> Self {
        Self::new()
    }
}

impl bound::ProcessStatus {
    /// A heartbeat of process `name` now, with named counters.
    pub fn heartbeat(
        name: &str,
        state: i8,
        detail: String,
        loop_hz: f64,
        overruns: i64,
        counters: &[(&str, i64)],
    ) -> Self {
        let utime = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_micros() as i64)
            .unwrap_or(0);
        bound::ProcessStatus {
            utime,
            name: name.to_string(),
            pid: std::process::id() as i32,
            state,
            detail,
            loop_hz: loop_hz as f32,
            overruns,
            n_counters: counters.len() as i32,
            counter_names: counters.iter().map(|(n, _)| n.to_string()).collect(),
            counter_values: counters.iter().map(|(_, v)| *v).collect(),
        }
    }

    /// The value of the counter named `name`, if the heartbeat has it.
    pub fn counter(&self, name: &str) -> Option<i64> {
        self.counter_names.iter().position(|n| n == name).and_then(|i| self.counter_values.get(i).copied())
    }
}

/// A valid encoding of every type (defaults, with the variable arrays and strings
/// filled where a type has them): the seeds that fuzzing mutates.
pub fn example_messages() -> Vec<Vec<u8>> {
    use bound::*;
    let status = ProcessStatus {
        name: "wbc".into(),
        n_counters: 2,
        counter_names: vec!["a".into(), "bb".into()],
        counter_values: vec![1, 2],
        ..Default::default()
    };
    [
        A1State::default().encode(),
        A1Command::default().encode(),
        StateEstimate::default().encode(),
        LegPlan::default().encode(),
        UserCommand::default().encode(),
        SimTruth::default().encode(),
        SimControl::default().encode(),
        status.encode(),
        DriverControl { origin: "bound arm by op".into(), auth: [7; 32], ..Default::default() }.encode(),
        LaunchControl { source: "driver".into(), ..Default::default() }.encode(),
    ]
    .into_iter()
    .map(|m| m.expect("the examples encode"))
    .collect()
}

/// The schema parsed at run time, for schema-driven tools (spy, log info),
/// optionally with a user's own `.lcm` files added.
pub fn schema_with(extra_files: &[std::path::PathBuf]) -> Result<lcm_gen_rs::Schema, lcm_gen_rs::SchemaError> {
    let mut texts: Vec<(std::path::PathBuf, String)> = SCHEMA_SOURCES
        .iter()
        .map(|(name, text)| (std::path::PathBuf::from(format!("lcmtypes/{name}")), text.to_string()))
        .collect();
    for f in extra_files {
        texts.push((f.clone(), lcm_gen_rs::parse::read_source(f)?));
    }
    lcm_gen_rs::parse::parse_sources(texts.iter().map(|(p, t)| (p.as_path(), t.as_str())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_fingerprints_equal_the_runtime_schema_ones() {
        let schema = schema_with(&[]).unwrap();
        assert_eq!(TYPES.len(), schema.structs.len());
        for t in TYPES {
            assert_eq!(t.fingerprint, lcm_gen_rs::fingerprint::fingerprint(&schema, t.name), "{}", t.name);
        }
    }

    #[test]
    fn a_heartbeat_is_due_once_per_period() {
        let mut fresh = HeartbeatClock::new();
        assert_eq!(fresh.due(10), None, "not before a period has passed");
        let mut now = HeartbeatClock::due_now();
        let hz = now.due(5).expect("due at once");
        assert!(hz > 0.0 && hz.is_finite());
        assert_eq!(now.due(6), None, "the period starts again");
    }

    #[test]
    fn every_channel_names_a_generated_type() {
        for (channel, ty) in channels::ALL {
            assert!(TYPES.iter().any(|t| t.name == *ty), "{channel}: {ty}");
        }
    }

    #[test]
    fn status_round_trip_with_variable_arrays() {
        let msg = bound::ProcessStatus {
            name: "wbc".into(),
            n_counters: 2,
            counter_names: vec!["a".into(), "b".into()],
            counter_values: vec![1, -2],
            ..Default::default()
        };
        let bytes = msg.encode().unwrap();
        assert_eq!(bound::ProcessStatus::decode(&bytes).unwrap(), msg);
        let bad = bound::ProcessStatus { n_counters: 3, ..msg };
        assert!(matches!(bad.encode(), Err(EncodeError::LengthMismatch { .. })));
    }
}
