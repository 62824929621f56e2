//! The JSON form of each topic's messages and its JSON Schema (MCAP `jsonschema`), so that a
//! generic viewer (Foxglove) can show the fields.
//!
//! The bus payloads are plain `#[repr(C)]` structs without serde; their JSON mapping lives here,
//! as serde "remote" definitions that mirror each struct field by field (the compiler checks the
//! mirror: a field added to a payload and not here fails to build). The exceptions are
//! [`LatencyStats`] and [`CommandLag`], which the services' reports and `summary.json` share
//! and which carry their own serde, with the same rules. Field names are the
//! structs' own. Non-finite numbers, which JSON cannot carry, are written as `null` and read
//! back as NaN (so ±∞ come back as NaN too). Truth events are the simulator's own serde form,
//! wrapped with a flat summary (`kind`, `leg`, `feature`) for viewers and readers.

use proprio_bus::{
    BehaviorStatus, Command, CommandLag, Detection, LatencyStats, LinkHealth, Residuals, State,
    TerrainEstimate, LAG_TICKS, NUM_LEGS, NUM_MOTORS, TERRAIN_STEPS,
};
use proprio_sim::{Event, TruthEvent};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

/// `f64` that writes non-finite values as `null` and reads `null` as NaN.
mod num {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// `[f64; N]` with [`num`]'s rule for each element.
mod nums {
    use serde::de::Error as _;
    use serde::ser::SerializeSeq;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<const N: usize, S: Serializer>(v: &[f64; N], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(N))?;
        for x in v {
            if x.is_finite() {
                seq.serialize_element(x)?;
            } else {
                seq.serialize_element(&Option::<f64>::None)?;
            }
        }
        seq.end()
    }

    pub fn deserialize<'de, const N: usize, D: Deserializer<'de>>(
        d: D,
    ) -> Result<[f64; N], D::Error> {
        let v = Vec::<Option<f64>>::deserialize(d)?;
        if v.len() != N {
            return Err(D::Error::invalid_length(v.len(), &format!("{N} numbers").as_str()));
        }
        let mut out = [f64::NAN; N];
        for (o, x) in out.iter_mut().zip(v) {
            *o = x.unwrap_or(f64::NAN);
        }
        Ok(out)
    }
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "State", deny_unknown_fields)]
pub(crate) struct StateDef {
    seq: u64,
    board_time_us: u64,
    #[serde(with = "nums")]
    theta: [f64; NUM_MOTORS],
    #[serde(with = "nums")]
    dtheta: [f64; NUM_MOTORS],
    #[serde(with = "num")]
    supply_v: f64,
    #[serde(with = "nums")]
    imu_orientation: [f64; 3],
    #[serde(with = "nums")]
    imu_rate: [f64; 3],
    #[serde(with = "nums")]
    imu_accel: [f64; 3],
    board_status: u32,
    last_command_seq: u32,
    received_ns: u64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Command", deny_unknown_fields)]
pub(crate) struct CommandDef {
    seq: u64,
    #[serde(with = "nums")]
    pwm: [f64; NUM_MOTORS],
    arm: u8,
    rearm: u8,
    state_seq: u64,
    computed_ns: u64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Detection", deny_unknown_fields)]
pub(crate) struct DetectionDef {
    #[serde(with = "num")]
    t_s: f64,
    #[serde(with = "num")]
    r_pos: f64,
    #[serde(with = "num")]
    r_vel: f64,
    seq: u64,
    leg: u8,
    kind: u8,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Residuals", deny_unknown_fields)]
pub(crate) struct ResidualsDef {
    seq: u64,
    time_ns: u64,
    #[serde(with = "nums")]
    offline_r_pos: [f64; NUM_LEGS],
    #[serde(with = "nums")]
    offline_r_vel: [f64; NUM_LEGS],
    #[serde(with = "nums")]
    online_r_pos: [f64; NUM_LEGS],
    #[serde(with = "nums")]
    online_r_vel: [f64; NUM_LEGS],
    #[serde(with = "nums")]
    prediction_theta: [f64; NUM_MOTORS],
    #[serde(with = "nums")]
    prediction_dtheta: [f64; NUM_MOTORS],
    #[serde(with = "nums")]
    toe_force: [f64; NUM_MOTORS],
    #[serde(with = "DetectionDef")]
    detection: Detection,
    detections_total: u64,
    offline_valid: u8,
    online_valid: u8,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "BehaviorStatus", deny_unknown_fields)]
pub(crate) struct BehaviorDef {
    seq: u64,
    time_ns: u64,
    #[serde(with = "num")]
    gait_time_s: f64,
    #[serde(with = "nums")]
    phase: [f64; NUM_LEGS],
    #[serde(with = "nums")]
    expect_touchdown_s: [f64; NUM_LEGS],
    #[serde(with = "nums")]
    target_theta: [f64; NUM_MOTORS],
    #[serde(with = "num")]
    kp: f64,
    #[serde(with = "num")]
    kd: f64,
    #[serde(with = "num")]
    supply_v: f64,
    mode: u8,
    gait: u8,
    in_expected_flight: [u8; NUM_LEGS],
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "LinkHealth", deny_unknown_fields)]
pub(crate) struct LinkDef {
    frames_ok: u64,
    crc_errors: u64,
    malformed: u64,
    oversize: u64,
    unknown_kind: u64,
    resyncs: u64,
    seq_gaps: u64,
    duplicates: u64,
    commands_sent: u64,
    commands_zeroed_by_timeout: u64,
    board_status: u32,
    port_open: u8,
    /// `LatencyStats` carries its own serde (null for non-finite, unknown keys refused).
    round_trip_us: LatencyStats,
    frame_in_to_out_us: LatencyStats,
    answers_waited_out: u64,
    /// `CommandLag` carries its own serde too.
    command_lag: CommandLag,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "TerrainEstimate", deny_unknown_fields)]
