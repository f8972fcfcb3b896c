//! JSON bytes straight from a value, with the log's rules applied on the way: a
//! serializer that wraps `serde_json`'s own, writes non-finite floats as their strings
//! and, when asked, redacts every string. No tree is built: a message the recorder logs
//! a thousand times a run costs one pass and no map allocations.

use serde::ser::{self, Serialize, Serializer};

/// Compact JSON bytes of `value`: non-finite floats as strings, and every string (map
/// keys too) redacted of secrets if `redact`.
pub(super) fn to_vec<T: Serialize + ?Sized>(
    value: &T,
    redact: bool,
) -> Result<Vec<u8>, serde_json::Error> {
    let mut out = Vec::with_capacity(256);
    append(&mut out, value, redact)?;
    Ok(out)
}

/// As [`to_vec`], appending to `out`.
pub(super) fn append<T: Serialize + ?Sized>(
    out: &mut Vec<u8>,
    value: &T,
    redact: bool,
) -> Result<(), serde_json::Error> {
    value.serialize(Encoder {
        inner: &mut serde_json::Serializer::new(out),
        redact,
    })
}

/// The spelling of a non-finite float (the protobuf JSON mapping's).
pub(super) fn non_finite_name(v: f64) -> Option<&'static str> {
    if v.is_nan() {
        Some("NaN")
    } else if v == f64::INFINITY {
        Some("Infinity")
    } else if v == f64::NEG_INFINITY {
        Some("-Infinity")
    } else {
        None
    }
}

/// `inner` (a serializer, or one of its compound states) with the rules applied to
/// everything that passes through it.
struct Encoder<S> {
    inner: S,
    redact: bool,
}

/// A value to serialize under the rules (what the compound states hand on).
struct Ruled<'a, T: ?Sized> {
    value: &'a T,
    redact: bool,
}

impl<T: Serialize + ?Sized> Serialize for Ruled<'_, T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.value.serialize(Encoder {
            inner: s,
            redact: self.redact,
        })
    }
}

impl<S> Encoder<S> {
    fn ruled<'a, T: ?Sized>(&self, value: &'a T) -> Ruled<'a, T> {
        Ruled {
            value,
            redact: self.redact,
        }
    }
}

impl<S: Serializer> Serializer for Encoder<S> {
    type Ok = S::Ok;
    type Error = S::Error;
    type SerializeSeq = Encoder<S::SerializeSeq>;
    type SerializeTuple = Encoder<S::SerializeTuple>;
    type SerializeTupleStruct = Encoder<S::SerializeTupleStruct>;
    type SerializeTupleVariant = Encoder<S::SerializeTupleVariant>;
    type SerializeMap = Encoder<S::SerializeMap>;
    type SerializeStruct = Encoder<S::SerializeStruct>;
    type SerializeStructVariant = Encoder<S::SerializeStructVariant>;

