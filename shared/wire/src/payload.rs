//! The three payloads: their byte layouts (the tables in the crate docs) and the typed structs
//! the rest of the project uses.
//!
//! Each payload has two forms. The `*Wire` structs are the exact bytes: `repr(C)` of
//! little-endian, alignment-1 fields, so `zerocopy` reads and writes them without padding or
//! alignment surprises on any target. The public structs ([`Hello`], [`State`], [`Command`])
//! hold native integers, are `Copy`/`Eq`, and convert to and from SI units.

use core::fmt;
use core::ops::{BitOr, BitOrAssign};

use zerocopy::little_endian::{I16, I32, U16, U32, U64};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

use crate::fixed::{self, duty_to_pwm, from_fixed, pwm_to_duty};
use crate::{MOTORS, PROTOCOL_VERSION};

/// Integer steps per SI unit for µ-scaled fields (µrad, µrad/s, µs).
const MICRO: f64 = 1e6;
/// Integer steps per SI unit for milli-scaled fields (mV, mm/s²).
const MILLI: f64 = 1e3;

/// Why a payload of the right length was still refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PayloadError {
    /// Hello's role byte is neither board nor host.
    Role(u8),
    /// Command padding is not zero.
    Reserved,
}

// ---------------------------------------------------------------------------------------------
// Hello

/// Which side sent a [`Hello`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Role {
    /// The motor board.
    Board = 0,
    /// The host gateway.
    Host = 1,
}

impl Role {
    /// The role for a wire byte, `None` for values this version does not know.
    pub const fn from_u8(byte: u8) -> Option<Self> {
        match byte {
            0 => Some(Role::Board),
            1 => Some(Role::Host),
            _ => None,
        }
    }
}

/// Hello payload: who the sender is and which protocol it speaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Hello {
    /// The sender's [`PROTOCOL_VERSION`].
    pub version: u16,
    /// The sender's motor count.
    pub motors: u8,
    /// Board or host.
    pub role: Role,
    /// The board's unique id; a host sends 0.
    pub board_id: u32,
}

impl Hello {
    /// Payload length in bytes.
    pub const SIZE: usize = 8;

    /// This build's hello: the current protocol version and motor count.
    pub const fn new(role: Role, board_id: u32) -> Self {
        Hello {
            version: PROTOCOL_VERSION,
            // MOTORS is a small compile-time constant (asserted below), so this cannot truncate.
            motors: MOTORS as u8,
            role,
            board_id,
        }
    }

    /// Checks that a peer's hello is one this build can talk to: the same protocol version,
    /// the same motor count, and the role we expect on the other end of the cable.
    pub fn check_peer(&self, expected: Role) -> Result<(), HelloMismatch> {
        if self.version != PROTOCOL_VERSION {
            return Err(HelloMismatch::Version { ours: PROTOCOL_VERSION, theirs: self.version });
        }
        if usize::from(self.motors) != MOTORS {
            return Err(HelloMismatch::Motors { ours: MOTORS, theirs: self.motors });
        }
        if self.role != expected {
            return Err(HelloMismatch::Role { expected, got: self.role });
        }
        Ok(())
    }
}

const _: () = assert!(MOTORS <= u8::MAX as usize);

/// A peer's [`Hello`] that this build refuses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HelloMismatch {
    /// The peer speaks another protocol version.
    Version {
        /// Our [`PROTOCOL_VERSION`].
        ours: u16,
        /// The peer's.
        theirs: u16,
    },
    /// The peer drives a different number of motors.
    Motors {
        /// Our [`MOTORS`].
        ours: usize,
        /// The peer's.
        theirs: u8,
    },
    /// The peer is not the side we expected (e.g. a host talking to a host).
    Role {
        /// The role we expected.
        expected: Role,
        /// The role it announced.
        got: Role,
    },
}

impl fmt::Display for HelloMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HelloMismatch::Version { ours, theirs } => write!(
                f,
                "protocol version mismatch: peer speaks version {theirs}, this build speaks \
                 version {ours}; update the board firmware or the host so they match"
            ),
            HelloMismatch::Motors { ours, theirs } => write!(
                f,
                "motor count mismatch: peer has {theirs} motors, this build expects {ours}"
            ),
            HelloMismatch::Role { expected, got } => {
                write!(f, "peer announced itself as {got:?}, expected {expected:?}")
            }
        }
    }
}

impl core::error::Error for HelloMismatch {}

