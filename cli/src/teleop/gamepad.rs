//! A gamepad for `bound teleop`, through the Linux joystick interface
//! (`/dev/input/js*`, the kernel's Documentation/input/joydev): each event is
//! 8 bytes, `u32` time (ms), `i16` value, `u8` type (1 button, 2 axis, with
//! 0x80 set on the burst of initial values sent when the device opens) and
//! `u8` number.
//!
//! The layout ([`Layout`], `[teleop.gamepad]` in config/bound.toml) defaults
//! to an Xbox 360 pad or one in XInput mode (Logitech F310/F710 with the
//! switch on X) under the kernel's xpad driver: left stick forward and back
//! for the speed, right stick left and right for the yaw rate, B damping
//! (the e-stop), A stand, Y bound, X the next template.

use super::{Action, Teleop};
use serde::Deserialize;
use std::io::Read;

/// One event of the joystick interface.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JsEvent {
    pub time_ms: u32,
    pub value: i16,
    pub kind: u8,
    pub number: u8,
}

const JS_EVENT_BUTTON: u8 = 0x01;
const JS_EVENT_AXIS: u8 = 0x02;
const JS_EVENT_INIT: u8 = 0x80;
/// Bytes of one event.
pub const JS_EVENT_BYTES: usize = 8;
/// An axis at full deflection.
const AXIS_FULL: f32 = 32767.0;

impl JsEvent {
    /// From the device's bytes (native byte order: x86 and ARM are little-endian).
    pub fn from_bytes(b: &[u8; JS_EVENT_BYTES]) -> JsEvent {
        JsEvent {
            time_ms: u32::from_ne_bytes([b[0], b[1], b[2], b[3]]),
            value: i16::from_ne_bytes([b[4], b[5]]),
            kind: b[6],
            number: b[7],
        }
    }

    #[cfg(test)]
    pub fn to_bytes(self) -> [u8; JS_EVENT_BYTES] {
        let mut b = [0; JS_EVENT_BYTES];
        b[..4].copy_from_slice(&self.time_ms.to_ne_bytes());
        b[4..6].copy_from_slice(&self.value.to_ne_bytes());
        b[6] = self.kind;
        b[7] = self.number;
        b
    }

    #[cfg(test)]
    pub fn button(number: u8, pressed: bool) -> JsEvent {
        JsEvent { time_ms: 0, value: i16::from(pressed), kind: JS_EVENT_BUTTON, number }
    }

    #[cfg(test)]
    pub fn axis(number: u8, value: i16) -> JsEvent {
        JsEvent { time_ms: 0, value, kind: JS_EVENT_AXIS, number }
    }
}

/// Which axis and button does what (`[teleop.gamepad]`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Layout {
    pub speed_axis: u8,
    /// Whether pushing the speed axis forward reads negative (as sticks do on Linux).
    pub speed_axis_inverted: bool,
    pub yaw_axis: u8,
    pub yaw_axis_inverted: bool,
    pub damping_button: u8,
    pub stand_button: u8,
    pub bound_button: u8,
    pub template_button: u8,
    /// A stick at full deflection asks for this forward speed, m/s.
    pub full_speed_mps: f32,
    /// ... and this yaw rate, rad/s.
    pub full_yaw_rate_radps: f32,
    /// Deflections below this fraction of full read as zero.
    pub dead_zone: f32,
}

impl Layout {
    /// A stick's value as a fraction of full deflection, zero inside the dead zone.
    fn fraction(&self, value: i16, inverted: bool) -> f32 {
        let f = (f32::from(value) / AXIS_FULL).clamp(-1.0, 1.0);
        let f = if inverted { -f } else { f };
        if f.abs() < self.dead_zone {
            0.0
        } else {
            // Rescaled so the speed starts from zero at the dead zone's edge.
            f.signum() * (f.abs() - self.dead_zone) / (1.0 - self.dead_zone)
        }
    }

    /// Applies one event to the operator's intent.
    pub fn apply(&self, t: &mut Teleop, e: JsEvent) -> Action {
        let kind = e.kind & !JS_EVENT_INIT;
        match kind {
            JS_EVENT_BUTTON if e.value == 1 && e.kind & JS_EVENT_INIT == 0 => {
                let key = match e.number {
                    n if n == self.damping_button => ' ',
                    n if n == self.stand_button => 's',
                    n if n == self.bound_button => 'b',
                    n if n == self.template_button => 't',
                    _ => return Action::Ignored,
                };
                t.key(key)
            }
            JS_EVENT_AXIS if e.number == self.speed_axis => {
                let f = self.fraction(e.value, self.speed_axis_inverted);
                t.set_speed(f * self.full_speed_mps)
            }
            JS_EVENT_AXIS if e.number == self.yaw_axis => {
                let f = self.fraction(e.value, self.yaw_axis_inverted);
                t.set_yaw_rate(f * self.full_yaw_rate_radps)
            }
            _ => Action::Ignored,
        }
    }
}

