//! The serial protocol between the host gateway and the motor board.
//!
//! `#![no_std]` and allocation-free, so the board's firmware can use the same crate as the host:
//! one definition of the bytes on the wire, not two that drift apart.
//!
//! # Framing
//!
//! Each frame on the wire is
//!
//! ```text
//! 0x00, COBS(kind, seq, payload, crc), 0x00
//! ```
//!
//! COBS (consistent overhead byte stuffing) removes every `0x00` from the body, so `0x00` only
//! ever marks a frame boundary. The leading zero means that garbage sent before a frame (line
//! noise, the tail of a frame the receiver joined half-way) ends at that zero instead of being
//! glued onto the frame and destroying it. Two zeros in a row therefore just delimit an empty
//! frame, which is normal and ignored.
//!
//! Before COBS, the body is (all multi-byte values little-endian):
//!
//! | offset      | size | field   | type  | meaning                                              |
//! |-------------|------|---------|-------|------------------------------------------------------|
//! | 0           | 1    | `kind`  | u8    | payload kind: see [`Kind`]                           |
//! | 1           | 4    | `seq`   | u32   | sender's frame counter, wraps; gaps = frames lost    |
//! | 5           | N    | payload |       | fixed layout and length N per kind (tables below)    |
//! | 5 + N       | 4    | `crc`   | u32   | CRC-32C (Castagnoli, `crc::CRC_32_ISCSI`) of 0..5+N  |
//!
//! Every body is shorter than 254 bytes, so COBS adds exactly one byte and a frame of kind `k`
//! is always [`Kind::wire_len`] bytes on the wire (payload + 12). [`MAX_FRAME`] is the largest.
//!
//! A receiver rejects, counts ([`DecoderStats`]) and skips a frame whose COBS is invalid, whose
//! CRC does not match, whose kind it does not know, whose length is not that of its kind, or
//! whose payload breaks a rule below (an unknown role, non-zero padding). It never yields a
//! frame it did not check.
//!
//! # Kinds
//!
//! | kind | value  | direction    | payload bytes | on the wire |
//! |------|--------|--------------|---------------|-------------|
//! | [`Hello`]   | `0x01` | both         | 8             | 20          |
//! | [`State`]   | `0x02` | board → host | 120           | 132         |
//! | [`Command`] | `0x03` | host → board | 20            | 32          |
//!
//! At 1 kHz the 132-byte state frame is 1.32 Mbit/s with 8N1 framing: hence the default of
//! 3 Mbaud.
//!
//! ### Hello payload (kind 0x01, 8 bytes)
//!
//! Sent by each side when it starts (and the gateway may repeat it), so both can refuse a peer
//! that speaks another protocol version ([`Hello::check_peer`]). Its layout is frozen across
//! versions: a peer of any version can always read the version number to report the mismatch.
//!
//! | offset | size | field      | type | unit | scaling                                        |
//! |--------|------|------------|------|------|------------------------------------------------|
//! | 0      | 2    | `version`  | u16  | –    | [`PROTOCOL_VERSION`] of the sender             |
//! | 2      | 1    | `motors`   | u8   | –    | motor count of the sender, [`MOTORS`]          |
//! | 3      | 1    | `role`     | u8   | –    | 0 = board, 1 = host; other values are rejected |
//! | 4      | 4    | `board_id` | u32  | –    | the board's unique id; a host sends 0          |
//!
//! ### State payload (kind 0x02, 120 bytes)
//!
//! Board → host, once per control period (1 kHz). Fixed point so that the board needs no
//! floating point to fill it; [`State`] converts to and from SI units in `f64`.
//!
//! | offset | size | field                  | type     | unit   | scaling                              |
//! |--------|------|------------------------|----------|--------|--------------------------------------|
//! | 0      | 8    | `board_time_us`        | u64      | µs     | 1 = 1 µs since the board started     |
//! | 8      | 32   | `position_urad`        | [i32; 8] | µrad   | 1 = 1e-6 rad, raw motor angle        |
//! | 40     | 32   | `velocity_urad_s`      | [i32; 8] | µrad/s | 1 = 1e-6 rad/s, raw motor rate       |
//! | 72     | 4    | `supply_mv`            | u32      | mV     | 1 = 1e-3 V, motor supply voltage     |
//! | 76     | 12   | `imu_orientation_urad` | [i32; 3] | µrad   | 1 = 1e-6 rad; roll, pitch, yaw       |
//! | 88     | 12   | `imu_rate_urad_s`      | [i32; 3] | µrad/s | 1 = 1e-6 rad/s; body-frame x, y, z   |
//! | 100    | 12   | `imu_accel_mm_s2`      | [i32; 3] | mm/s²  | 1 = 1e-3 m/s²; body-frame x, y, z    |
//! | 112    | 4    | `status`               | u32      | flags  | [`Status`] bits                      |
//! | 116    | 4    | `last_command_seq`     | u32      | –      | `seq` of the last command applied    |
//!
//! "Raw motor" means the motor's own frame (the encoder's zero and direction), before any leg
//! calibration: the host owns that mapping. `last_command_seq` lets the host measure the round
//! trip of a command without a clock shared with the board.
//!
//! `status` bits: bit 0 [`Status::ARMED`] (drivers enabled), bit 1 [`Status::WATCHDOG_TIMEOUT`]
//! (no valid command for the board's timeout: PWM forced to zero, latched until the host sends
//! [`CommandFlags::CLEAR_TIMEOUT`]). Bits 2–31 are reserved (bit 2 is meant for stall/brownout):
//! sent as 0 and passed through untouched by this crate.
//!
//! ### Command payload (kind 0x03, 20 bytes)
//!
//! Host → board, once per control period. The board applies it at once; after its watchdog
//! timeout without a valid command it zeroes the PWM and latches [`Status::WATCHDOG_TIMEOUT`].
//!
//! | offset | size | field      | type     | unit  | scaling                                        |
//! |--------|------|------------|----------|-------|------------------------------------------------|
//! | 0      | 16   | `pwm`      | [i16; 8] | duty  | ±32767 = ±1.0 duty cycle; −32768 reads as −1.0 |
//! | 16     | 1    | `flags`    | u8       | flags | [`CommandFlags`] bits                          |
//! | 17     | 3    | `reserved` | [u8; 3]  | –     | padding to 20 bytes; must be 0, else rejected  |
//!
//! `flags` bits: bit 0 [`CommandFlags::ARM`] (drivers enabled while set; a command without it
//! disarms), bit 1 [`CommandFlags::CLEAR_TIMEOUT`] (re-arm after a watchdog latch). Bits 2–7 are
//! reserved: sent as 0, passed through untouched by this crate.
//!
//! # Use
//!
//! [`encode()`] writes one delimited frame into a caller's buffer; [`Decoder`] takes the byte
//! stream in chunks of any size and yields the valid frames:
//!
//! ```
//! use proprio_wire::{encode, Command, CommandFlags, Decoder, Frame, MAX_FRAME};
//!
//! let cmd = Command::from_duty(&[0.5; 8], CommandFlags::ARM);
//! let mut buf = [0u8; MAX_FRAME];
//! let n = encode(&Frame::Command(cmd), 42, &mut buf)?;
//!
//! let mut decoder = Decoder::new();
//! let mut got = None;
//! for chunk in buf[..n].chunks(7) {
//!     decoder.feed(chunk, |frame, seq| got = Some((frame, seq)));
//! }
//! assert_eq!(got, Some((Frame::Command(cmd), 42)));
//! assert_eq!(decoder.stats().frames_ok, 1);
//! # Ok::<(), proprio_wire::EncodeError>(())
//! ```

#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod decode;
pub mod encode;
pub mod fixed;
pub mod frame;
pub mod payload;

pub use decode::{decode_body, Decoder, DecoderStats};
pub use encode::{encode, EncodeError};
pub use frame::{Frame, FrameError, Kind};
pub use payload::{Command, CommandFlags, Hello, HelloMismatch, Role, State, Status};

/// Version of this protocol, carried by [`Hello`]. Any change to a layout bumps it.
pub const PROTOCOL_VERSION: u16 = 1;

/// Motors per board: the length of the position, velocity and PWM arrays.
pub const MOTORS: usize = 8;

/// Largest frame on the wire, both `0x00` delimiters included: a buffer this long holds any
/// frame [`encode()`] writes.
pub const MAX_FRAME: usize = frame::max_wire_len();