    fn serialize_f64(self, v: f64) -> Result<S::Ok, S::Error> {
        match non_finite_name(v) {
            Some(name) => self.inner.serialize_str(name),
            None => self.inner.serialize_f64(v),
        }
    }
    fn serialize_f32(self, v: f32) -> Result<S::Ok, S::Error> {
        match non_finite_name(f64::from(v)) {
            Some(name) => self.inner.serialize_str(name),
            None => self.inner.serialize_f32(v),
        }
    }
    fn serialize_str(self, v: &str) -> Result<S::Ok, S::Error> {
        if self.redact {
            self.inner.serialize_str(&deligrasp_core::secret::redact(v))
        } else {
            self.inner.serialize_str(v)
        }
    }
    fn serialize_char(self, v: char) -> Result<S::Ok, S::Error> {
        self.serialize_str(v.encode_utf8(&mut [0; 4]))
    }
    fn serialize_bool(self, v: bool) -> Result<S::Ok, S::Error> {
        self.inner.serialize_bool(v)
    }
    fn serialize_i8(self, v: i8) -> Result<S::Ok, S::Error> {
        self.inner.serialize_i8(v)
    }
    fn serialize_i16(self, v: i16) -> Result<S::Ok, S::Error> {
        self.inner.serialize_i16(v)
    }
    fn serialize_i32(self, v: i32) -> Result<S::Ok, S::Error> {
        self.inner.serialize_i32(v)
    }
    fn serialize_i64(self, v: i64) -> Result<S::Ok, S::Error> {
        self.inner.serialize_i64(v)
    }
    fn serialize_u8(self, v: u8) -> Result<S::Ok, S::Error> {
        self.inner.serialize_u8(v)
    }
    fn serialize_u16(self, v: u16) -> Result<S::Ok, S::Error> {
        self.inner.serialize_u16(v)
    }
    fn serialize_u32(self, v: u32) -> Result<S::Ok, S::Error> {
        self.inner.serialize_u32(v)
    }
    fn serialize_u64(self, v: u64) -> Result<S::Ok, S::Error> {
        self.inner.serialize_u64(v)
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<S::Ok, S::Error> {
        self.inner.serialize_bytes(v)
    }
    fn serialize_none(self) -> Result<S::Ok, S::Error> {
        self.inner.serialize_none()
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<S::Ok, S::Error> {
        let value = self.ruled(value);
        self.inner.serialize_some(&value)
    }
    fn serialize_unit(self) -> Result<S::Ok, S::Error> {
        self.inner.serialize_unit()
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<S::Ok, S::Error> {
        self.inner.serialize_unit_struct(name)
    }
    fn serialize_unit_variant(
        self,
        name: &'static str,
        index: u32,
        variant: &'static str,
    ) -> Result<S::Ok, S::Error> {
        self.inner.serialize_unit_variant(name, index, variant)
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        name: &'static str,
        value: &T,
    ) -> Result<S::Ok, S::Error> {
        let value = self.ruled(value);
        self.inner.serialize_newtype_struct(name, &value)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        name: &'static str,
        index: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<S::Ok, S::Error> {
        let value = self.ruled(value);
        self.inner
            .serialize_newtype_variant(name, index, variant, &value)
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Self::SerializeSeq, S::Error> {
        let redact = self.redact;
        Ok(Encoder {
            inner: self.inner.serialize_seq(len)?,
            redact,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<Self::SerializeTuple, S::Error> {
        let redact = self.redact;
        Ok(Encoder {
            inner: self.inner.serialize_tuple(len)?,
            redact,
        })
    }
    fn serialize_tuple_struct(
        self,
        name: &'static str,
        len: usize,
    ) -> Result<Self::SerializeTupleStruct, S::Error> {
        let redact = self.redact;
        Ok(Encoder {
            inner: self.inner.serialize_tuple_struct(name, len)?,
            redact,
        })
    }
    fn serialize_tuple_variant(
        self,
        name: &'static str,
        index: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<Self::SerializeTupleVariant, S::Error> {
        let redact = self.redact;
        Ok(Encoder {
            inner: self
                .inner
                .serialize_tuple_variant(name, index, variant, len)?,
            redact,
        })
    }
    fn serialize_map(self, len: Option<usize>) -> Result<Self::SerializeMap, S::Error> {
        let redact = self.redact;
        Ok(Encoder {
            inner: self.inner.serialize_map(len)?,
            redact,
        })
    }
    fn serialize_struct(
        self,
        name: &'static str,
        len: usize,
    ) -> Result<Self::SerializeStruct, S::Error> {
        let redact = self.redact;
        Ok(Encoder {
            inner: self.inner.serialize_struct(name, len)?,
            redact,
        })
    }
    fn serialize_struct_variant(
        self,
        name: &'static str,
        index: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<Self::SerializeStructVariant, S::Error> {
        let redact = self.redact;
        Ok(Encoder {
            inner: self
                .inner
                .serialize_struct_variant(name, index, variant, len)?,
            redact,
        })
    }
}

/// The compound states hand each element, key, value or field on under the rules.
macro_rules! ruled_compound {
    ($trait:ident, $method:ident) => {
        impl<S: ser::$trait> ser::$trait for Encoder<S> {
            type Ok = S::Ok;
            type Error = S::Error;
            fn $method<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), S::Error> {
                let value = self.ruled(value);
                self.inner.$method(&value)
            }
            fn end(self) -> Result<S::Ok, S::Error> {
                self.inner.end()
            }
        }
    };
}

ruled_compound!(SerializeSeq, serialize_element);
ruled_compound!(SerializeTuple, serialize_element);
ruled_compound!(SerializeTupleStruct, serialize_field);
ruled_compound!(SerializeTupleVariant, serialize_field);

impl<S: ser::SerializeMap> ser::SerializeMap for Encoder<S> {
    type Ok = S::Ok;
    type Error = S::Error;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), S::Error> {
        let key = self.ruled(key);
        self.inner.serialize_key(&key)
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), S::Error> {
        let value = self.ruled(value);
        self.inner.serialize_value(&value)
    }
    fn end(self) -> Result<S::Ok, S::Error> {
        self.inner.end()
    }
}

/// Struct fields keep their names as written (a field name is no secret).
macro_rules! ruled_fields {
    ($trait:ident) => {
        impl<S: ser::$trait> ser::$trait for Encoder<S> {
            type Ok = S::Ok;
            type Error = S::Error;
            fn serialize_field<T: Serialize + ?Sized>(
                &mut self,
                key: &'static str,
                value: &T,
            ) -> Result<(), S::Error> {
                let value = self.ruled(value);
                self.inner.serialize_field(key, &value)
            }
            fn skip_field(&mut self, key: &'static str) -> Result<(), S::Error> {
                self.inner.skip_field(key)
            }
            fn end(self) -> Result<S::Ok, S::Error> {
                self.inner.end()
            }
        }
    };
}

ruled_fields!(SerializeStruct);
ruled_fields!(SerializeStructVariant);

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn the_bytes_read_back_as_the_tree_encoder_wrote_them() {
        #[derive(serde::Serialize)]
        struct Inner {
            at: Option<f64>,
            tag: (char, f32),
        }
        #[derive(serde::Serialize)]
        enum Kind {
            Unit,
            Wrapped(f64),
            Pair(f64, f64),
            Named { x: f64 },
        }
        #[derive(serde::Serialize)]
        struct Doc {
            name: &'static str,
            values: Vec<f64>,
            inner: Inner,
            kinds: Vec<Kind>,
            by_force: BTreeMap<String, f64>,
            bytes: serde_bytes_like::Bytes,
        }
        mod serde_bytes_like {
            pub struct Bytes(pub Vec<u8>);
            impl serde::Serialize for Bytes {
                fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                    s.serialize_bytes(&self.0)
                }
            }
        }
        let doc = Doc {
            name: "raspberry",
            values: vec![1.5, f64::NAN, f64::INFINITY, f64::NEG_INFINITY],
            inner: Inner {
                at: Some(f64::NAN),
                tag: ('k', f32::INFINITY),
            },
            kinds: vec![
                Kind::Unit,
                Kind::Wrapped(f64::NAN),
                Kind::Pair(0.0, f64::INFINITY),
                Kind::Named {
                    x: f64::NEG_INFINITY,
                },
            ],
            by_force: [("a".to_string(), f64::NAN)].into(),
            bytes: serde_bytes_like::Bytes(vec![1, 2]),
        };
        let bytes = to_vec(&doc, false).unwrap();
        let tree = super::super::to_value(&doc).unwrap();
        let read: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(read, tree);
        assert_eq!(read["values"][1], "NaN");
        assert_eq!(read["kinds"][3]["Named"]["x"], "-Infinity");
    }

    #[test]
    fn every_string_is_redacted_when_asked_keys_too() {
        const KEY: &str = "sk-enc0de-0123456789abcdef";
        deligrasp_core::secret::register(KEY);
        let map: BTreeMap<String, Vec<String>> =
            [(format!("k {KEY}"), vec![format!("v {KEY}")])].into();
        let text = String::from_utf8(to_vec(&map, true).unwrap()).unwrap();
        assert!(!text.contains(KEY), "{text}");
        assert_eq!(text, r#"{"k <redacted>":["v <redacted>"]}"#);
        let plain = String::from_utf8(to_vec(&map, false).unwrap()).unwrap();
        assert!(plain.contains(KEY));
    }
}
