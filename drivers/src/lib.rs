//! The real Unitree A1 for bound.
//!
//! - [`protocol`]: the low-level UDP datagrams, every offset named once.
//! - [`safety`]: the layer between the bus and the robot (arming, limits,
//!   the SDK's protections ending in damping, the command watchdog).
pub mod arm_auth;
pub mod arming;
pub mod config;
pub mod protocol;
pub mod safety;
pub use config::DriverConfig;
pub mod driver;
pub mod fake;
pub mod wait;