pub(crate) struct TerrainDef {
    seq: u64,
    time_ns: u64,
    board_time_us: u64,
    measurements: u64,
    #[serde(with = "num")]
    body_x: f64,
    standing_on: [u32; 2],
    steps: u32,
    #[serde(with = "nums")]
    riser_x: [f64; TERRAIN_STEPS],
    #[serde(with = "nums")]
    riser_x_sd: [f64; TERRAIN_STEPS],
    #[serde(with = "nums")]
    tread_z: [f64; TERRAIN_STEPS],
    #[serde(with = "nums")]
    tread_z_sd: [f64; TERRAIN_STEPS],
}

/// The flat summary of a truth event written beside it for viewers: what happened
/// (`ToeFirstContact`, `BodyContact`, `StairsClimbed` or `Fell`) and what was touched
/// (`Riser(2)`, `Tread(1)`, `Obstacle(0)`, …), the reason of a fall, or the tread climbed to.
/// Readers take the event itself.
fn truth_summary(e: &TruthEvent) -> (&'static str, String) {
    match e.event {
        Event::ToeFirstContact { kind, .. } => ("ToeFirstContact", format!("{kind:?}")),
        Event::BodyContact { kind } => ("BodyContact", format!("{kind:?}")),
        Event::StairsClimbed { tread } => ("StairsClimbed", format!("tread {tread}")),
        Event::Fell { reason } => ("Fell", format!("{reason:?}")),
    }
}

/// The JSON document of `/truth` messages: the event with its flat summary.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TruthJson {
    #[serde(with = "num")]
    time_s: f64,
    kind: String,
    leg: Option<u8>,
    feature: Option<String>,
    /// The simulator's own serde form of the event.
    event: Event,
}

pub(crate) fn write_truth(buf: &mut Vec<u8>, e: &TruthEvent) -> serde_json::Result<()> {
    let (kind, feature) = truth_summary(e);
    serde_json::to_writer(
        buf,
        &TruthJson {
            time_s: e.time_s,
            kind: kind.to_owned(),
            leg: e.leg().and_then(|l| u8::try_from(l).ok()),
            feature: Some(feature),
            event: e.event,
        },
    )
}

