//! `a1-fake`: the robot's side of the low-level protocol, backed by the
//! Bullet sim, so the whole stack can run against "hardware" over the real
//! protocol on loopback.
//!
//! Physics steps in real time at the sim's `dt_s` with the latest valid
//! LowCmd, whatever the command rate. Every valid LowCmd (610 bytes, CRC
//! right, levelFlag 0xFF) is answered at once with a LowState of the current
//! state, to the address it came from; as on the robot, no state is sent
//! before commands flow. A datagram of the wrong size, with a bad CRC or
//! not low-level is dropped and counted. When commands stop, the last one
//! keeps acting (what the real robot does is undocumented, a1.md: the fake
//! takes the worst case, which is what the driver's watchdog is for).
//!
//! Motor law, per motor as on the A1: mode 0x0A servo
//! `tau + kp (q - q_m) + kd (dq - dq_m)` with the position loop off when
//! `q` is PosStopF and the velocity loop off when `dq` is VelStopF; mode
//! 0x00 (or any other) no torque. The values are the ones decoded from the
//! fixed point, so the robot sees the same quantised gains and torques.

use crate::protocol::{
    FrameError, Imu, LowCmd, LowState, MotorState, LEVEL_LOW, MODE_SERVO, MOTORS, POS_STOP_F, VEL_STOP_F,
};
use bound_bus::{BusError, Lcm};
use bound_sim::Sim;
use bound_types::bound::{A1Command, A1State, ProcessStatus};
use bound_types::{channels, HeartbeatClock};
use nalgebra::{Quaternion, UnitQuaternion};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Process name on BOUND_STATUS.
pub const NAME: &str = "a1-fake";
/// IMU and motor temperature the fake reports, °C.
const TEMPERATURE_C: i8 = 30;

#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FakeCounters {
    pub commands: u64,
    pub replies: u64,
    pub crc_errors: u64,
    pub bad_length: u64,
    pub not_low_level: u64,
    pub steps: u64,
    pub overruns: u64,
}

/// Why a datagram was not taken.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Rejected {
    #[error(transparent)]
    Frame(#[from] FrameError),
    #[error("levelFlag {0:#04x} is not low level (0xff)")]
    NotLowLevel(u8),
}

/// The fake robot's core.
pub struct FakeRobot {
    sim: Sim,
    state: A1State,
    command: A1Command,
    motor_modes: [u8; MOTORS],
    pub counters: FakeCounters,
}

impl FakeRobot {
    /// The robot, motors off until the first command.
    pub fn new(sim: Sim) -> FakeRobot {
        let state = sim.state();
        let command = A1Command { mode: A1Command::MODE_SERVO, ..Default::default() };
        FakeRobot { sim, state, command, motor_modes: [0; MOTORS], counters: FakeCounters::default() }
    }

    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// A datagram from the driver: takes the command and returns the reply.
    pub fn on_datagram(&mut self, bytes: &[u8]) -> Result<[u8; crate::protocol::state::LEN], Rejected> {
        let low = LowCmd::decode(bytes).inspect_err(|e| match e {
            FrameError::Length { .. } => self.counters.bad_length += 1,
            FrameError::Crc { .. } => self.counters.crc_errors += 1,
        })?;
        if low.header.level_flag != LEVEL_LOW {
            self.counters.not_low_level += 1;
            return Err(Rejected::NotLowLevel(low.header.level_flag));
        }
        self.counters.commands += 1;
        self.command = motor_law(&low, &self.state.q);
        self.motor_modes = std::array::from_fn(|i| low.motors[i].mode);
        self.counters.replies += 1;
        Ok(self.low_state().encode())
    }

    /// One physics step with the latest command.
    pub fn step(&mut self) {
        self.state = self.sim.step(&self.command);
        self.counters.steps += 1;
    }

    /// The current state as the robot reports it.
    pub fn low_state(&self) -> LowState {
        let s = &self.state;
        let q = s.quat;
        let (roll, pitch, yaw) =
            UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])).euler_angles();
        let motors = std::array::from_fn(|i| MotorState {
            mode: self.motor_modes[i],
            q_rad: s.q[i],
            dq_radps: s.dq[i],
            tau_est_nm: s.tau_est[i],
            q_raw: s.q[i],
            dq_raw: s.dq[i],
            temperature_c: TEMPERATURE_C,
            ..Default::default()
        });
        LowState {
            imu: Imu {
                quaternion: s.quat,
                gyroscope_radps: s.gyro,
                accelerometer_mps2: s.accel,
                rpy_rad: [roll, pitch, yaw],
                temperature_c: TEMPERATURE_C,
            },
            motors,
            foot_force: s.foot_force,
            tick_us: (self.sim.time_s() * 1e6) as u64 as u32,
            ..Default::default()
        }
    }
}

