//! The A1's low-level UDP datagrams (SDK v3.2 - 3.3.4), from
//! `shared/design/a1.md`: every byte offset is a named constant here and
//! nowhere else. All fields little-endian.
//!
//! The SDK's C structs (730 / 891 bytes) are not what goes on the wire; the
//! compact forms are: [`LowCmd`] 610 bytes, [`LowState`] 771 bytes, each
//! ending in a CRC ([`crc32_words`]) over all whole 32-bit words but the
//! last. Fixed-point fields: torque `i16 = trunc(tau * 256)`, position gain
//! `u16 = trunc(kp * 32)`, velocity gain `u16 = trunc(kd * 16)`.

/// `levelFlag` of a low-level datagram.
pub const LEVEL_LOW: u8 = 0xFF;
/// Motor slots in each datagram; the A1 uses the first 12.
pub const MOTOR_SLOTS: usize = 20;
/// Motors of the A1 (joint i = 3 * leg + joint, legs FR, FL, RR, RL).
pub const MOTORS: usize = 12;

/// Header, shared by both datagrams (10 bytes).
pub mod header {
    pub const LEVEL_FLAG: usize = 0; // u8
    pub const COMM_VERSION: usize = 1; // u16
    pub const ROBOT_ID: usize = 3; // u16
    pub const SN: usize = 5; // u32
    pub const BANDWIDTH: usize = 9; // u8
    pub const LEN: usize = 10;
}

/// The LowCmd datagram (robot <- us).
pub mod cmd {
    pub const LEN: usize = 610;
    pub const MOTORS: usize = 10;
    pub const MOTOR_LEN: usize = 27;
    pub const LED: usize = 550; // 4 x (r, g, b) u8
    pub const WIRELESS: usize = 562; // u8[40]
    pub const RESERVE: usize = 602; // u32
    pub const CRC: usize = 606; // u32
    /// Whole words covered by the CRC: len / 4 - 1 (bytes 0..604).
    pub const CRC_WORDS: usize = LEN / 4 - 1;

    /// One motor command record, offsets within it.
    pub mod motor {
        pub const MODE: usize = 0; // u8
        pub const Q: usize = 1; // f32, rad
        pub const DQ: usize = 5; // f32, rad/s
        pub const TAU: usize = 9; // i16, tau * 256
        pub const KP: usize = 11; // u16, kp * 32
        pub const KD: usize = 13; // u16, kd * 16
        pub const RESERVE: usize = 15; // 3 x u32
    }
}

/// The LowState datagram (robot -> us).
pub mod state {
    pub const LEN: usize = 771;
    pub const IMU: usize = 10;
    pub const MOTORS: usize = 63;
    pub const MOTOR_LEN: usize = 32;
    pub const FOOT_FORCE: usize = 703; // i16[4]
    pub const FOOT_FORCE_EST: usize = 711; // i16[4]
    pub const TICK: usize = 719; // u32, microseconds
    pub const WIRELESS: usize = 723; // u8[40]
    pub const RESERVE: usize = 763; // u32
    pub const CRC: usize = 767; // u32
    /// Whole words covered by the CRC: len / 4 - 1 (bytes 0..764).
    pub const CRC_WORDS: usize = LEN / 4 - 1;

    /// The IMU block (53 bytes), offsets within it.
    pub mod imu {
        pub const QUATERNION: usize = 0; // f32[4], w x y z
        pub const GYROSCOPE: usize = 16; // f32[3], rad/s
        pub const ACCELEROMETER: usize = 28; // f32[3], m/s^2
        pub const RPY: usize = 40; // f32[3], rad
        pub const TEMPERATURE: usize = 52; // i8
        pub const LEN: usize = 53;
    }

    /// One motor state record, offsets within it.
    pub mod motor {
        pub const MODE: usize = 0; // u8
        pub const Q: usize = 1; // f32
        pub const DQ: usize = 5; // f32
        pub const DDQ: usize = 9; // i16 (scale undocumented: kept raw)
        pub const TAU_EST: usize = 11; // i16, tau * 256
        pub const Q_RAW: usize = 13; // f32
        pub const DQ_RAW: usize = 17; // f32
        pub const DDQ_RAW: usize = 21; // i16
        pub const TEMPERATURE: usize = 23; // i8
        pub const RESERVE: usize = 24; // 2 x u32
    }
}

