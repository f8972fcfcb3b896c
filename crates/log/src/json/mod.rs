//! JSON that keeps every `f64`: non-finite numbers travel as the strings `"NaN"`,
//! `"Infinity"` and `"-Infinity"` (the protobuf JSON mapping's spelling, which Foxglove's
//! Raw Message panel shows as text; [`crate::schema`] says what its plots make of them).
//!
//! `serde_json` writes non-finite floats as `null` and then refuses to read them back
//! into an `f64`; our types use them on purpose (an object that is never damaged has
//! `damage_force_n = inf`, an infeasible grasp has no final aperture), so the log
//! encodes them explicitly. (One limit: inside an internally tagged enum, which serde
//! buffers before decoding, a non-finite float does not read back.)
//!
//! ```
//! let v = (f64::INFINITY, f64::NAN, 1.5);
//! let bytes = deligrasp_log::json::to_vec(&v).unwrap();
//! assert_eq!(bytes, br#"["Infinity","NaN",1.5]"#);
//! let back: (f64, f64, f64) = deligrasp_log::json::from_slice(&bytes).unwrap();
//! assert!(back.0.is_infinite() && back.1.is_nan() && back.2 == 1.5);
//! ```

mod encode;

use serde::de::{self, DeserializeOwned, IntoDeserializer, Visitor};
use serde::ser::{self, Serialize};
use serde_json::{Map, Number, Value};

#[doc(hidden)]
pub use serde_json::{Map as __Map, Value as __Value};

/// Builds a JSON object like `serde_json::json!({...})`, each value encoded with
/// [`to_value`](crate::json::to_value) so that non-finite floats survive as strings
/// (`json!` turns them into `null` while it builds the tree). Gives
/// `Result<serde_json::Value, serde_json::Error>`; keys come out sorted, as from `json!`.
///
/// ```
/// let doc = deligrasp_log::json_object! {"damage_force_n": f64::INFINITY, "mass_g": 5.0}
///     .unwrap();
/// assert_eq!(doc["damage_force_n"], "Infinity");
/// assert_eq!(doc["mass_g"], 5.0);
/// ```
#[macro_export]
macro_rules! json_object {
    ($($key:literal : $value:expr),* $(,)?) => {{
        let mut map = $crate::json::__Map::new();
        let mut failed = None;
        $(
            if failed.is_none() {
                match $crate::json::to_value(&$value) {
                    Ok(v) => {
                        map.insert(::std::string::String::from($key), v);
                    }
                    Err(e) => failed = Some(e),
                }
            }
        )*
        match failed {
            Some(e) => Err(e),
            None => Ok($crate::json::__Value::Object(map)),
        }
    }};
}

/// Encodes `value` as a JSON tree, non-finite floats as strings.
pub fn to_value<T: Serialize + ?Sized>(value: &T) -> Result<Value, serde_json::Error> {
    value.serialize(ValueSerializer)
}

/// Encodes `value` as a JSON tree to leave the process (stdout, a log, Python): as
/// [`to_value`], with every string, keys too, redacted of secrets
/// ([`deligrasp_core::secret::redact`]). Strings are redacted decoded, before they are
/// escaped, so numbers and the document's structure are never touched.
///
/// ```
/// deligrasp_core::secret::register("sk-doc-outgoing-0123456789");
/// let doc = deligrasp_log::json::outgoing(&["bad key sk-doc-outgoing-0123456789"]).unwrap();
/// assert_eq!(doc[0], "bad key <redacted>");
/// ```
pub fn outgoing<T: Serialize + ?Sized>(value: &T) -> Result<Value, serde_json::Error> {
    let mut tree = to_value(value)?;
    redact_strings(&mut tree);
    Ok(tree)
}

