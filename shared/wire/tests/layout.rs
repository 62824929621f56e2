//! The byte tables in the crate docs are the bytes on the wire.
//!
//! The tables are parsed out of `src/lib.rs` and checked against frames the crate encodes, so
//! editing a layout without its table (or the other way round) fails here.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_wire::{
    encode, Command, CommandFlags, Frame, Hello, Kind, Role, State, Status, MAX_FRAME, MOTORS,
    PROTOCOL_VERSION,
};

const LIB_RS: &str = include_str!("../src/lib.rs");

#[derive(Debug)]
struct Row {
    offset: String,
    size: usize,
    field: String,
    ty: String,
}

/// The rows of the first table after the doc line that starts with `heading`.
fn table(heading: &str) -> Vec<Vec<String>> {
    let lines: Vec<&str> =
        LIB_RS.lines().map(|l| l.strip_prefix("//!").unwrap_or("").trim()).collect();
    let start = lines
        .iter()
        .position(|l| l.starts_with(heading))
        .unwrap_or_else(|| panic!("no doc heading {heading:?}"));
    lines[start..]
        .iter()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2) // header and separator
        .map(|l| {
            l.trim_matches('|').split('|').map(|c| c.trim().trim_matches('`').to_string()).collect()
        })
        .collect()
}

fn layout_rows(heading: &str) -> Vec<Row> {
    table(heading)
        .into_iter()
        .map(|c| Row {
            offset: c[0].clone(),
            size: c[1].parse().unwrap_or_else(|_| panic!("size in {c:?}")),
            field: c[2].clone(),
            ty: c[3].clone(),
        })
        .collect()
}

/// Size of a documented type such as `u32` or `[i32; 8]`.
fn type_size(ty: &str) -> usize {
    let scalar = |t: &str| match t {
        "u8" => 1,
        "u16" | "i16" => 2,
        "u32" | "i32" => 4,
        "u64" => 8,
        other => panic!("undocumented type {other}"),
    };
    match ty.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
        Some(array) => {
            let (elem, n) = array.split_once(';').expect("array type");
            scalar(elem.trim()) * n.trim().parse::<usize>().expect("array length")
        }
        None => scalar(ty),
    }
}

/// The payload of `frame` as it is on the wire: un-stuffed, without header and CRC.
fn wire_payload(frame: &Frame, seq: u32) -> Vec<u8> {
    let body = wire_body(frame, seq);
    body[5..body.len() - 4].to_vec()
}

fn wire_body(frame: &Frame, seq: u32) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(frame, seq, &mut buf).unwrap();
    let mut body = [0u8; MAX_FRAME];
    let report = cobs::decode(&buf[1..n - 1], &mut body).unwrap();
    body[..report.frame_size()].to_vec()
}

fn le<const N: usize, T: Copy>(values: &[T; N], bytes: impl Fn(T) -> Vec<u8>) -> Vec<u8> {
    values.iter().flat_map(|&v| bytes(v)).collect()
}

/// Checks a payload table: contiguous rows, sizes that match the types, a total that matches
/// the heading and the kind, and every field's bytes where the table says.
fn check_payload(heading: &str, kind: Kind, frame: Frame, field_bytes: impl Fn(&str) -> Vec<u8>) {
    let rows = layout_rows(heading);
    assert!(!rows.is_empty(), "{heading}: empty table");
    let payload = wire_payload(&frame, 0x1234_5678);
    let mut offset = 0;
    for row in &rows {
        assert_eq!(row.offset, offset.to_string(), "{heading}: {} offset", row.field);
        assert_eq!(row.size, type_size(&row.ty), "{heading}: {} size vs type", row.field);
        assert_eq!(
            payload[offset..offset + row.size],
            field_bytes(&row.field),
            "{heading}: bytes of {}",
            row.field
        );
        offset += row.size;
    }
    assert_eq!(offset, kind.payload_len(), "{heading}: table total vs kind");
    assert_eq!(payload.len(), kind.payload_len());
    let announced = format!("(kind {:#04x}, {} bytes)", kind as u8, kind.payload_len());
    assert!(heading_line(heading).contains(&announced), "{heading} should say {announced}");
}

fn heading_line(heading: &str) -> &'static str {
    LIB_RS.lines().find(|l| l.contains(heading)).unwrap()
}

#[test]
fn hello_table_matches_the_wire() {
    let hello = Hello { version: 0x0102, motors: 0x03, role: Role::Host, board_id: 0x0405_0607 };
    check_payload("### Hello payload", Kind::Hello, Frame::Hello(hello), |field| match field {
        "version" => hello.version.to_le_bytes().to_vec(),
        "motors" => vec![hello.motors],
        "role" => vec![1],
        "board_id" => hello.board_id.to_le_bytes().to_vec(),
        other => panic!("undocumented field {other}"),
    });
    assert_eq!(Hello::new(Role::Board, 0).version, PROTOCOL_VERSION);
    assert_eq!(Hello::new(Role::Board, 0).motors as usize, MOTORS);
}