/// Motor mode: servo (the joint law `tau + kp (q - q_m) + kd (dq - dq_m)`).
pub const MODE_SERVO: u8 = 0x0A;
/// Motor mode: stop (no torque).
pub const MODE_STOP: u8 = 0x00;
/// `q` that switches a motor's position loop off.
pub const POS_STOP_F: f32 = 2.146e9;
/// `dq` that switches a motor's velocity loop off.
pub const VEL_STOP_F: f32 = 16000.0;
/// Fixed-point scales.
pub const TAU_SCALE: f32 = 256.0;
pub const KP_SCALE: f32 = 32.0;
pub const KD_SCALE: f32 = 16.0;
/// Largest gains the fixed point can carry.
pub const KP_MAX: f32 = u16::MAX as f32 / KP_SCALE;
pub const KD_MAX: f32 = u16::MAX as f32 / KD_SCALE;

const CRC_POLY: u32 = 0x04C1_1DB7;

/// The SDK's CRC: init 0xFFFFFFFF, polynomial 0x04C11DB7, no reflection, no
/// final xor, over 32-bit words taken MSB first.
pub fn crc32_words(words: impl IntoIterator<Item = u32>) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for word in words {
        for bit in (0..32).rev() {
            let b = (word >> bit) & 1;
            let top = crc >> 31;
            crc <<= 1;
            if top ^ b == 1 {
                crc ^= CRC_POLY;
            }
        }
    }
    crc
}

/// The CRC over the first `n_words` little-endian words of `bytes`.
pub fn crc_of(bytes: &[u8], n_words: usize) -> u32 {
    crc32_words(bytes[..4 * n_words].chunks_exact(4).map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]])))
}

/// Why a datagram was dropped.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("datagram of {got} bytes where {want} were expected")]
    Length { got: usize, want: usize },
    #[error("CRC mismatch: datagram says {stored:#010x}, content gives {computed:#010x}")]
    Crc { stored: u32, computed: u32 },
}

/// The header of either datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub level_flag: u8,
    pub comm_version: u16,
    pub robot_id: u16,
    pub sn: u32,
    pub bandwidth: u8,
}

impl Default for Header {
    fn default() -> Self {
        Header { level_flag: LEVEL_LOW, comm_version: 0, robot_id: 0, sn: 0, bandwidth: 0 }
    }
}

/// One motor's command, in physical units (the fixed point is the codec's job).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorCmd {
    pub mode: u8,
    pub q_rad: f32,
    pub dq_radps: f32,
    pub tau_nm: f32,
    pub kp: f32,
    pub kd: f32,
}

impl MotorCmd {
    /// The SDK's initial command: servo mode with both loops off, no torque.
    pub fn sdk_initial() -> MotorCmd {
        MotorCmd { mode: MODE_SERVO, q_rad: POS_STOP_F, dq_radps: VEL_STOP_F, ..Default::default() }
    }

    /// Damping: servo mode, position loop off, target velocity 0, only `kd`.
    pub fn damping(kd: f32) -> MotorCmd {
        MotorCmd { mode: MODE_SERVO, q_rad: POS_STOP_F, dq_radps: 0.0, tau_nm: 0.0, kp: 0.0, kd }
    }

    /// No torque at all.
    pub fn stop() -> MotorCmd {
        MotorCmd { mode: MODE_STOP, ..Default::default() }
    }
}

/// The LowCmd datagram.
#[derive(Debug, Clone, PartialEq)]
pub struct LowCmd {
    pub header: Header,
    pub motors: [MotorCmd; MOTORS],
    pub led_rgb: [[u8; 3]; 4],
    pub wireless_remote: [u8; 40],
}

impl Default for LowCmd {
    fn default() -> Self {
        LowCmd {
            header: Header::default(),
            motors: [MotorCmd::sdk_initial(); MOTORS],
            led_rgb: [[0; 3]; 4],
            wireless_remote: [0; 40],
        }
    }
}