fn redact_strings(value: &mut Value) {
    match value {
        Value::String(s) => *s = crate::redact::text(std::mem::take(s)),
        Value::Array(items) => items.iter_mut().for_each(redact_strings),
        Value::Object(map) => {
            let entries = std::mem::take(map);
            for (key, mut item) in entries {
                redact_strings(&mut item);
                map.insert(crate::redact::text(key), item);
            }
        }
        Value::Null | Value::Bool(_) | Value::Number(_) => {}
    }
}

/// Encodes `value` as compact JSON bytes, non-finite floats as strings (in one pass, no
/// tree; object keys in the order the value gives them).
pub fn to_vec<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>, serde_json::Error> {
    encode::to_vec(value, false)
}

/// Appends `value` to `out` as compact JSON, as [`to_vec`] does. On an error `out` may
/// hold part of it.
pub(crate) fn append<T: Serialize + ?Sized>(
    out: &mut Vec<u8>,
    value: &T,
) -> Result<(), serde_json::Error> {
    encode::append(out, value, false)
}

/// Appends `value` to `out` as compact JSON to leave the process, as
/// [`outgoing_vec`] does. On an error `out` may hold part of it.
pub(crate) fn append_outgoing<T: Serialize + ?Sized>(
    out: &mut Vec<u8>,
    value: &T,
) -> Result<(), serde_json::Error> {
    encode::append(out, value, true)
}

/// Encodes `value` as compact JSON bytes to leave the process, as [`outgoing`] does (every
/// string, keys too, redacted of secrets; non-finite floats as strings), in one pass.
///
/// ```
/// deligrasp_core::secret::register("sk-doc-outgoing-vec-0123456789");
/// let bytes = deligrasp_log::json::outgoing_vec(&("sk-doc-outgoing-vec-0123456789", f64::NAN))
///     .unwrap();
/// assert_eq!(bytes, br#"["<redacted>","NaN"]"#);
/// ```
pub fn outgoing_vec<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>, serde_json::Error> {
    encode::to_vec(value, true)
}

/// Encodes `value` as compact JSON text, non-finite floats as strings.
pub fn to_string<T: Serialize + ?Sized>(value: &T) -> Result<String, serde_json::Error> {
    serde_json::to_string(&to_value(value)?)
}

/// Encodes `value` as indented JSON text, non-finite floats as strings.
pub fn to_string_pretty<T: Serialize + ?Sized>(value: &T) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(&to_value(value)?)
}

/// Decodes a JSON tree, accepting `"NaN"`, `"Infinity"` and `"-Infinity"` (and `null`, as
/// NaN) wherever a float is expected.
pub fn from_value<T: DeserializeOwned>(value: Value) -> Result<T, serde_json::Error> {
    T::deserialize(Lenient(value))
}

/// Decodes JSON bytes like [`from_value`].
pub fn from_slice<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, serde_json::Error> {
    from_value(serde_json::from_slice(bytes)?)
}

fn float(v: f64) -> Value {
    match encode::non_finite_name(v) {
        Some(name) => Value::String(name.into()),
        None => Number::from_f64(v).map_or(Value::Null, Value::Number),
    }
}

fn key_string(v: Value) -> Result<String, serde_json::Error> {
    match v {
        Value::String(s) => Ok(s),
        Value::Number(n) => Ok(n.to_string()),
        Value::Bool(b) => Ok(b.to_string()),
        other => Err(ser::Error::custom(format!(
            "map keys must be strings, not {other}"
        ))),
    }
}

/// A serializer into [`Value`] that writes non-finite floats as strings.
struct ValueSerializer;

type Ser = Result<Value, serde_json::Error>;

impl ser::Serializer for ValueSerializer {
    type Ok = Value;
    type Error = serde_json::Error;
    type SerializeSeq = SeqSer;
    type SerializeTuple = SeqSer;
    type SerializeTupleStruct = SeqSer;
    type SerializeTupleVariant = VariantSer<SeqSer>;
    type SerializeMap = MapSer;
    type SerializeStruct = MapSer;
    type SerializeStructVariant = VariantSer<MapSer>;