#[derive(FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
#[repr(C)]
pub(crate) struct HelloWire {
    version: U16,
    motors: u8,
    role: u8,
    board_id: U32,
}

impl From<&Hello> for HelloWire {
    fn from(h: &Hello) -> Self {
        HelloWire {
            version: U16::new(h.version),
            motors: h.motors,
            role: h.role as u8,
            board_id: U32::new(h.board_id),
        }
    }
}

impl TryFrom<&HelloWire> for Hello {
    type Error = PayloadError;
    fn try_from(w: &HelloWire) -> Result<Self, PayloadError> {
        Ok(Hello {
            version: w.version.get(),
            motors: w.motors,
            role: Role::from_u8(w.role).ok_or(PayloadError::Role(w.role))?,
            board_id: w.board_id.get(),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// State

/// Board status bits of a [`State`].
///
/// Bits this version does not name are reserved; they are carried through unchanged so that a
/// newer board's bits are not silently cleared by a host that only forwards them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Status(pub u32);

impl Status {
    /// No bit set.
    pub const NONE: Status = Status(0);
    /// Bit 0: the motor drivers are enabled.
    pub const ARMED: Status = Status(1 << 0);
    /// Bit 1: the board's watchdog expired; PWM is forced to zero until the host sends
    /// [`CommandFlags::ARM`] with [`CommandFlags::CLEAR_TIMEOUT`].
    pub const WATCHDOG_TIMEOUT: Status = Status(1 << 1);

    /// Whether every bit of `other` is set.
    pub const fn contains(self, other: Status) -> bool {
        self.0 & other.0 == other.0
    }

    /// Whether the board drives its motors: armed and its watchdog not latched. Otherwise it
    /// applies zero PWM, whatever was commanded.
    pub const fn driving(self) -> bool {
        self.contains(Status::ARMED) && !self.contains(Status::WATCHDOG_TIMEOUT)
    }

    /// `self` with the bits of `other` set or cleared.
    #[must_use]
    pub const fn with(self, other: Status, on: bool) -> Status {
        if on {
            Status(self.0 | other.0)
        } else {
            Status(self.0 & !other.0)
        }
    }
}

impl BitOr for Status {
    type Output = Status;
    fn bitor(self, rhs: Status) -> Status {
        Status(self.0 | rhs.0)
    }
}

impl BitOrAssign for Status {
    fn bitor_assign(&mut self, rhs: Status) {
        self.0 |= rhs.0;
    }
}

/// State payload: what the board measured in one control period.
///
/// Fields are the raw fixed-point integers of the wire (see the table in the crate docs); the
/// methods convert to and from SI units in `f64`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct State {
    /// µs since the board started.
    pub board_time_us: u64,
    /// Raw motor angles, µrad.
    pub position_urad: [i32; MOTORS],
    /// Raw motor rates, µrad/s.
    pub velocity_urad_s: [i32; MOTORS],
    /// Motor supply voltage, mV.
    pub supply_mv: u32,
    /// IMU roll, pitch, yaw, µrad.
    pub imu_orientation_urad: [i32; 3],
    /// IMU body-frame angular rate x, y, z, µrad/s.
    pub imu_rate_urad_s: [i32; 3],
    /// IMU body-frame acceleration x, y, z, mm/s².
    pub imu_accel_mm_s2: [i32; 3],
    /// Status bits.
    pub status: Status,
    /// `seq` of the last command frame the board applied.
    pub last_command_seq: u32,
}

fn to_si<const N: usize>(raw: &[i32; N], per_unit: f64) -> [f64; N] {
    raw.map(|r| from_fixed(r, per_unit))
}

fn to_raw<const N: usize>(si: &[f64; N], per_unit: f64) -> [i32; N] {
    si.map(|v| fixed::to_i32(v, per_unit))
}

impl State {
    /// Payload length in bytes.
    pub const SIZE: usize = 120;

    /// Board time in s.
    pub fn board_time_s(&self) -> f64 {
        // u64 → f64 loses precision only past 2^53 µs (285 years of uptime).
        self.board_time_us as f64 / MICRO
    }
    /// Sets the board time from s (saturating; negative and NaN → 0).
    pub fn set_board_time_s(&mut self, t: f64) {
        self.board_time_us = fixed::to_u64(t, MICRO);
    }

    /// Raw motor angles in rad.
    pub fn position_rad(&self) -> [f64; MOTORS] {
        to_si(&self.position_urad, MICRO)
    }
    /// Sets the raw motor angles from rad (saturating at ±2147 rad; NaN → 0).
    pub fn set_position_rad(&mut self, rad: &[f64; MOTORS]) {
        self.position_urad = to_raw(rad, MICRO);
    }

    /// Raw motor rates in rad/s.
    pub fn velocity_rad_s(&self) -> [f64; MOTORS] {
        to_si(&self.velocity_urad_s, MICRO)
    }
    /// Sets the raw motor rates from rad/s (saturating at ±2147 rad/s; NaN → 0).
    pub fn set_velocity_rad_s(&mut self, rad_s: &[f64; MOTORS]) {
        self.velocity_urad_s = to_raw(rad_s, MICRO);
    }

    /// Supply voltage in V.
    pub fn supply_v(&self) -> f64 {
        from_fixed(self.supply_mv, MILLI)
    }
    /// Sets the supply voltage from V (saturating; negative and NaN → 0).
    pub fn set_supply_v(&mut self, v: f64) {
        self.supply_mv = fixed::to_u32(v, MILLI);
    }

    /// IMU roll, pitch, yaw in rad.
    pub fn imu_orientation_rad(&self) -> [f64; 3] {
        to_si(&self.imu_orientation_urad, MICRO)
    }
    /// Sets the IMU roll, pitch, yaw from rad (saturating; NaN → 0).
    pub fn set_imu_orientation_rad(&mut self, rad: &[f64; 3]) {
        self.imu_orientation_urad = to_raw(rad, MICRO);
    }

    /// IMU body-frame angular rate in rad/s.
    pub fn imu_rate_rad_s(&self) -> [f64; 3] {
        to_si(&self.imu_rate_urad_s, MICRO)
    }
    /// Sets the IMU body-frame angular rate from rad/s (saturating; NaN → 0).
    pub fn set_imu_rate_rad_s(&mut self, rad_s: &[f64; 3]) {
        self.imu_rate_urad_s = to_raw(rad_s, MICRO);
    }

    /// IMU body-frame acceleration in m/s².
    pub fn imu_accel_m_s2(&self) -> [f64; 3] {
        to_si(&self.imu_accel_mm_s2, MILLI)
    }
    /// Sets the IMU body-frame acceleration from m/s² (saturating; NaN → 0).
    pub fn set_imu_accel_m_s2(&mut self, m_s2: &[f64; 3]) {
        self.imu_accel_mm_s2 = to_raw(m_s2, MILLI);
    }
}

#[derive(FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
#[repr(C)]
pub(crate) struct StateWire {
    board_time_us: U64,
    position_urad: [I32; MOTORS],
    velocity_urad_s: [I32; MOTORS],
    supply_mv: U32,
    imu_orientation_urad: [I32; 3],
    imu_rate_urad_s: [I32; 3],
    imu_accel_mm_s2: [I32; 3],
    status: U32,
    last_command_seq: U32,
}

fn le_i32<const N: usize>(v: &[i32; N]) -> [I32; N] {
    v.map(I32::new)
}

fn native_i32<const N: usize>(v: &[I32; N]) -> [i32; N] {
    v.map(I32::get)
}

impl From<&State> for StateWire {
    fn from(s: &State) -> Self {
        StateWire {
            board_time_us: U64::new(s.board_time_us),
            position_urad: le_i32(&s.position_urad),
            velocity_urad_s: le_i32(&s.velocity_urad_s),
            supply_mv: U32::new(s.supply_mv),
            imu_orientation_urad: le_i32(&s.imu_orientation_urad),
            imu_rate_urad_s: le_i32(&s.imu_rate_urad_s),
            imu_accel_mm_s2: le_i32(&s.imu_accel_mm_s2),
            status: U32::new(s.status.0),
            last_command_seq: U32::new(s.last_command_seq),
        }
    }
}

impl From<&StateWire> for State {
    fn from(w: &StateWire) -> Self {
        State {
            board_time_us: w.board_time_us.get(),
            position_urad: native_i32(&w.position_urad),
            velocity_urad_s: native_i32(&w.velocity_urad_s),
            supply_mv: w.supply_mv.get(),
            imu_orientation_urad: native_i32(&w.imu_orientation_urad),
            imu_rate_urad_s: native_i32(&w.imu_rate_urad_s),
            imu_accel_mm_s2: native_i32(&w.imu_accel_mm_s2),
            status: Status(w.status.get()),
            last_command_seq: w.last_command_seq.get(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Command

/// Flag bits of a [`Command`].
///
/// Unnamed bits are reserved and carried through unchanged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct CommandFlags(pub u8);

impl CommandFlags {
    /// No flag: drivers disabled.
    pub const NONE: CommandFlags = CommandFlags(0);
    /// Bit 0: enable the motor drivers. A command without it disarms.
    pub const ARM: CommandFlags = CommandFlags(1 << 0);
    /// Bit 1: together with [`CommandFlags::ARM`], clear a latched [`Status::WATCHDOG_TIMEOUT`]
    /// so the board drives again; alone it leaves the latch set.
    pub const CLEAR_TIMEOUT: CommandFlags = CommandFlags(1 << 1);

    /// Whether every bit of `other` is set.
    pub const fn contains(self, other: CommandFlags) -> bool {
        self.0 & other.0 == other.0
    }

    /// `self` with the bits of `other` set or cleared.
    #[must_use]
    pub const fn with(self, other: CommandFlags, on: bool) -> CommandFlags {
        if on {
            CommandFlags(self.0 | other.0)
        } else {
            CommandFlags(self.0 & !other.0)
        }
    }
}

impl BitOr for CommandFlags {
    type Output = CommandFlags;
    fn bitor(self, rhs: CommandFlags) -> CommandFlags {
        CommandFlags(self.0 | rhs.0)
    }
}

impl BitOrAssign for CommandFlags {
    fn bitor_assign(&mut self, rhs: CommandFlags) {
        self.0 |= rhs.0;
    }
}

/// Command payload: PWM for every motor and the arm flags.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Command {
    /// PWM counts; ±32767 is a duty cycle of ±1.0.
    pub pwm: [i16; MOTORS],
    /// Arm / clear-timeout flags.
    pub flags: CommandFlags,
}

impl Command {
    /// Payload length in bytes.
    pub const SIZE: usize = 20;

    /// Zero PWM, drivers disabled: what to send when there is nothing to do.
    pub const DISARMED: Command = Command { pwm: [0; MOTORS], flags: CommandFlags::NONE };

    /// A command from duty cycles in [−1, 1] (clamped; NaN → 0).
    pub fn from_duty(duty: &[f64; MOTORS], flags: CommandFlags) -> Self {
        Command { pwm: duty.map(duty_to_pwm), flags }
    }

    /// The duty cycles in [−1, 1].
    pub fn duty(&self) -> [f64; MOTORS] {
        self.pwm.map(pwm_to_duty)
    }

    /// Sets the duty cycles from [−1, 1] (clamped; NaN → 0).
    pub fn set_duty(&mut self, duty: &[f64; MOTORS]) {
        self.pwm = duty.map(duty_to_pwm);
    }
}

#[derive(FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
#[repr(C)]
pub(crate) struct CommandWire {
    pwm: [I16; MOTORS],
    flags: u8,
    reserved: [u8; 3],
}

impl From<&Command> for CommandWire {
    fn from(c: &Command) -> Self {
        CommandWire { pwm: c.pwm.map(I16::new), flags: c.flags.0, reserved: [0; 3] }
    }
}

impl TryFrom<&CommandWire> for Command {
    type Error = PayloadError;
    fn try_from(w: &CommandWire) -> Result<Self, PayloadError> {
        // Strict, so that every accepted frame has exactly one meaning; a later use of these
        // bytes comes with a new PROTOCOL_VERSION.
        if w.reserved != [0; 3] {
            return Err(PayloadError::Reserved);
        }
        Ok(Command { pwm: w.pwm.map(I16::get), flags: CommandFlags(w.flags) })
    }
}

// The documented sizes are the sizes of the byte layouts.
const _: () = assert!(core::mem::size_of::<HelloWire>() == Hello::SIZE);
const _: () = assert!(core::mem::size_of::<StateWire>() == State::SIZE);
const _: () = assert!(core::mem::size_of::<CommandWire>() == Command::SIZE);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn field_offsets_match_the_doc_tables() {
        assert_eq!(offset_of!(HelloWire, version), 0);
        assert_eq!(offset_of!(HelloWire, motors), 2);
        assert_eq!(offset_of!(HelloWire, role), 3);
        assert_eq!(offset_of!(HelloWire, board_id), 4);

        assert_eq!(offset_of!(StateWire, board_time_us), 0);
        assert_eq!(offset_of!(StateWire, position_urad), 8);
        assert_eq!(offset_of!(StateWire, velocity_urad_s), 40);
        assert_eq!(offset_of!(StateWire, supply_mv), 72);
        assert_eq!(offset_of!(StateWire, imu_orientation_urad), 76);
        assert_eq!(offset_of!(StateWire, imu_rate_urad_s), 88);
        assert_eq!(offset_of!(StateWire, imu_accel_mm_s2), 100);
        assert_eq!(offset_of!(StateWire, status), 112);
        assert_eq!(offset_of!(StateWire, last_command_seq), 116);

        assert_eq!(offset_of!(CommandWire, pwm), 0);
        assert_eq!(offset_of!(CommandWire, flags), 16);
        assert_eq!(offset_of!(CommandWire, reserved), 17);
    }

    #[test]
    fn si_accessors_convert_with_documented_scaling() {
        let mut s = State::default();
        s.set_board_time_s(1.5);
        s.set_position_rad(&[0.25, -0.25, 1.0, -1.0, 0.0, 2.0, -2.0, 1e-6]);
        s.set_velocity_rad_s(&[10.0; MOTORS]);
        s.set_supply_v(24.123);
        s.set_imu_orientation_rad(&[0.1, -0.2, 3.0]);
        s.set_imu_rate_rad_s(&[-1.0, 0.5, 0.0]);
        s.set_imu_accel_m_s2(&[0.0, 0.0, -9.81]);
        assert_eq!(s.board_time_us, 1_500_000);
        assert_eq!(
            s.position_urad,
            [250_000, -250_000, 1_000_000, -1_000_000, 0, 2_000_000, -2_000_000, 1]
        );
        assert_eq!(s.velocity_urad_s, [10_000_000; MOTORS]);
        assert_eq!(s.supply_mv, 24_123);
        assert_eq!(s.imu_orientation_urad, [100_000, -200_000, 3_000_000]);
        assert_eq!(s.imu_rate_urad_s, [-1_000_000, 500_000, 0]);
        assert_eq!(s.imu_accel_mm_s2, [0, 0, -9_810]);
        assert_eq!(s.board_time_s(), 1.5);
        assert_eq!(s.position_rad()[0], 0.25);
        assert_eq!(s.supply_v(), 24.123);
        assert_eq!(s.imu_accel_m_s2()[2], -9.81);
    }

    #[test]
    fn si_setters_saturate_instead_of_panicking() {
        let mut s = State::default();
        s.set_position_rad(&[f64::NAN, f64::INFINITY, -1e20, 1e20, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(s.position_urad[..4], [0, i32::MAX, i32::MIN, i32::MAX]);
        s.set_supply_v(-3.0);
        assert_eq!(s.supply_mv, 0);
        s.set_board_time_s(f64::NAN);
        assert_eq!(s.board_time_us, 0);
    }

    #[test]
    fn flags_compose() {
        let f = CommandFlags::ARM | CommandFlags::CLEAR_TIMEOUT;
        assert!(f.contains(CommandFlags::ARM));
        assert!(!f.with(CommandFlags::ARM, false).contains(CommandFlags::ARM));
        let s = Status::NONE.with(Status::WATCHDOG_TIMEOUT, true);
        assert!(s.contains(Status::WATCHDOG_TIMEOUT));
        assert!(!s.contains(Status::ARMED));
        assert_eq!((Status::ARMED | Status::WATCHDOG_TIMEOUT).0, 0b11);
        assert!(Status::ARMED.driving());
        assert!(!Status::NONE.driving() && !Status::WATCHDOG_TIMEOUT.driving());
        assert!(!(Status::ARMED | Status::WATCHDOG_TIMEOUT).driving());
    }

    #[test]
    fn hello_check_names_the_mismatch() {
        let ours = Hello::new(Role::Board, 7);
        assert_eq!(ours.check_peer(Role::Board), Ok(()));
        assert_eq!(
            ours.check_peer(Role::Host),
            Err(HelloMismatch::Role { expected: Role::Host, got: Role::Board })
        );
        let newer = Hello { version: PROTOCOL_VERSION + 1, ..ours };
        assert_eq!(
            newer.check_peer(Role::Board),
            Err(HelloMismatch::Version { ours: PROTOCOL_VERSION, theirs: PROTOCOL_VERSION + 1 })
        );
        let fewer = Hello { motors: 4, ..ours };
        assert!(matches!(
            fewer.check_peer(Role::Board),
            Err(HelloMismatch::Motors { theirs: 4, .. })
        ));
    }
}