/// The IMU block of LowState.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Imu {
    pub quaternion: [f32; 4],
    pub gyroscope_radps: [f32; 3],
    pub accelerometer_mps2: [f32; 3],
    pub rpy_rad: [f32; 3],
    pub temperature_c: i8,
}

/// One motor's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorState {
    pub mode: u8,
    pub q_rad: f32,
    pub dq_radps: f32,
    pub ddq_raw: i16,
    pub tau_est_nm: f32,
    pub q_raw: f32,
    pub dq_raw: f32,
    pub ddq_raw2: i16,
    pub temperature_c: i8,
}

/// The LowState datagram.
#[derive(Debug, Clone, PartialEq)]
pub struct LowState {
    pub header: Header,
    pub imu: Imu,
    pub motors: [MotorState; MOTORS],
    pub foot_force: [i16; 4],
    pub foot_force_est: [i16; 4],
    pub tick_us: u32,
    pub wireless_remote: [u8; 40],
}

impl Default for LowState {
    fn default() -> Self {
        LowState {
            header: Header::default(),
            imu: Imu::default(),
            motors: [MotorState::default(); MOTORS],
            foot_force: [0; 4],
            foot_force_est: [0; 4],
            tick_us: 0,
            wireless_remote: [0; 40],
        }
    }
}

/// Little-endian writes into a fixed buffer.
struct Writer<'a>(&'a mut [u8]);

impl Writer<'_> {
    fn u8(&mut self, at: usize, v: u8) {
        self.0[at] = v;
    }
    fn i8(&mut self, at: usize, v: i8) {
        self.0[at] = v as u8;
    }
    fn u16(&mut self, at: usize, v: u16) {
        self.0[at..at + 2].copy_from_slice(&v.to_le_bytes());
    }
    fn i16(&mut self, at: usize, v: i16) {
        self.0[at..at + 2].copy_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, at: usize, v: u32) {
        self.0[at..at + 4].copy_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, at: usize, v: f32) {
        self.0[at..at + 4].copy_from_slice(&v.to_le_bytes());
    }
    fn f32s(&mut self, at: usize, v: &[f32]) {
        for (k, x) in v.iter().enumerate() {
            self.f32(at + 4 * k, *x);
        }
    }
    fn header(&mut self, h: &Header) {
        self.u8(header::LEVEL_FLAG, h.level_flag);
        self.u16(header::COMM_VERSION, h.comm_version);
        self.u16(header::ROBOT_ID, h.robot_id);
        self.u32(header::SN, h.sn);
        self.u8(header::BANDWIDTH, h.bandwidth);
    }
}

/// Little-endian reads from a datagram of checked length.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn u8(&self, at: usize) -> u8 {
        self.0[at]
    }
    fn i8(&self, at: usize) -> i8 {
        self.0[at] as i8
    }
    fn u16(&self, at: usize) -> u16 {
        u16::from_le_bytes([self.0[at], self.0[at + 1]])
    }
    fn i16(&self, at: usize) -> i16 {
        i16::from_le_bytes([self.0[at], self.0[at + 1]])
    }
    fn u32(&self, at: usize) -> u32 {
        u32::from_le_bytes([self.0[at], self.0[at + 1], self.0[at + 2], self.0[at + 3]])
    }
    fn f32(&self, at: usize) -> f32 {
        f32::from_bits(self.u32(at))
    }
    fn f32s<const N: usize>(&self, at: usize) -> [f32; N] {
        std::array::from_fn(|k| self.f32(at + 4 * k))
    }
    fn header(&self) -> Header {
        Header {
            level_flag: self.u8(header::LEVEL_FLAG),
            comm_version: self.u16(header::COMM_VERSION),
            robot_id: self.u16(header::ROBOT_ID),
            sn: self.u32(header::SN),
            bandwidth: self.u8(header::BANDWIDTH),
        }
    }
}

/// Checks length and CRC of a received datagram.
fn check(bytes: &[u8], len: usize, crc_at: usize, words: usize) -> Result<(), FrameError> {
    if bytes.len() != len {
        return Err(FrameError::Length { got: bytes.len(), want: len });
    }
    let stored = Reader(bytes).u32(crc_at);
    let computed = crc_of(bytes, words);
    if stored != computed {
        return Err(FrameError::Crc { stored, computed });
    }
    Ok(())
}