    fn serialize_bool(self, v: bool) -> Ser {
        Ok(Value::Bool(v))
    }
    fn serialize_i8(self, v: i8) -> Ser {
        Ok(Value::from(v))
    }
    fn serialize_i16(self, v: i16) -> Ser {
        Ok(Value::from(v))
    }
    fn serialize_i32(self, v: i32) -> Ser {
        Ok(Value::from(v))
    }
    fn serialize_i64(self, v: i64) -> Ser {
        Ok(Value::from(v))
    }
    fn serialize_u8(self, v: u8) -> Ser {
        Ok(Value::from(v))
    }
    fn serialize_u16(self, v: u16) -> Ser {
        Ok(Value::from(v))
    }
    fn serialize_u32(self, v: u32) -> Ser {
        Ok(Value::from(v))
    }
    fn serialize_u64(self, v: u64) -> Ser {
        Ok(Value::from(v))
    }
    fn serialize_f32(self, v: f32) -> Ser {
        Ok(float(f64::from(v)))
    }
    fn serialize_f64(self, v: f64) -> Ser {
        Ok(float(v))
    }
    fn serialize_char(self, v: char) -> Ser {
        Ok(Value::String(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Ser {
        Ok(Value::String(v.to_string()))
    }
    fn serialize_bytes(self, v: &[u8]) -> Ser {
        Ok(Value::Array(v.iter().map(|&b| Value::from(b)).collect()))
    }
    fn serialize_none(self) -> Ser {
        Ok(Value::Null)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Ser {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Ser {
        Ok(Value::Null)
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Ser {
        Ok(Value::Null)
    }
    fn serialize_unit_variant(self, _n: &'static str, _i: u32, variant: &'static str) -> Ser {
        Ok(Value::String(variant.to_string()))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _n: &'static str, value: &T) -> Ser {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _n: &'static str,
        _i: u32,
        variant: &'static str,
        value: &T,
    ) -> Ser {
        let mut map = Map::new();
        map.insert(variant.to_string(), value.serialize(self)?);
        Ok(Value::Object(map))
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<SeqSer, serde_json::Error> {
        Ok(SeqSer(Vec::with_capacity(len.unwrap_or(0))))
    }
    fn serialize_tuple(self, len: usize) -> Result<SeqSer, serde_json::Error> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_struct(
        self,
        _n: &'static str,
        len: usize,
    ) -> Result<SeqSer, serde_json::Error> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_variant(
        self,
        _n: &'static str,
        _i: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<VariantSer<SeqSer>, serde_json::Error> {
        Ok(VariantSer(variant, SeqSer(Vec::with_capacity(len))))
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<MapSer, serde_json::Error> {
        Ok(MapSer(Map::new(), None))
    }
    fn serialize_struct(self, _n: &'static str, _len: usize) -> Result<MapSer, serde_json::Error> {
        Ok(MapSer(Map::new(), None))
    }
    fn serialize_struct_variant(
        self,
        _n: &'static str,
        _i: u32,
        variant: &'static str,
        _len: usize,
    ) -> Result<VariantSer<MapSer>, serde_json::Error> {
        Ok(VariantSer(variant, MapSer(Map::new(), None)))
    }
}

struct SeqSer(Vec<Value>);

impl ser::SerializeSeq for SeqSer {
    type Ok = Value;
    type Error = serde_json::Error;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Self::Error> {
        self.0.push(v.serialize(ValueSerializer)?);
        Ok(())
    }
    fn end(self) -> Ser {
        Ok(Value::Array(self.0))
    }
}

impl ser::SerializeTuple for SeqSer {
    type Ok = Value;
    type Error = serde_json::Error;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Self::Error> {
        ser::SerializeSeq::serialize_element(self, v)
    }
    fn end(self) -> Ser {
        ser::SerializeSeq::end(self)
    }
}

impl ser::SerializeTupleStruct for SeqSer {
    type Ok = Value;
    type Error = serde_json::Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Self::Error> {
        ser::SerializeSeq::serialize_element(self, v)
    }
    fn end(self) -> Ser {
        ser::SerializeSeq::end(self)
    }
}

struct MapSer(Map<String, Value>, Option<String>);

impl ser::SerializeMap for MapSer {
    type Ok = Value;
    type Error = serde_json::Error;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Self::Error> {
        self.1 = Some(key_string(key.serialize(ValueSerializer)?)?);
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Self::Error> {
        let key = self
            .1
            .take()
            .ok_or_else(|| <serde_json::Error as ser::Error>::custom("map value without a key"))?;
        self.0.insert(key, v.serialize(ValueSerializer)?);
        Ok(())
    }
    fn end(self) -> Ser {
        Ok(Value::Object(self.0))
    }
}

impl ser::SerializeStruct for MapSer {
    type Ok = Value;
    type Error = serde_json::Error;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        v: &T,
    ) -> Result<(), Self::Error> {
        self.0
            .insert(key.to_string(), v.serialize(ValueSerializer)?);
        Ok(())
    }
    fn end(self) -> Ser {
        Ok(Value::Object(self.0))
    }
}

struct VariantSer<S>(&'static str, S);

fn wrap(variant: &'static str, inner: Value) -> Value {
    let mut map = Map::new();
    map.insert(variant.to_string(), inner);
    Value::Object(map)
}

impl ser::SerializeTupleVariant for VariantSer<SeqSer> {
    type Ok = Value;
    type Error = serde_json::Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Self::Error> {
        ser::SerializeSeq::serialize_element(&mut self.1, v)
    }
    fn end(self) -> Ser {
        Ok(wrap(self.0, ser::SerializeSeq::end(self.1)?))
    }
}

impl ser::SerializeStructVariant for VariantSer<MapSer> {
    type Ok = Value;
    type Error = serde_json::Error;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        v: &T,
    ) -> Result<(), Self::Error> {
        ser::SerializeStruct::serialize_field(&mut self.1, key, v)
    }
    fn end(self) -> Ser {
        Ok(wrap(self.0, ser::SerializeStruct::end(self.1)?))
    }
}

/// A deserializer from [`Value`] that reads the non-finite spellings as floats.
struct Lenient(Value);

impl<'de> IntoDeserializer<'de, serde_json::Error> for Lenient {
    type Deserializer = Self;
    fn into_deserializer(self) -> Self {
        self
    }
}

fn non_finite(s: &str) -> Option<f64> {
    match s {
        "NaN" => Some(f64::NAN),
        "Infinity" | "inf" => Some(f64::INFINITY),
        "-Infinity" | "-inf" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

impl Lenient {
    fn float<'de, V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, serde_json::Error> {
        match self.0 {
            Value::String(s) => match non_finite(&s) {
                Some(v) => visitor.visit_f64(v),
                None => Err(de::Error::invalid_value(
                    de::Unexpected::Str(&s),
                    &"a number, \"NaN\", \"Infinity\" or \"-Infinity\"",
                )),
            },
            Value::Null => visitor.visit_f64(f64::NAN),
            other => de::Deserializer::deserialize_f64(other, visitor),
        }
    }
}

impl<'de> de::Deserializer<'de> for Lenient {
    type Error = serde_json::Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Array(items) => visitor.visit_seq(de::value::SeqDeserializer::new(
                items.into_iter().map(Lenient),
            )),
            Value::Object(map) => visitor.visit_map(de::value::MapDeserializer::new(
                map.into_iter().map(|(k, v)| (k, Lenient(v))),
            )),
            other => other.deserialize_any(visitor),
        }
    }

    fn deserialize_f64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        self.float(visitor)
    }

    fn deserialize_f32<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        self.float(visitor)
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Null => visitor.visit_none(),
            other => visitor.visit_some(Lenient(other)),
        }
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::String(s) => visitor.visit_enum(s.into_deserializer()),
            Value::Object(map) if map.len() == 1 => {
                let Some((variant, value)) = map.into_iter().next() else {
                    return Err(de::Error::custom("an enum needs exactly one key"));
                };
                visitor.visit_enum(EnumAccess(variant, Lenient(value)))
            }
            other => Err(de::Error::invalid_type(
                unexpected(&other),
                &"a string or an object with one key",
            )),
        }
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 char str string
        bytes byte_buf unit unit_struct seq tuple
        tuple_struct map struct identifier ignored_any
    }
}

fn unexpected(v: &Value) -> de::Unexpected<'_> {
    match v {
        Value::Null => de::Unexpected::Unit,
        Value::Bool(b) => de::Unexpected::Bool(*b),
        Value::Number(_) => de::Unexpected::Other("number"),
        Value::String(s) => de::Unexpected::Str(s),
        Value::Array(_) => de::Unexpected::Seq,
        Value::Object(_) => de::Unexpected::Map,
    }
}

struct EnumAccess(String, Lenient);

impl<'de> de::EnumAccess<'de> for EnumAccess {
    type Error = serde_json::Error;
    type Variant = Lenient;
    fn variant_seed<V: de::DeserializeSeed<'de>>(
        self,
        seed: V,
    ) -> Result<(V::Value, Lenient), Self::Error> {
        let variant = seed.deserialize(self.0.into_deserializer())?;
        Ok((variant, self.1))
    }
}

impl<'de> de::VariantAccess<'de> for Lenient {
    type Error = serde_json::Error;
    fn unit_variant(self) -> Result<(), Self::Error> {
        match self.0 {
            Value::Null => Ok(()),
            other => Err(de::Error::invalid_type(unexpected(&other), &"unit variant")),
        }
    }
    fn newtype_variant_seed<T: de::DeserializeSeed<'de>>(
        self,
        seed: T,
    ) -> Result<T::Value, Self::Error> {
        seed.deserialize(self)
    }
    fn tuple_variant<V: Visitor<'de>>(
        self,
        _len: usize,
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        de::Deserializer::deserialize_any(self, visitor)
    }
    fn struct_variant<V: Visitor<'de>>(
        self,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        de::Deserializer::deserialize_any(self, visitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use deligrasp_core::controller::{AbortReason, Outcome};
    use deligrasp_core::sim::SimObject;

    #[test]
    fn non_finite_floats_survive() {
        let object = SimObject {
            name: "ball".to_string(),
            width_mm: 40.0,
            mass_g: 50.0,
            k_n_per_m: 500.0,
            friction_coefficient: 0.6,
            ..SimObject::PLAIN
        };
        let bytes = to_vec(&object).unwrap();
        let back: SimObject = from_slice(&bytes).unwrap();
        assert_eq!(back, object);
        assert!(back.damage_force_n.is_infinite());
    }

    #[test]
    fn tagged_enums_and_options() {
        for o in [
            Outcome::Held,
            Outcome::Aborted {
                reason: AbortReason::MaxForce,
            },
            Outcome::Infeasible {
                // Inside internally tagged enums (serde buffers them) floats must be
                // finite: a known limit of this encoding.
                required_force_n: 20.0,
                max_force_n: 16.0,
            },
        ] {
            let back: Outcome = from_slice(&to_vec(&o).unwrap()).unwrap();
            assert_eq!(back, o);
        }
        let v: Option<f64> = from_slice(b"null").unwrap();
        assert_eq!(v, None);
        let v: Vec<Option<f64>> = from_slice(br#"[1.0, null, "NaN"]"#).unwrap();
        assert!(v[0] == Some(1.0) && v[1].is_none() && v[2].is_some_and(f64::is_nan));
    }

    #[test]
    fn strings_stay_strings() {
        let v: (String, f64) = from_slice(br#"["NaN", "-Infinity"]"#).unwrap();
        assert_eq!(v.0, "NaN");
        assert_eq!(v.1, f64::NEG_INFINITY);
        assert!(from_slice::<f64>(br#""fast""#).is_err());
    }
}
