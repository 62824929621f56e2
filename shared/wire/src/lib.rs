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
//! | 1           | 4    | `seq`   | u32   | sender's counter, wraps (see *Sequence numbers*)     |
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
//! a command with both [`CommandFlags::ARM`] and [`CommandFlags::CLEAR_TIMEOUT`]). Bits 2–31 are
//! reserved (bit 2 is meant for stall/brownout): sent as 0 and passed through untouched by this
//! crate.
//!
//! Signs: orientation is roll, pitch, yaw with pitch positive nose-up; the rates are the
//! derivatives of the same angles (pitch rate positive nose-up). The accelerometer reports
//! *specific force* (acceleration minus gravity) in the body frame (x forward, z up): a board at
//! rest and level reads `(0, 0, +9.81)` m/s².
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
//! disarms), bit 1 [`CommandFlags::CLEAR_TIMEOUT`] (clears a latched watchdog timeout, but only
//! together with `ARM`: `CLEAR_TIMEOUT` alone feeds the watchdog and leaves the latch set).
//! Bits 2–7 are reserved: sent as 0, passed through untouched by this crate.
//!
//! # Sequence numbers
//!
//! - **Board:** one counter for every frame it sends, hellos and states alike, starting at 0
//!   at power-up and wrapping at 2³². A gap between two received state frames is the number of
//!   frames lost; a counter that jumps back is a restarted board, not a loss.
//! - **Host:** the counter of its command frames, starting at 1, wrapping from 2³²−1 to 1 (0
//!   is never sent, so a state's `last_command_seq = 0` means "no command applied yet"). The
//!   host's hello carries the number its next command will carry and does not advance it: the
//!   gateway repeats its hello with seq 1 until the board answers, and its first command is
//!   seq 1 too.
//!
//! # Behaviour both ends implement
//!
//! This section and the tables above are the whole protocol: a board firmware that follows
//! them works with the gateway (`services/gateway`), as the simulated board
//! (`tools/fakeboard`) does.
//!
//! - **Version.** This is protocol version 1 ([`PROTOCOL_VERSION`]). Any layout change bumps
//!   it. Each side refuses a peer of another version ([`Hello::check_peer`]); the gateway, once
//!   it refused a board, sends it nothing more and exits with an error naming both versions.
//! - **Handshake.** The board sends its hello once at power-up and answers every host hello
//!   with one (also a host hello it refuses, so that the host learns why). The host sends its
//!   hello when it opens the port and repeats it (the gateway: every `hello_timeout_ms`) until
//!   a board hello arrives. The host ignores state frames until it has accepted a board hello.
//!   The board does not wait for the handshake: it streams states from power-up, and it
//!   applies every valid command it receives, also one that comes before any hello.
//! - **Rate.** The board sends one state frame per control period (1 ms). The host answers
//!   each state frame with exactly one command frame.
//! - **Watchdog.** The board's watchdog runs from power-up (power-up counts as a command):
//!   after its timeout (50 ms on the simulated board) without a valid command it forces zero
//!   PWM and latches [`Status::WATCHDOG_TIMEOUT`]. A host that connects late therefore finds it
//!   latched and must send `ARM | CLEAR_TIMEOUT`. Every valid command feeds the watchdog,
//!   whatever its flags; the board is armed while the last command had `ARM` and no timeout is
//!   latched, and drives zero PWM otherwise.
//! - **Host safety.** The gateway sends zero PWM when it has no fresh command (its
//!   `command_timeout_ms`, with a hard cap in host time, `command_hold_max_ms`). Such a zeroed
//!   command keeps `ARM` if the last real command had it, so that the drivers resume at once
//!   when commands come back; a command source that wants the drivers off sends a command
//!   without `ARM`. When the gateway stops it sends one last command with zero PWM and no
//!   `ARM`.
//! - **Silence.** A host that receives no frame for a long time (the gateway:
//!   `silence_timeout_ms`) treats the board as restarted: it says so and handshakes again.
//! - **Bad frames.** Each side counts and skips every frame it cannot check, and
//!   resynchronises at the next `0x00` (*Framing*).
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
