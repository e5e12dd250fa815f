//! Who may arm the robot: ARM requests signed with the operator's key.
//!
//! Anyone on the LAN can publish to the bus, so an ARM on `DRIVER_CONTROL`
//! must carry an HMAC-SHA256 of its command, time and origin under a key
//! that only the operator can read (`bound arm --init` writes it, mode 0600).
//! The driver accepts an ARM only with a valid code, a time newer than the
//! last ARM it accepted (a repeat of that one is ignored, an older one is a
//! replay) and within [`FRESH_S`] of its own clock (a recorded request cannot
//! be replayed to a restarted driver). DISARM needs nothing: stopping must
//! stay easy.

use bound_types::bound::DriverControl;
use hmac::{Hmac, Mac};
use sha2::Sha256;
use std::path::Path;

/// Key length, bytes.
pub const KEY_LEN: usize = 32;
/// An ARM older or newer than this against the driver's clock is refused, s.
pub const FRESH_S: f64 = 10.0;

#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    #[error("no arm key at {path}: create one with `bound arm --init` (only its owner can read it)")]
    Missing { path: String },
    #[error("cannot read the arm key {path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error("the arm key {path} is not {KEY_LEN} bytes in hex: recreate it with `bound arm --init --force`")]
    Malformed { path: String },
    #[error("the arm key {path} can be read by others (mode {mode:o}): `chmod 600 {path}`")]
    Exposed { path: String, mode: u32 },
    #[error("{path} exists already: pass --force to replace the arm key")]
    Exists { path: String },
}

/// Why an ARM was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// The driver has no key: nothing can arm it over the bus.
    NoKey,
    /// The code does not match (unsigned, or signed with another key, or altered).
    BadCode,
    /// Older than the last ARM accepted, or not fresh against the driver's clock.
    Replayed,
}

/// The operator's arm key.
#[derive(Clone)]
pub struct ArmKey([u8; KEY_LEN]);

impl std::fmt::Debug for ArmKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ArmKey(..)")
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

impl ArmKey {
    pub fn from_bytes(bytes: [u8; KEY_LEN]) -> ArmKey {
        ArmKey(bytes)
    }

    /// Reads the key at `path` (hex), refusing one that others can read.
    pub fn load(path: &Path) -> Result<ArmKey, KeyError> {
        use std::os::unix::fs::PermissionsExt;
        let name = path.display().to_string();
        let meta = std::fs::metadata(path).map_err(|cause| match cause.kind() {
            std::io::ErrorKind::NotFound => KeyError::Missing { path: name.clone() },
            _ => KeyError::Io { path: name.clone(), cause },
        })?;
        let mode = meta.permissions().mode() & 0o777;
        if mode & 0o077 != 0 {
            return Err(KeyError::Exposed { path: name, mode });
        }
        let text = std::fs::read_to_string(path).map_err(|cause| KeyError::Io { path: name.clone(), cause })?;
        let text = text.trim();
        if text.len() != 2 * KEY_LEN {
            return Err(KeyError::Malformed { path: name });
        }
        let mut key = [0u8; KEY_LEN];
        for (i, b) in key.iter_mut().enumerate() {
            *b = u8::from_str_radix(&text[2 * i..2 * i + 2], 16)
                .map_err(|_| KeyError::Malformed { path: name.clone() })?;
        }
        Ok(ArmKey(key))
    }

    /// Writes a new random key to `path`, readable by its owner only.
    pub fn create(path: &Path, force: bool) -> Result<ArmKey, KeyError> {
        use rand::RngCore;
        use std::io::Write;
        use std::os::unix::fs::OpenOptionsExt;
        let name = path.display().to_string();
        if path.exists() && !force {
            return Err(KeyError::Exists { path: name });
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|cause| KeyError::Io { path: name.clone(), cause })?;
        }
        let mut key = [0u8; KEY_LEN];
        rand::rngs::OsRng.fill_bytes(&mut key);
        let _ = std::fs::remove_file(path);
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(path)
            .map_err(|cause| KeyError::Io { path: name.clone(), cause })?;
        writeln!(f, "{}", hex(&key)).map_err(|cause| KeyError::Io { path: name, cause })?;
        Ok(ArmKey(key))
    }

    /// The MAC over what a request says (everything but its code).
    fn mac(&self, c: &DriverControl) -> Hmac<Sha256> {
        let mut mac = Hmac::<Sha256>::new_from_slice(&self.0).expect("HMAC takes any key length");
        mac.update(b"bound DRIVER_CONTROL v1");
        mac.update(&[c.command as u8]);
        mac.update(&c.utime.to_be_bytes());
        mac.update(c.origin.as_bytes());
        mac
    }

    /// `c` with its code filled in.
    pub fn sign(&self, mut c: DriverControl) -> DriverControl {
        c.auth = self.mac(&c).finalize().into_bytes().into();
        c
    }

    /// Whether `c`'s code is this key's (compared in constant time).
    pub fn verifies(&self, c: &DriverControl) -> bool {
        self.mac(c).verify_slice(&c.auth).is_ok()
    }
}