/// Why the gamepad stopped.
pub type Ended = std::io::Error;

/// Reads events from `device` (a `/dev/input/js*` path, or a pipe of recorded
/// events) into `tx` on a thread of its own; the thread ends, sending the
/// reason, when the device goes away.
pub fn spawn_reader(
    device: std::path::PathBuf,
    tx: crossbeam_channel::Sender<Result<JsEvent, Ended>>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let mut file = match std::fs::File::open(&device) {
            Ok(f) => f,
            Err(e) => {
                let _ = tx.send(Err(std::io::Error::new(e.kind(), format!("cannot open {}: {e}", device.display()))));
                return;
            }
        };
        let mut buf = [0u8; JS_EVENT_BYTES];
        loop {
            match file.read_exact(&mut buf) {
                Ok(()) => {
                    if tx.send(Ok(JsEvent::from_bytes(&buf))).is_err() {
                        return;
                    }
                }
                Err(e) => {
                    let why = if e.kind() == std::io::ErrorKind::UnexpectedEof {
                        std::io::Error::new(e.kind(), format!("{} closed (unplugged?)", device.display()))
                    } else {
                        std::io::Error::new(e.kind(), format!("reading {}: {e}", device.display()))
                    };
                    let _ = tx.send(Err(why));
                    return;
                }
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use bound_types::bound::UserCommand;

    fn layout() -> Layout {
        bound_config::Config::defaults().key("teleop", "gamepad").expect("the bundled layout parses")
    }

    #[test]
    fn events_round_trip_through_the_device_bytes() {
        // A recorded Xbox 360 pad (xpad): left stick pushed forward to -32767 at t = 1234 ms.
        let bytes = [0xd2, 0x04, 0x00, 0x00, 0x01, 0x80, 0x02, 0x01];
        let e = JsEvent::from_bytes(&bytes);
        assert_eq!(e, JsEvent { time_ms: 1234, value: -32767, kind: JS_EVENT_AXIS, number: 1 });
        assert_eq!(e.to_bytes(), bytes);
    }

    #[test]
    fn the_default_layout_drives_every_mode_speed_and_yaw() {
        let l = layout();
        let mut t = crate::teleop::tests::teleop(6.0);
        assert_eq!(l.apply(&mut t, JsEvent::button(l.stand_button, true)), Action::Changed);
        assert_eq!(t.mode, UserCommand::MODE_STAND);
        l.apply(&mut t, JsEvent::button(l.bound_button, true));
        assert_eq!(t.mode, UserCommand::MODE_BOUND);
        l.apply(&mut t, JsEvent::axis(l.speed_axis, -32767));
        assert!((t.vx_mps - l.full_speed_mps).abs() < 1e-4, "full forward: {}", t.vx_mps);
        l.apply(&mut t, JsEvent::axis(l.speed_axis, -16384));
        let half = (0.5 - l.dead_zone) / (1.0 - l.dead_zone) * l.full_speed_mps;
        assert!((t.vx_mps - half).abs() < 0.05, "half forward {} vs {half}", t.vx_mps);
        l.apply(&mut t, JsEvent::axis(l.speed_axis, 1000));
        assert_eq!(t.vx_mps, 0.0, "inside the dead zone, and never backwards");
        l.apply(&mut t, JsEvent::axis(l.yaw_axis, -32767));
        assert!((t.yaw_rate_radps - l.full_yaw_rate_radps).abs() < 1e-4, "stick left turns left: {}", t.yaw_rate_radps);
        let before = t.template_id;
        l.apply(&mut t, JsEvent::button(l.template_button, true));
        assert_ne!(t.template_id, before, "the template button moves on");
        assert_eq!(l.apply(&mut t, JsEvent::button(l.damping_button, false)), Action::Ignored, "a release");
        l.apply(&mut t, JsEvent::button(l.damping_button, true));
        assert_eq!((t.mode, t.vx_mps, t.yaw_rate_radps), (UserCommand::MODE_DAMPING, 0.0, 0.0), "the e-stop");
    }

    #[test]
    fn the_opening_burst_of_initial_values_presses_nothing() {
        let l = layout();
        let mut t = crate::teleop::tests::teleop(6.0);
        let init = JsEvent { kind: JS_EVENT_BUTTON | JS_EVENT_INIT, ..JsEvent::button(l.bound_button, true) };
        assert_eq!(l.apply(&mut t, init), Action::Ignored);
        assert_eq!(t.mode, UserCommand::MODE_DAMPING);
    }
}