#[test]
fn state_table_matches_the_wire() {
    // Distinct values everywhere, so a swapped or shifted field shows.
    let s = State {
        board_time_us: 0x0102_0304_0506_0708,
        position_urad: core::array::from_fn(|i| 0x1000_0000 + i as i32),
        velocity_urad_s: core::array::from_fn(|i| -0x2000_0000 - i as i32),
        supply_mv: 0x3031_3233,
        imu_orientation_urad: [0x4000_0001, 0x4000_0002, 0x4000_0003],
        imu_rate_urad_s: [0x5000_0001, 0x5000_0002, 0x5000_0003],
        imu_accel_mm_s2: [0x6000_0001, 0x6000_0002, -0x6000_0003],
        status: Status(0x7071_7273),
        last_command_seq: 0x8081_8283,
    };
    let i32s = |v: i32| v.to_le_bytes().to_vec();
    check_payload("### State payload", Kind::State, Frame::State(s), |field| match field {
        "board_time_us" => s.board_time_us.to_le_bytes().to_vec(),
        "position_urad" => le(&s.position_urad, i32s),
        "velocity_urad_s" => le(&s.velocity_urad_s, i32s),
        "supply_mv" => s.supply_mv.to_le_bytes().to_vec(),
        "imu_orientation_urad" => le(&s.imu_orientation_urad, i32s),
        "imu_rate_urad_s" => le(&s.imu_rate_urad_s, i32s),
        "imu_accel_mm_s2" => le(&s.imu_accel_mm_s2, i32s),
        "status" => s.status.0.to_le_bytes().to_vec(),
        "last_command_seq" => s.last_command_seq.to_le_bytes().to_vec(),
        other => panic!("undocumented field {other}"),
    });
    assert_eq!(State::SIZE, 120);
}

#[test]
fn command_table_matches_the_wire() {
    let c = Command {
        pwm: core::array::from_fn(|i| 0x0F00 * i as i16 - 0x4000),
        flags: CommandFlags::ARM | CommandFlags::CLEAR_TIMEOUT,
    };
    check_payload("### Command payload", Kind::Command, Frame::Command(c), |field| match field {
        "pwm" => le(&c.pwm, |v: i16| v.to_le_bytes().to_vec()),
        "flags" => vec![0b11],
        "reserved" => vec![0; 3],
        other => panic!("undocumented field {other}"),
    });
    assert_eq!(Command::SIZE, 20);
}

#[test]
fn flag_bits_are_the_documented_ones() {
    assert_eq!(Status::ARMED.0, 1 << 0);
    assert_eq!(Status::WATCHDOG_TIMEOUT.0, 1 << 1);
    assert_eq!(CommandFlags::ARM.0, 1 << 0);
    assert_eq!(CommandFlags::CLEAR_TIMEOUT.0, 1 << 1);
}

#[test]
fn frame_header_table_matches_the_wire() {
    let rows = table("Before COBS, the body is");
    let fields: Vec<&str> = rows.iter().map(|r| r[2].as_str()).collect();
    assert_eq!(fields, ["kind", "seq", "payload", "crc"]);
    assert_eq!((rows[0][0].as_str(), rows[0][1].as_str()), ("0", "1"));
    assert_eq!((rows[1][0].as_str(), rows[1][1].as_str()), ("1", "4"));
    assert_eq!((rows[2][0].as_str(), rows[2][1].as_str()), ("5", "N"));
    assert_eq!((rows[3][0].as_str(), rows[3][1].as_str()), ("5 + N", "4"));

    let frame = Frame::Command(Command::DISARMED);
    let body = wire_body(&frame, 0xA1B2_C3D4);
    assert_eq!(body[0], Kind::Command as u8);
    assert_eq!(body[1..5], 0xA1B2_C3D4u32.to_le_bytes());
    let n = Kind::Command.payload_len();
    assert_eq!(body.len(), 5 + n + 4);
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISCSI).checksum(&body[..5 + n]);
    assert_eq!(body[5 + n..], crc.to_le_bytes());
}

#[test]
fn kinds_table_matches_the_crate() {
    let rows = table("# Kinds");
    assert_eq!(rows.len(), Kind::ALL.len());
    for (row, kind) in rows.iter().zip(Kind::ALL) {
        assert!(row[0].contains(&format!("{kind:?}")), "{row:?} vs {kind:?}");
        assert_eq!(row[1], format!("{:#04x}", kind as u8));
        assert_eq!(row[3], kind.payload_len().to_string());
        assert_eq!(row[4], kind.wire_len().to_string());
    }
}

#[test]
fn golden_command_frame() {
    // One frame spelled out byte by byte: a change to the encoding breaks board compatibility
    // and must be deliberate (bump PROTOCOL_VERSION and update this).
    let frame =
        Frame::Command(Command { pwm: [1, -1, 0, 0, 0, 0, 0, 0x0100], flags: CommandFlags::ARM });
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(&frame, 2, &mut buf).unwrap();
    let expected = golden();
    assert_eq!(buf[..n], expected[..], "got {:02x?}", &buf[..n]);
}

fn golden() -> Vec<u8> {
    // Built here from the documented rules, independently of the crate's encoder.
    let mut body = vec![0x03, 2, 0, 0, 0];
    body.extend_from_slice(&[1, 0, 0xFF, 0xFF, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x00, 0x01]);
    body.extend_from_slice(&[0x01, 0, 0, 0]);
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISCSI).checksum(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    // COBS by hand: each zero becomes the distance to the next zero (or to the end + 1).
    let mut stuffed = vec![0u8];
    let mut code_at = 0;
    for &b in &body {
        if b == 0 {
            stuffed[code_at] = (stuffed.len() - code_at) as u8;
            code_at = stuffed.len();
            stuffed.push(0);
        } else {
            stuffed.push(b);
        }
    }
    stuffed[code_at] = (stuffed.len() - code_at) as u8;
    [vec![0], stuffed, vec![0]].concat()
}