/// Physical value to fixed point, saturating (Rust's float-to-int `as`).
fn tau_fixed(tau_nm: f32) -> i16 {
    (tau_nm * TAU_SCALE) as i16
}

impl LowCmd {
    pub fn encode(&self) -> [u8; cmd::LEN] {
        let mut buf = [0u8; cmd::LEN];
        let mut w = Writer(&mut buf);
        w.header(&self.header);
        for (i, m) in self.motors.iter().enumerate() {
            let at = cmd::MOTORS + cmd::MOTOR_LEN * i;
            w.u8(at + cmd::motor::MODE, m.mode);
            w.f32(at + cmd::motor::Q, m.q_rad);
            w.f32(at + cmd::motor::DQ, m.dq_radps);
            w.i16(at + cmd::motor::TAU, tau_fixed(m.tau_nm));
            w.u16(at + cmd::motor::KP, (m.kp * KP_SCALE) as u16);
            w.u16(at + cmd::motor::KD, (m.kd * KD_SCALE) as u16);
        }
        for (k, rgb) in self.led_rgb.iter().enumerate() {
            buf[cmd::LED + 3 * k..cmd::LED + 3 * k + 3].copy_from_slice(rgb);
        }
        buf[cmd::WIRELESS..cmd::WIRELESS + 40].copy_from_slice(&self.wireless_remote);
        let crc = crc_of(&buf, cmd::CRC_WORDS);
        Writer(&mut buf).u32(cmd::CRC, crc);
        buf
    }

    pub fn decode(bytes: &[u8]) -> Result<LowCmd, FrameError> {
        check(bytes, cmd::LEN, cmd::CRC, cmd::CRC_WORDS)?;
        let r = Reader(bytes);
        let motors = std::array::from_fn(|i| {
            let at = cmd::MOTORS + cmd::MOTOR_LEN * i;
            MotorCmd {
                mode: r.u8(at + cmd::motor::MODE),
                q_rad: r.f32(at + cmd::motor::Q),
                dq_radps: r.f32(at + cmd::motor::DQ),
                tau_nm: f32::from(r.i16(at + cmd::motor::TAU)) / TAU_SCALE,
                kp: f32::from(r.u16(at + cmd::motor::KP)) / KP_SCALE,
                kd: f32::from(r.u16(at + cmd::motor::KD)) / KD_SCALE,
            }
        });
        Ok(LowCmd {
            header: r.header(),
            motors,
            led_rgb: std::array::from_fn(|k| std::array::from_fn(|c| r.u8(cmd::LED + 3 * k + c))),
            wireless_remote: std::array::from_fn(|k| r.u8(cmd::WIRELESS + k)),
        })
    }
}

impl LowState {
    pub fn encode(&self) -> [u8; state::LEN] {
        let mut buf = [0u8; state::LEN];
        let mut w = Writer(&mut buf);
        w.header(&self.header);
        let imu = state::IMU;
        w.f32s(imu + state::imu::QUATERNION, &self.imu.quaternion);
        w.f32s(imu + state::imu::GYROSCOPE, &self.imu.gyroscope_radps);
        w.f32s(imu + state::imu::ACCELEROMETER, &self.imu.accelerometer_mps2);
        w.f32s(imu + state::imu::RPY, &self.imu.rpy_rad);
        w.i8(imu + state::imu::TEMPERATURE, self.imu.temperature_c);
        for (i, m) in self.motors.iter().enumerate() {
            let at = state::MOTORS + state::MOTOR_LEN * i;
            w.u8(at + state::motor::MODE, m.mode);
            w.f32(at + state::motor::Q, m.q_rad);
            w.f32(at + state::motor::DQ, m.dq_radps);
            w.i16(at + state::motor::DDQ, m.ddq_raw);
            w.i16(at + state::motor::TAU_EST, tau_fixed(m.tau_est_nm));
            w.f32(at + state::motor::Q_RAW, m.q_raw);
            w.f32(at + state::motor::DQ_RAW, m.dq_raw);
            w.i16(at + state::motor::DDQ_RAW, m.ddq_raw2);
            w.i8(at + state::motor::TEMPERATURE, m.temperature_c);
        }
        for k in 0..4 {
            w.i16(state::FOOT_FORCE + 2 * k, self.foot_force[k]);
            w.i16(state::FOOT_FORCE_EST + 2 * k, self.foot_force_est[k]);
        }
        w.u32(state::TICK, self.tick_us);
        buf[state::WIRELESS..state::WIRELESS + 40].copy_from_slice(&self.wireless_remote);
        let crc = crc_of(&buf, state::CRC_WORDS);
        Writer(&mut buf).u32(state::CRC, crc);
        buf
    }

