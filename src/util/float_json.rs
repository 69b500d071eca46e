//! Floating-point fields that survive JSON whatever their value.
//!
//! JSON (RFC 8259 §6) has no NaN or infinity, and serde_json writes them as `null`, which an
//! `f64` field then cannot read back: one NaN standard error used to make a run's own journal
//! unreadable. Fields marked `#[serde(with = "crate::util::float_json::number")]` (or
//! `…::optional` for `Option<f64>`) write a finite value as a JSON number, exactly (serde_json's
//! `float_roundtrip`), and a non-finite one as the string `"NaN"`, `"inf"` or `"-inf"`; they read
//! back numbers, those three strings, and (for files written before this encoding) `null` as
//! NaN (`number`) or absent (`optional`). So every value round-trips, NaN included (all NaNs
//! read back as the one quiet NaN: the payload bits are not kept).

use serde::de::{self, Deserializer, Visitor};
use serde::Serializer;

fn write<S: Serializer>(v: f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(v)
    } else if v.is_nan() {
        s.serialize_str("NaN")
    } else if v > 0.0 {
        s.serialize_str("inf")
    } else {
        s.serialize_str("-inf")
    }
}

fn parse_text<E: de::Error>(t: &str) -> Result<f64, E> {
    match t {
        "NaN" => Ok(f64::NAN),
        "inf" => Ok(f64::INFINITY),
        "-inf" => Ok(f64::NEG_INFINITY),
        other => Err(E::invalid_value(de::Unexpected::Str(other), &"a number, or \"NaN\", \"inf\" or \"-inf\"")),
    }
}

/// Reads a number, one of the three strings, or null (as `None`).
struct FloatVisitor;

impl<'de> Visitor<'de> for FloatVisitor {
    type Value = Option<f64>;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a number, or \"NaN\", \"inf\" or \"-inf\"")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Ok(Some(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Ok(Some(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        Ok(Some(v as f64))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        parse_text(v).map(Some)
    }
    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }
    fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }
    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(FloatVisitor)
    }
}

/// An `f64` field: `#[serde(with = "crate::util::float_json::number")]`.
pub mod number {
    use super::*;

    /// Writes `v` (a non-finite value as a string).
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        write(*v, s)
    }

    /// Reads a number, `"NaN"`, `"inf"`, `"-inf"`, or `null` (NaN).
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(d.deserialize_any(FloatVisitor)?.unwrap_or(f64::NAN))
    }
}

/// An `Option<f64>` field: `#[serde(default, with = "crate::util::float_json::optional")]`.
pub mod optional {
    use super::*;

    /// Writes `None` as null and a value as [`super::number`] does.
    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(x) => write(*x, s),
            None => s.serialize_none(),
        }
    }

    /// Reads null as `None`, anything else as [`super::number`] does.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        d.deserialize_option(FloatVisitor)
    }
}

/// A map of names to `f64`: `#[serde(default, with = "crate::util::float_json::map")]`.
pub mod map {
    use std::collections::BTreeMap;

    use serde::ser::SerializeMap;
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes each value as [`super::number`] does.
    pub fn serialize<S: Serializer>(m: &BTreeMap<String, f64>, s: S) -> Result<S::Ok, S::Error> {
        struct Value(f64);
        impl serde::Serialize for Value {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                super::write(self.0, s)
            }
        }
        let mut out = s.serialize_map(Some(m.len()))?;
        for (k, v) in m {
            out.serialize_entry(k, &Value(*v))?;
        }
        out.end()
    }

    /// Reads each value as [`super::number`] does.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
        #[derive(Deserialize)]
        struct Value(#[serde(with = "super::number")] f64);
        let m: BTreeMap<String, Value> = BTreeMap::deserialize(d)?;
        Ok(m.into_iter().map(|(k, v)| (k, v.0)).collect())
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Serialize, Deserialize)]
    struct Row {
        #[serde(with = "super::number")]
        a: f64,
        #[serde(default, with = "super::optional")]
        b: Option<f64>,
    }

    fn round_trip(a: f64, b: Option<f64>) -> (String, Row) {
        let text = serde_json::to_string(&Row { a, b }).unwrap();
        let back: Row = serde_json::from_str(&text).unwrap();
        (text, back)
    }

    #[test]
    fn non_finite_values_are_written_as_named_strings_and_read_back_unchanged() {
        let (text, back) = round_trip(f64::NAN, Some(f64::NEG_INFINITY));
        assert_eq!(text, r#"{"a":"NaN","b":"-inf"}"#);
        assert!(back.a.is_nan() && back.b == Some(f64::NEG_INFINITY));
        let (text, back) = round_trip(f64::INFINITY, None);
        assert_eq!(text, r#"{"a":"inf","b":null}"#);
        assert_eq!((back.a, back.b), (f64::INFINITY, None));
    }

    #[test]
    fn finite_values_keep_every_bit_subnormals_and_extremes_included() {
        for v in [0.1, -0.0, 5e-324, f64::MIN_POSITIVE, f64::MAX, -f64::MAX, 1.0 / 3.0] {
            let (_, back) = round_trip(v, Some(v));
            assert_eq!(back.a.to_bits(), v.to_bits(), "{v:e}");
            assert_eq!(back.b.map(f64::to_bits), Some(v.to_bits()));
        }
    }

    #[test]
    fn old_files_with_null_and_absent_fields_still_read() {
        let back: Row = serde_json::from_str(r#"{"a":null}"#).unwrap();
        assert!(back.a.is_nan() && back.b.is_none());
        let err = serde_json::from_str::<Row>(r#"{"a":"nan"}"#).unwrap_err().to_string();
        assert!(err.contains("\"NaN\", \"inf\" or \"-inf\""), "{err}");
    }
}