/// A `/truth` message back as the simulator's event (its flat summary is not read).
pub(crate) fn read_truth(data: &[u8]) -> serde_json::Result<TruthEvent> {
    let j: TruthJson = serde_json::from_slice(data)?;
    Ok(TruthEvent { time_s: j.time_s, event: j.event })
}

/// Serialises `value` with a remote definition's `serialize` into `buf` (cleared first).
macro_rules! write_with {
    ($def:ident, $buf:expr, $value:expr) => {{
        let buf: &mut Vec<u8> = $buf;
        buf.clear();
        $def::serialize($value, &mut serde_json::Serializer::new(buf))
    }};
}
pub(crate) use write_with;

/// Deserialises `data` with a remote definition's `deserialize`, rejecting trailing bytes.
macro_rules! read_with {
    ($def:ident, $data:expr) => {{
        let mut de = serde_json::Deserializer::from_slice($data);
        $def::deserialize(&mut de).and_then(|v| de.end().map(|()| v))
    }};
}
pub(crate) use read_with;

// ---- Schemas ----

/// The shape of one field, for writing its JSON Schema.
#[derive(Clone, Copy)]
enum F {
    /// Unsigned integer.
    Uint,
    /// Number, `null` when not finite.
    Num,
    /// `n` numbers (each `null` when not finite).
    Nums(usize),
    /// `n` unsigned integers.
    Uints(usize),
    /// An optional string.
    OptStr,
    /// A string.
    Str,
    /// An optional unsigned integer.
    OptUint,
    /// A nested object.
    Obj(&'static [(&'static str, F, &'static str)]),
    /// Anything (the simulator's own event form).
    Any,
}

fn field_schema(f: F, description: &str) -> Value {
    let num = json!({ "type": ["number", "null"] });
    let mut v = match f {
        F::Uint => json!({ "type": "integer", "minimum": 0 }),
        F::Num => num,
        F::Nums(n) => json!({ "type": "array", "items": num, "minItems": n, "maxItems": n }),
        F::Uints(n) => json!({
            "type": "array",
            "items": { "type": "integer", "minimum": 0 },
            "minItems": n,
            "maxItems": n
        }),
        F::OptStr => json!({ "type": ["string", "null"] }),
        F::Str => json!({ "type": "string" }),
        F::OptUint => json!({ "type": ["integer", "null"], "minimum": 0 }),
        F::Obj(fields) => object_schema(fields),
        F::Any => json!({}),
    };
    if !description.is_empty() {
        v["description"] = Value::from(description);
    }
    v
}

fn object_schema(fields: &[(&str, F, &str)]) -> Value {
    let properties: serde_json::Map<String, Value> =
        fields.iter().map(|(name, f, d)| (name.to_string(), field_schema(*f, d))).collect();
    let required: Vec<Value> = fields.iter().map(|(name, ..)| Value::from(*name)).collect();
    json!({ "type": "object", "properties": properties, "required": required })
}

const M: usize = NUM_MOTORS;
const L: usize = NUM_LEGS;

const STATE: &[(&str, F, &str)] = &[
    ("seq", F::Uint, "board frame sequence"),
    ("board_time_us", F::Uint, "board clock, µs"),
    ("theta", F::Nums(M), "model angles, rad, index 2·leg + joint"),
    ("dtheta", F::Nums(M), "model rates, rad/s"),
    ("supply_v", F::Num, "supply, V"),
    ("imu_orientation", F::Nums(3), "roll, pitch, yaw, rad"),
    ("imu_rate", F::Nums(3), "rad/s"),
    ("imu_accel", F::Nums(3), "body frame, m/s²"),
    ("board_status", F::Uint, ""),
    ("last_command_seq", F::Uint, ""),
    ("received_ns", F::Uint, "host CLOCK_MONOTONIC, ns"),
];

const COMMAND: &[(&str, F, &str)] = &[
    ("seq", F::Uint, ""),
    ("pwm", F::Nums(M), "duty in [-1, 1], index 2·leg + joint"),
    ("arm", F::Uint, "1 = drivers enabled"),
    ("rearm", F::Uint, "1 = clear the board's latched timeout"),
    ("state_seq", F::Uint, "State.seq this command was computed from"),
    ("computed_ns", F::Uint, "host CLOCK_MONOTONIC, ns"),
];

const DETECTION: &[(&str, F, &str)] = &[
    ("t_s", F::Num, "board time of the triggering sample, s"),
    ("r_pos", F::Num, "rad"),
    ("r_vel", F::Num, "rad/s"),
    ("seq", F::Uint, "State.seq of the triggering sample"),
    ("leg", F::Uint, "0 FL, 1 FR, 2 RL, 3 RR"),
    ("kind", F::Uint, "0 none, 1 stair, 2 obstacle, 3 touchdown"),
];

const RESIDUALS: &[(&str, F, &str)] = &[
    ("seq", F::Uint, ""),
    ("time_ns", F::Uint, "host CLOCK_MONOTONIC, ns"),
    ("offline_r_pos", F::Nums(L), "rad, per leg"),
    ("offline_r_vel", F::Nums(L), "rad/s, per leg"),
    ("online_r_pos", F::Nums(L), "rad, per leg"),
    ("online_r_vel", F::Nums(L), "rad/s, per leg"),
    ("prediction_theta", F::Nums(M), "rad"),
    ("prediction_dtheta", F::Nums(M), "rad/s"),
    ("toe_force", F::Nums(M), "(Fx, Fz) per leg, leg frame, N"),
    ("detection", F::Obj(DETECTION), "most recent detection"),
    ("detections_total", F::Uint, ""),
    ("offline_valid", F::Uint, ""),
    ("online_valid", F::Uint, ""),
];

const BEHAVIOR: &[(&str, F, &str)] = &[
    ("seq", F::Uint, ""),
    ("time_ns", F::Uint, "host CLOCK_MONOTONIC, ns"),
    ("gait_time_s", F::Num, "s"),
    ("phase", F::Nums(L), "[0, 1) per leg"),
    ("expect_touchdown_s", F::Nums(L), "gait time, s; negative = none"),
    ("target_theta", F::Nums(M), "PD targets, rad"),
    ("kp", F::Num, "PWM/rad"),
    ("kd", F::Num, "PWM/(rad/s)"),
    ("supply_v", F::Num, "V"),
    (
        "mode",
        F::Uint,
        "0 stand, 1 trot, 2 bound front, 3 bound rear, 4 recover, 5 tread trot, 6 exit, 7 done",
    ),
    ("gait", F::Uint, "0 none, 1 ground trot, 2 tread trot, 3 bound"),
    ("in_expected_flight", F::Uints(L), "1 = leg expected in the air"),
];

const LATENCY: &[(&str, F, &str)] = &[
    ("p50", F::Num, "µs"),
    ("p99", F::Num, "µs"),
    ("p999", F::Num, "µs"),
    ("max", F::Num, "µs"),
    ("count", F::Uint, ""),
];

const LINK: &[(&str, F, &str)] = &[
    ("frames_ok", F::Uint, ""),
    ("crc_errors", F::Uint, ""),
    ("malformed", F::Uint, ""),
    ("oversize", F::Uint, ""),
    ("unknown_kind", F::Uint, ""),
    ("resyncs", F::Uint, ""),
    ("seq_gaps", F::Uint, ""),
    ("duplicates", F::Uint, ""),
    ("commands_sent", F::Uint, ""),
    ("commands_zeroed_by_timeout", F::Uint, ""),
    ("board_status", F::Uint, ""),
    ("port_open", F::Uint, ""),
    ("round_trip_us", F::Obj(LATENCY), "command sent → board applied"),
    ("frame_in_to_out_us", F::Obj(LATENCY), "state in → command out"),
    (
        "answers_waited_out",
        F::Uint,
        "states answered with the newest command after the answer wait ran out",
    ),
    ("command_lag", F::Obj(LAG), "board ticks from a state to the answer's command acting"),
];

const LAG: &[(&str, F, &str)] = &[
    (
        "ticks",
        F::Uints(LAG_TICKS),
        "states answered per lag n = answered seq + 1 − command's state_seq: 1 same cycle, 2 the \
         command of the state before",
    ),
    ("beyond", F::Uint, "lags of 8 ticks or more"),
    ("none", F::Uint, "states answered with zero PWM, no fresh command"),
];

const TERRAIN: &[(&str, F, &str)] = &[
    ("seq", F::Uint, "numbered by the behavior"),
    ("time_ns", F::Uint, "host CLOCK_MONOTONIC when published, ns"),
    ("board_time_us", F::Uint, "board time of the state of the last measurement, µs"),
    ("measurements", F::Uint, "riser contacts and landings so far"),
    ("body_x", F::Num, "leg odometry: body centre ahead of its start, m"),
    ("standing_on", F::Uints(2), "step of the front and the rear pair, 0 = floor"),
    ("steps", F::Uint, "steps known"),
    ("riser_x", F::Nums(TERRAIN_STEPS), "riser face per step, m ahead of the start"),
    ("riser_x_sd", F::Nums(TERRAIN_STEPS), "its standard error, m"),
    ("tread_z", F::Nums(TERRAIN_STEPS), "tread height per step, m above the floor"),
    ("tread_z_sd", F::Nums(TERRAIN_STEPS), "its standard error, m"),
];

const TRUTH: &[(&str, F, &str)] = &[
    ("time_s", F::Num, "simulated time, s"),
    ("kind", F::Str, "ToeFirstContact, BodyContact, StairsClimbed or Fell"),
    ("leg", F::OptUint, "toe events: 0 FL, 1 FR, 2 RL, 3 RR"),
    ("feature", F::OptStr, "what was touched, or why it fell"),
    ("event", F::Any, "the simulator's event"),
];

const COUNTS: &[(&str, F, &str)] = &[
    ("state", F::Uint, ""),
    ("command", F::Uint, ""),
    ("residuals", F::Uint, ""),
    ("behavior", F::Uint, ""),
    ("link", F::Uint, ""),
    ("detection", F::Uint, ""),
    ("truth", F::Uint, ""),
    ("terrain", F::Uint, ""),
];

const RECORDER: &[(&str, F, &str)] = &[
    ("final", F::Uint, "1 on the last status of the recording"),
    ("written", F::Obj(COUNTS), "messages written so far, per topic"),
    ("dropped", F::Obj(COUNTS), "messages dropped so far (queue full), per topic"),
];

/// The JSON Schema document of a topic's messages, by topic name (`/state`, ..., `/recorder`).
pub(crate) fn schema(topic: &str) -> Option<Value> {
    let (title, fields) = match topic {
        "/state" => ("proprio.State", STATE),
        "/command" => ("proprio.Command", COMMAND),
        "/residuals" => ("proprio.Residuals", RESIDUALS),
        "/behavior" => ("proprio.BehaviorStatus", BEHAVIOR),
        "/link" => ("proprio.LinkHealth", LINK),
        "/detection" => ("proprio.Detection", DETECTION),
        "/truth" => ("proprio.TruthEvent", TRUTH),
        "/terrain" => ("proprio.TerrainEstimate", TERRAIN),
        "/recorder" => ("proprio.RecorderStatus", RECORDER),
        _ => return None,
    };
    let mut s = object_schema(fields);
    s["title"] = Value::from(title);
    s["$schema"] = Value::from("https://json-schema.org/draft/2020-12/schema");
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every key of `doc` is in `schema` and every required key of `schema` is in `doc`,
    /// recursively; returns the mismatches.
    fn mismatches(schema: &Value, doc: &Value, at: &str, out: &mut Vec<String>) {
        let (Some(props), Some(obj)) = (schema["properties"].as_object(), doc.as_object()) else {
            return;
        };
        for k in obj.keys() {
            if !props.contains_key(k) {
                out.push(format!("{at}.{k} not in the schema"));
            }
        }
        for (k, s) in props {
            match obj.get(k) {
                None => out.push(format!("{at}.{k} missing from the message")),
                Some(v) => mismatches(s, v, &format!("{at}.{k}"), out),
            }
        }
    }

    fn doc(buf: &[u8]) -> Value {
        serde_json::from_slice(buf).unwrap()
    }

    #[test]
    fn schemas_name_exactly_the_fields_written() {
        let mut buf = Vec::new();
        let mut bad = Vec::new();
        write_with!(StateDef, &mut buf, &State::default()).unwrap();
        mismatches(&schema("/state").unwrap(), &doc(&buf), "state", &mut bad);
        write_with!(CommandDef, &mut buf, &Command::default()).unwrap();
        mismatches(&schema("/command").unwrap(), &doc(&buf), "command", &mut bad);
        write_with!(ResidualsDef, &mut buf, &Residuals::default()).unwrap();
        mismatches(&schema("/residuals").unwrap(), &doc(&buf), "residuals", &mut bad);
        write_with!(BehaviorDef, &mut buf, &BehaviorStatus::default()).unwrap();
        mismatches(&schema("/behavior").unwrap(), &doc(&buf), "behavior", &mut bad);
        write_with!(LinkDef, &mut buf, &LinkHealth::default()).unwrap();
        mismatches(&schema("/link").unwrap(), &doc(&buf), "link", &mut bad);
        write_with!(DetectionDef, &mut buf, &Detection::default()).unwrap();
        mismatches(&schema("/detection").unwrap(), &doc(&buf), "detection", &mut bad);
        write_with!(TerrainDef, &mut buf, &TerrainEstimate::default()).unwrap();
        mismatches(&schema("/terrain").unwrap(), &doc(&buf), "terrain", &mut bad);
        buf.clear();
        let e = TruthEvent {
            time_s: 1.5,
            event: Event::ToeFirstContact { leg: 2, kind: proprio_sim::ContactKind::Riser(1) },
        };
        write_truth(&mut buf, &e).unwrap();
        mismatches(&schema("/truth").unwrap(), &doc(&buf), "truth", &mut bad);
        // The flat summary for viewers, beside the event that readers take back.
        let d = doc(&buf);
        assert_eq!(
            (&d["kind"], &d["leg"], &d["feature"]),
            (&"ToeFirstContact".into(), &2.into(), &"Riser(1)".into())
        );
        assert_eq!(
            d["event"],
            serde_json::json!({"ToeFirstContact": {"leg": 2, "kind": {"Riser": 1}}})
        );
        assert_eq!(read_truth(&buf).unwrap(), e);
        assert!(bad.is_empty(), "{bad:#?}");
        // The check itself catches a difference.
        let mut more = doc(&buf);
        more["extra"] = Value::from(1);
        mismatches(&schema("/truth").unwrap(), &more, "truth", &mut bad);
        assert_eq!(bad, ["truth.extra not in the schema"]);
    }

    #[test]
    fn non_finite_numbers_are_null_and_read_back_as_nan() {
        let mut s = State { supply_v: f64::NAN, ..State::default() };
        s.theta[3] = f64::INFINITY;
        s.theta[4] = -0.25;
        let mut buf = Vec::new();
        write_with!(StateDef, &mut buf, &s).unwrap();
        let text = std::str::from_utf8(&buf).unwrap();
        assert!(text.contains("\"supply_v\":null"), "{text}");
        let back: State = read_with!(StateDef, &buf).unwrap();
        assert!(back.supply_v.is_nan() && back.theta[3].is_nan());
        assert_eq!(back.theta[4], -0.25);
        assert!(read_with!(StateDef, b"{\"seq\":1}").is_err());
    }
}
