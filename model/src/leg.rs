//! Legs and joint numbering.

use std::fmt;
use std::str::FromStr;

/// Joints per leg: hip (abduction), thigh, calf.
pub const JOINTS_PER_LEG: usize = 3;
/// Joints of the robot; joint index = 3 * leg + joint.
pub const NUM_JOINTS: usize = 4 * JOINTS_PER_LEG;

/// A leg, in the stack's order FR, FL, RR, RL.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Leg {
    FR = 0,
    FL = 1,
    RR = 2,
    RL = 3,
}

impl Leg {
    pub const ALL: [Leg; 4] = [Leg::FR, Leg::FL, Leg::RR, Leg::RL];
    /// Joint names within a leg, as the URDF spells them after `{leg}_`.
    pub const JOINT_NAMES: [&'static str; 3] = ["hip", "thigh", "calf"];

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        match self {
            Leg::FR => "FR",
            Leg::FL => "FL",
            Leg::RR => "RR",
            Leg::RL => "RL",
        }
    }

    pub fn is_front(self) -> bool {
        matches!(self, Leg::FR | Leg::FL)
    }

    pub fn is_right(self) -> bool {
        matches!(self, Leg::FR | Leg::RR)
    }

    /// The URDF name of joint `j` (0 hip, 1 thigh, 2 calf) of this leg.
    pub fn joint_name(self, j: usize) -> String {
        format!("{}_{}_joint", self.name(), Leg::JOINT_NAMES[j])
    }

    /// The URDF name of this leg's foot link.
    pub fn foot_link(self) -> String {
        format!("{}_foot", self.name())
    }
}

impl fmt::Display for Leg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Leg {
    type Err = String;
    fn from_str(s: &str) -> Result<Leg, String> {
        Leg::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown leg '{s}': use FR, FL, RR or RL"))
    }
}