/// The driver's side: checks ARM requests.
#[derive(Debug, Clone)]
pub struct ArmGate {
    key: Option<ArmKey>,
    /// utime of the last ARM accepted.
    last_utime: Option<i64>,
    pub refused: u64,
    pub replayed: u64,
}

/// What the gate says of one ARM request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Arm,
    /// The same request as the last accepted (`bound arm` repeats it until confirmed).
    Repeat,
    Refuse(Refusal),
}

impl ArmGate {
    pub fn new(key: Option<ArmKey>) -> ArmGate {
        ArmGate { key, last_utime: None, refused: 0, replayed: 0 }
    }

    pub fn has_key(&self) -> bool {
        self.key.is_some()
    }

    /// Checks an ARM request received when the driver's clock read `now_utime`.
    pub fn check(&mut self, c: &DriverControl, now_utime: i64) -> Verdict {
        let Some(key) = &self.key else {
            self.refused += 1;
            return Verdict::Refuse(Refusal::NoKey);
        };
        if !key.verifies(c) {
            self.refused += 1;
            return Verdict::Refuse(Refusal::BadCode);
        }
        if self.last_utime == Some(c.utime) {
            return Verdict::Repeat;
        }
        let fresh = ((c.utime - now_utime) as f64 * 1e-6).abs() <= FRESH_S;
        if self.last_utime.is_some_and(|last| c.utime < last) || !fresh {
            self.replayed += 1;
            return Verdict::Refuse(Refusal::Replayed);
        }
        self.last_utime = Some(c.utime);
        Verdict::Arm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm(utime: i64) -> DriverControl {
        DriverControl { utime, command: DriverControl::ARM, origin: "test".into(), ..Default::default() }
    }

    #[test]
    fn only_fresh_requests_signed_with_the_key_arm() {
        let key = ArmKey::from_bytes([7; KEY_LEN]);
        let other = ArmKey::from_bytes([8; KEY_LEN]);
        let mut gate = ArmGate::new(Some(key.clone()));
        let now = 1_000_000_000;
        assert_eq!(gate.check(&arm(now), now), Verdict::Refuse(Refusal::BadCode), "unsigned");
        assert_eq!(gate.check(&other.sign(arm(now)), now), Verdict::Refuse(Refusal::BadCode), "another key");
        let mut altered = key.sign(arm(now));
        altered.origin = "mallory".into();
        assert_eq!(gate.check(&altered, now), Verdict::Refuse(Refusal::BadCode), "altered after signing");
        assert_eq!(gate.check(&key.sign(arm(now)), now), Verdict::Arm);
        assert_eq!(gate.check(&key.sign(arm(now)), now + 500_000), Verdict::Repeat, "bound arm repeats its request");
        assert_eq!(gate.check(&key.sign(arm(now - 1)), now), Verdict::Refuse(Refusal::Replayed), "older than the last");
        assert_eq!(
            gate.check(&key.sign(arm(now + 1_000)), now + 60_000_000),
            Verdict::Refuse(Refusal::Replayed),
            "stale"
        );
        assert_eq!((gate.refused, gate.replayed), (3, 2));
        assert_eq!(ArmGate::new(None).check(&key.sign(arm(now)), now), Verdict::Refuse(Refusal::NoKey));
    }

    #[test]
    fn keys_are_created_private_and_refused_when_exposed() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("bound-arm-key-{}", std::process::id()));
        let path = dir.join("arm.key");
        let _ = std::fs::remove_dir_all(&dir);
        let made = ArmKey::create(&path, false).unwrap();
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o600);
        let loaded = ArmKey::load(&path).unwrap();
        assert!(loaded.verifies(&made.sign(arm(5))), "the same key");
        assert!(matches!(ArmKey::create(&path, false), Err(KeyError::Exists { .. })));
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = ArmKey::load(&path).unwrap_err().to_string();
        assert!(e.contains("can be read by others") && e.contains("chmod 600"), "{e}");
        assert!(matches!(ArmKey::load(&dir.join("none")), Err(KeyError::Missing { .. })));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
