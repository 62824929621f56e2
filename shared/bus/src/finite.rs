//! `f64` fields whose JSON form writes a non-finite value as `null` (JSON has no NaN or ∞) and
//! reads `null` back as NaN: `#[serde(with = "proprio_bus::finite")]`, for the serde derives of
//! this crate's types and of the services' reports.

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