/// The A1's per-motor law as one sim command (positions `q_now` where a loop is off).
pub fn motor_law(low: &LowCmd, q_now: &[f32; MOTORS]) -> A1Command {
    let mut c = A1Command { mode: A1Command::MODE_SERVO, ..Default::default() };
    for (i, m) in low.motors.iter().enumerate() {
        if m.mode != MODE_SERVO {
            continue; // stopped: no torque
        }
        let position_on = m.q_rad.abs() < POS_STOP_F / 2.0;
        let velocity_on = m.dq_radps.abs() < VEL_STOP_F / 2.0;
        c.q_des[i] = if position_on { m.q_rad } else { q_now[i] };
        c.kp[i] = if position_on { m.kp } else { 0.0 };
        c.dq_des[i] = if velocity_on { m.dq_radps } else { 0.0 };
        c.kd[i] = if velocity_on { m.kd } else { 0.0 };
        c.tau_ff[i] = m.tau_nm;
    }
    c
}

/// How the fake robot keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// Physics in real time, whatever the command rate (the robot's way).
    RealTime,
    /// One physics step per valid LowCmd, answered with the state after it
    /// (the first one with the state before any step, as the sim publishes
    /// its tick 0): with `bound driver --lockstep`, deterministic and as fast
    /// as the loop goes.
    Lockstep,
}

/// Runs the fake robot on `socket` until `stop` is set (or `max_steps` are
/// done). With `lcm` it also publishes its heartbeat and the sim's truth
/// (SIM_TRUTH) after every step.
pub fn run(
    mut fake: FakeRobot,
    socket: &UdpSocket,
    lcm: Option<&Lcm>,
    clock: Clock,
    max_steps: Option<u64>,
    stop: &AtomicBool,
) -> Result<FakeCounters, BusError> {
    let dt = Duration::from_secs_f64(fake.sim.config().dt_s);
    let mut deadline = Instant::now() + dt;
    let mut buf = [0u8; 2048];
    let mut peer: Option<SocketAddr> = None;
    socket
        .set_nonblocking(true)
        .map_err(|cause| BusError::Socket { url: "the fake robot's UDP socket".into(), cause })?;
    let mut heartbeat = HeartbeatClock::due_now();
    let (mut last_step, mut max_step_gap_us) = (Instant::now(), 0i64);
    while !stop.load(Ordering::Relaxed) && max_steps.is_none_or(|m| fake.counters.steps < m) {
        match clock {
            Clock::Lockstep => {
                if !crate::wait::readable(socket, Duration::from_millis(100)) {
                    continue;
                }
                let Ok((n, from)) = socket.recv_from(&mut buf) else { continue };
                if fake.on_datagram(&buf[..n]).is_err() {
                    continue;
                }
                // The first command is answered with the state before any step (tick 0),
                // each later one, which answers the last state, with the state after one step.
                if fake.counters.commands > 1 {
                    fake.step();
                }
                peer = Some(from);
                // Truth before the reply, so a consumer has it when the state arrives.
                if let Some(lcm) = lcm {
                    lcm.publish(channels::SIM_TRUTH, &fake.sim.truth())?;
                }
                let _ = socket.send_to(&fake.low_state().encode(), from);
            }
            Clock::RealTime => {
                while let Some(left) = deadline.checked_duration_since(Instant::now()).filter(|d| !d.is_zero()) {
                    if !crate::wait::readable(socket, left) {
                        break;
                    }
                    let Ok((n, from)) = socket.recv_from(&mut buf) else { continue };
                    if let Ok(reply) = fake.on_datagram(&buf[..n]) {
                        peer = Some(from);
                        let _ = socket.send_to(&reply, from);
                    }
                }
                fake.step();
                deadline += dt;
                let now = Instant::now();
                if now > deadline + dt {
                    fake.counters.overruns += 1;
                    deadline = now;
                }
                if let Some(lcm) = lcm {
                    lcm.publish(channels::SIM_TRUTH, &fake.sim.truth())?;
                }
            }
        }
        max_step_gap_us = max_step_gap_us.max(last_step.elapsed().as_micros() as i64);
        last_step = Instant::now();
        let Some(lcm) = lcm else { continue };
        if let Some(hz) = heartbeat.due(fake.counters.commands) {
            let c = &fake.counters;
            let counters = [
                ("commands", c.commands as i64),
                ("replies", c.replies as i64),
                ("crc_errors", c.crc_errors as i64),
                ("bad_length", c.bad_length as i64),
                ("not_low_level", c.not_low_level as i64),
                ("steps", c.steps as i64),
                ("max_step_gap_us", std::mem::take(&mut max_step_gap_us)),
            ];
            let detail = match peer {
                Some(p) => format!("serving {p}"),
                None => "waiting for commands".to_string(),
            };
            let status =
                ProcessStatus::heartbeat(NAME, ProcessStatus::RUNNING, detail, hz, c.overruns as i64, &counters);
            lcm.publish(channels::BOUND_STATUS, &status)?;
        }
    }
    Ok(fake.counters)
}