    pub fn decode(bytes: &[u8]) -> Result<LowState, FrameError> {
        check(bytes, state::LEN, state::CRC, state::CRC_WORDS)?;
        let r = Reader(bytes);
        let imu = state::IMU;
        let motors = std::array::from_fn(|i| {
            let at = state::MOTORS + state::MOTOR_LEN * i;
            MotorState {
                mode: r.u8(at + state::motor::MODE),
                q_rad: r.f32(at + state::motor::Q),
                dq_radps: r.f32(at + state::motor::DQ),
                ddq_raw: r.i16(at + state::motor::DDQ),
                tau_est_nm: f32::from(r.i16(at + state::motor::TAU_EST)) / TAU_SCALE,
                q_raw: r.f32(at + state::motor::Q_RAW),
                dq_raw: r.f32(at + state::motor::DQ_RAW),
                ddq_raw2: r.i16(at + state::motor::DDQ_RAW),
                temperature_c: r.i8(at + state::motor::TEMPERATURE),
            }
        });
        Ok(LowState {
            header: r.header(),
            imu: Imu {
                quaternion: r.f32s(imu + state::imu::QUATERNION),
                gyroscope_radps: r.f32s(imu + state::imu::GYROSCOPE),
                accelerometer_mps2: r.f32s(imu + state::imu::ACCELEROMETER),
                rpy_rad: r.f32s(imu + state::imu::RPY),
                temperature_c: r.i8(imu + state::imu::TEMPERATURE),
            },
            motors,
            foot_force: std::array::from_fn(|k| r.i16(state::FOOT_FORCE + 2 * k)),
            foot_force_est: std::array::from_fn(|k| r.i16(state::FOOT_FORCE_EST + 2 * k)),
            tick_us: r.u32(state::TICK),
            wireless_remote: std::array::from_fn(|k| r.u8(state::WIRELESS + k)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_contiguous_and_the_sizes_of_a1_md() {
        assert_eq!(header::LEN, 10);
        assert_eq!(cmd::MOTORS, header::LEN);
        assert_eq!(cmd::MOTORS + MOTOR_SLOTS * cmd::MOTOR_LEN, cmd::LED);
        assert_eq!(cmd::LED + 12, cmd::WIRELESS);
        assert_eq!(cmd::WIRELESS + 40, cmd::RESERVE);
        assert_eq!(cmd::RESERVE + 4, cmd::CRC);
        assert_eq!(cmd::CRC + 4, cmd::LEN);
        assert_eq!(cmd::motor::RESERVE + 12, cmd::MOTOR_LEN);
        assert_eq!(state::IMU + state::imu::LEN, state::MOTORS);
        assert_eq!(state::MOTORS + MOTOR_SLOTS * state::MOTOR_LEN, state::FOOT_FORCE);
        assert_eq!(state::FOOT_FORCE + 8, state::FOOT_FORCE_EST);
        assert_eq!(state::FOOT_FORCE_EST + 8, state::TICK);
        assert_eq!(state::TICK + 4, state::WIRELESS);
        assert_eq!(state::WIRELESS + 40, state::RESERVE);
        assert_eq!(state::RESERVE + 4, state::CRC);
        assert_eq!(state::CRC + 4, state::LEN);
        assert_eq!(state::motor::RESERVE + 8, state::MOTOR_LEN);
        assert_eq!((cmd::CRC_WORDS, state::CRC_WORDS), (151, 191));
    }

    #[test]
    fn crc_test_vectors_of_a1_md() {
        assert_eq!(crc32_words([0u32]), 0xC704_DD7B);
        assert_eq!(crc32_words([0x0000_00FFu32]), 0x76F3_9DCF);
        let mut zeros = [0u8; cmd::LEN];
        zeros[0] = 0xFF;
        assert_eq!(crc_of(&zeros, cmd::CRC_WORDS), 0xA481_9405);
    }

    /// CRC-32/MPEG-2 (the textbook byte-wise form), for the equivalence a1.md states.
    fn crc32_mpeg2(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in bytes {
            crc ^= u32::from(b) << 24;
            for _ in 0..8 {
                crc = if crc & 0x8000_0000 != 0 { (crc << 1) ^ CRC_POLY } else { crc << 1 };
            }
        }
        crc
    }

    #[test]
    fn crc_equals_mpeg2_over_byte_reversed_words() {
        let words = [0x1234_5678u32, 0xDEAD_BEEF, 0, 7];
        let reversed: Vec<u8> = words.iter().flat_map(|w| w.to_be_bytes()).collect();
        assert_eq!(crc32_words(words), crc32_mpeg2(&reversed));
    }

    #[test]
    fn low_cmd_fields_land_at_their_offsets_with_fixed_point_scaling() {
        let mut c = LowCmd::default();
        c.motors[3] = MotorCmd { mode: MODE_SERVO, q_rad: 1.5, dq_radps: -2.25, tau_nm: -1.999, kp: 20.03, kd: 0.55 };
        c.header.sn = 0x0102_0304;
        c.led_rgb[1] = [9, 8, 7];
        let b = c.encode();
        let at = 10 + 27 * 3;
        assert_eq!(b[0], 0xFF);
        assert_eq!(&b[5..9], &[4, 3, 2, 1]);
        assert_eq!(b[at], 0x0A);
        assert_eq!(&b[at + 1..at + 5], &1.5f32.to_le_bytes());
        assert_eq!(&b[at + 5..at + 9], &(-2.25f32).to_le_bytes());
        // trunc(-1.999 * 256) = trunc(-511.74) = -511; trunc(20.03 * 32) = 640; trunc(0.55 * 16) = 8.
        assert_eq!(i16::from_le_bytes([b[at + 9], b[at + 10]]), -511);
        assert_eq!(u16::from_le_bytes([b[at + 11], b[at + 12]]), 640);
        assert_eq!(u16::from_le_bytes([b[at + 13], b[at + 14]]), 8);
        assert_eq!(&b[553..556], &[9, 8, 7]);
        // Unused slots 12..19 stay zero; the CRC sits at 606, little-endian.
        assert!(b[10 + 27 * 12..550].iter().all(|&x| x == 0));
        assert_eq!(u32::from_le_bytes([b[606], b[607], b[608], b[609]]), crc_of(&b, 151));
        let back = LowCmd::decode(&b).unwrap();
        assert_eq!(back.motors[3].tau_nm, -511.0 / 256.0);
        assert_eq!(back.motors[3].kp, 20.0);
        assert_eq!(back.motors[3].kd, 0.5);
        assert_eq!(back.motors[3].q_rad, 1.5);
    }

    #[test]
    fn low_state_decodes_fields_from_their_offsets() {
        // Build the bytes by hand, not with encode(), so the decoder is checked against a1.md.
        let mut b = [0u8; state::LEN];
        b[0] = 0xFF;
        b[10..14].copy_from_slice(&0.5f32.to_le_bytes()); // quaternion w
        b[26..30].copy_from_slice(&0.25f32.to_le_bytes()); // gyroscope x
        b[46..50].copy_from_slice(&9.81f32.to_le_bytes()); // accelerometer z
        b[62] = (-5i8) as u8; // IMU temperature
        let m5 = 63 + 32 * 5;
        b[m5] = 0x0A;
        b[m5 + 1..m5 + 5].copy_from_slice(&(-1.3f32).to_le_bytes());
        b[m5 + 5..m5 + 9].copy_from_slice(&4.0f32.to_le_bytes());
        b[m5 + 11..m5 + 13].copy_from_slice(&(-768i16).to_le_bytes()); // tauEst -3 N m
        b[m5 + 23] = 41;
        b[703 + 2 * 2..703 + 2 * 2 + 2].copy_from_slice(&123i16.to_le_bytes());
        b[719..723].copy_from_slice(&987_654u32.to_le_bytes());
        let crc = crc_of(&b, 191);
        b[767..771].copy_from_slice(&crc.to_le_bytes());
        let s = LowState::decode(&b).unwrap();
        assert_eq!(s.imu.quaternion[0], 0.5);
        assert_eq!(s.imu.gyroscope_radps[0], 0.25);
        assert_eq!(s.imu.accelerometer_mps2[2], 9.81);
        assert_eq!(s.imu.temperature_c, -5);
        assert_eq!(s.motors[5].mode, 0x0A);
        assert_eq!(s.motors[5].q_rad, -1.3);
        assert_eq!(s.motors[5].dq_radps, 4.0);
        assert_eq!(s.motors[5].tau_est_nm, -3.0);
        assert_eq!(s.motors[5].temperature_c, 41);
        assert_eq!(s.foot_force[2], 123);
        assert_eq!(s.tick_us, 987_654);
        assert_eq!(s.encode(), b, "encode writes the same bytes back");
    }

    #[test]
    fn wrong_length_and_bad_crc_are_rejected() {
        let good = LowCmd::default().encode();
        assert_eq!(LowCmd::decode(&good[..609]), Err(FrameError::Length { got: 609, want: 610 }));
        assert!(matches!(LowCmd::decode(&[0u8; 614]), Err(FrameError::Length { .. })));
        let mut bad = good;
        bad[100] ^= 0x01;
        assert!(matches!(LowCmd::decode(&bad), Err(FrameError::Crc { .. })));
        let st = LowState::default().encode();
        assert!(matches!(LowState::decode(&st[..770]), Err(FrameError::Length { .. })));
        let mut bad = st;
        bad[state::CRC] ^= 0x80;
        assert!(matches!(LowState::decode(&bad), Err(FrameError::Crc { .. })));
    }

    #[test]
    fn the_crc_does_not_cover_the_last_bytes_before_it() {
        // 151 words end at byte 604: bytes 604..606 (the end of `reserve`) are outside the CRC.
        let mut b = LowCmd::default().encode();
        b[605] ^= 0xFF;
        assert!(LowCmd::decode(&b).is_ok());
        b[603] ^= 0xFF;
        assert!(LowCmd::decode(&b).is_err());
    }

    #[test]
    fn fixed_point_saturates_instead_of_wrapping() {
        let mut c = LowCmd::default();
        c.motors[0] = MotorCmd { mode: MODE_SERVO, q_rad: 0.0, dq_radps: 0.0, tau_nm: 500.0, kp: 1e6, kd: -3.0 };
        let m = LowCmd::decode(&c.encode()).unwrap().motors[0];
        assert_eq!(m.tau_nm, f32::from(i16::MAX) / 256.0);
        assert_eq!(m.kp, KP_MAX);
        assert_eq!(m.kd, 0.0);
    }

    proptest::proptest! {
        #[test]
        fn any_datagram_bytes_decode_or_error_without_panic(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..800)) {
            let _ = LowCmd::decode(&bytes);
            let _ = LowState::decode(&bytes);
        }

        #[test]
        fn low_cmd_round_trips_within_the_fixed_point(q in -3.0f32..3.0, tau in -33.5f32..33.5, kp in 0.0f32..500.0, kd in 0.0f32..50.0) {
            let mut c = LowCmd::default();
            c.motors[7] = MotorCmd { mode: MODE_SERVO, q_rad: q, dq_radps: -q, tau_nm: tau, kp, kd };
            let m = LowCmd::decode(&c.encode()).unwrap().motors[7];
            proptest::prop_assert_eq!(m.q_rad, q);
            proptest::prop_assert!((m.tau_nm - tau).abs() < 1.0 / 256.0 + 1e-6);
            proptest::prop_assert!((m.kp - kp).abs() < 1.0 / 32.0 + 1e-4);
            proptest::prop_assert!((m.kd - kd).abs() < 1.0 / 16.0 + 1e-5);
        }
    }
}
