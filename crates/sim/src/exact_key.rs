//! Exact keys: any `Serialize` value written as bytes, so that two values have the same key
//! exactly when they serialize to the same things bit for bit.
//!
//! A lane batch groups runs that share their robot, trajectory and time grid (see
//! [`crate::lanes`]). The group key was the fields' `Debug` text; for a batch of 2,000 short
//! Panda runs from Python, formatting it (every trajectory number in shortest decimal form) was
//! about 2 % of the batch, and it ran before any run could start. These keys write each number's
//! bits instead:
//!
//! * `f64` / `f32` by their bits: `0.0` and `-0.0` differ, and a NaN equals only a NaN of the
//!   same bits (stricter than `Debug` text and than `==`; a key never joins values that could
//!   step differently);
//! * every value with a tag byte of its kind, and sequences, strings and bytes with their length,
//!   so no two different values run into one byte string;
//! * a struct's fields with their names (a field left out by `skip_serializing_if` is absent,
//!   not confused with its neighbour), an enum variant by its index and name.
//!
//! Keys compare (`Ord`) as byte strings; only equality means anything.

use serde::ser::{self, Serialize};

/// The key of `value`, appended to `out`.
///
/// # Errors
///
/// Never for the derived `Serialize` of plain data; an error only passes on one a hand-written
/// `Serialize` raises (as its text).
pub fn write_key<T: Serialize + ?Sized>(value: &T, out: &mut Vec<u8>) -> Result<(), KeyError> {
    value.serialize(&mut KeyWriter { out })
}

/// A `Serialize` implementation's own error, raised while writing a key.
#[derive(Debug)]
pub struct KeyError(pub String);

impl std::fmt::Display for KeyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for KeyError {}

impl ser::Error for KeyError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        KeyError(msg.to_string())
    }
}

/// The serializer behind [`write_key`].
struct KeyWriter<'a> {
    out: &'a mut Vec<u8>,
}

impl KeyWriter<'_> {
    fn tag(&mut self, t: u8) {
        self.out.push(t);
    }
    fn len(&mut self, n: usize) {
        self.out.extend_from_slice(&(n as u64).to_le_bytes());
    }
    fn bytes(&mut self, t: u8, b: &[u8]) {
        self.tag(t);
        self.len(b.len());
        self.out.extend_from_slice(b);
    }
    /// An enum variant: its index and name.
    fn variant(&mut self, t: u8, index: u32, name: &str) {
        self.tag(t);
        self.out.extend_from_slice(&index.to_le_bytes());
        self.bytes(b's', name.as_bytes());
    }
}

/// Tags of the kinds of value.
mod tag {
    pub const BOOL: u8 = 1;
    pub const INT: u8 = 2;
    pub const UINT: u8 = 3;
    pub const F32: u8 = 4;
    pub const F64: u8 = 5;
    pub const CHAR: u8 = 6;
    pub const STR: u8 = 7;
    pub const BYTES: u8 = 8;
    pub const NONE: u8 = 9;
    pub const SOME: u8 = 10;
    pub const UNIT: u8 = 11;
    pub const UNIT_STRUCT: u8 = 12;
    pub const UNIT_VARIANT: u8 = 13;
    pub const NEWTYPE_STRUCT: u8 = 14;
    pub const NEWTYPE_VARIANT: u8 = 15;
    pub const SEQ: u8 = 16;
    pub const SEQ_OPEN: u8 = 17;
    pub const TUPLE: u8 = 18;
    pub const TUPLE_STRUCT: u8 = 19;
    pub const TUPLE_VARIANT: u8 = 20;
    pub const MAP: u8 = 21;
    pub const MAP_OPEN: u8 = 22;
    pub const STRUCT: u8 = 23;
    pub const STRUCT_VARIANT: u8 = 24;
    pub const FIELD: u8 = 25;
    pub const SKIPPED: u8 = 26;
    pub const END: u8 = 27;
}

impl<'a, 'b> ser::Serializer for &'a mut KeyWriter<'b> {
    type Ok = ();
    type Error = KeyError;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = Self;
    type SerializeMap = Self;
    type SerializeStruct = Self;
    type SerializeStructVariant = Self;

    fn serialize_bool(self, v: bool) -> Result<(), KeyError> {
        self.tag(tag::BOOL);
        self.out.push(u8::from(v));
        Ok(())
    }
    fn serialize_i8(self, v: i8) -> Result<(), KeyError> {
        self.serialize_i64(i64::from(v))
    }
    fn serialize_i16(self, v: i16) -> Result<(), KeyError> {
        self.serialize_i64(i64::from(v))
    }
    fn serialize_i32(self, v: i32) -> Result<(), KeyError> {
        self.serialize_i64(i64::from(v))
    }
    fn serialize_i64(self, v: i64) -> Result<(), KeyError> {
        self.serialize_i128(i128::from(v))
    }
    fn serialize_i128(self, v: i128) -> Result<(), KeyError> {
        self.tag(tag::INT);
        self.out.extend_from_slice(&v.to_le_bytes());
        Ok(())
    }
    fn serialize_u8(self, v: u8) -> Result<(), KeyError> {
        self.serialize_u64(u64::from(v))
    }
    fn serialize_u16(self, v: u16) -> Result<(), KeyError> {
        self.serialize_u64(u64::from(v))
    }
    fn serialize_u32(self, v: u32) -> Result<(), KeyError> {
        self.serialize_u64(u64::from(v))
    }
    fn serialize_u64(self, v: u64) -> Result<(), KeyError> {
        self.serialize_u128(u128::from(v))
    }
    fn serialize_u128(self, v: u128) -> Result<(), KeyError> {
        self.tag(tag::UINT);
        self.out.extend_from_slice(&v.to_le_bytes());
        Ok(())
    }
    fn serialize_f32(self, v: f32) -> Result<(), KeyError> {
        self.tag(tag::F32);
        self.out.extend_from_slice(&v.to_bits().to_le_bytes());
        Ok(())
    }
    fn serialize_f64(self, v: f64) -> Result<(), KeyError> {
        self.tag(tag::F64);
        self.out.extend_from_slice(&v.to_bits().to_le_bytes());
        Ok(())
    }
    fn serialize_char(self, v: char) -> Result<(), KeyError> {
        self.tag(tag::CHAR);
        self.out.extend_from_slice(&u32::from(v).to_le_bytes());
        Ok(())
    }
    fn serialize_str(self, v: &str) -> Result<(), KeyError> {
        self.bytes(tag::STR, v.as_bytes());
        Ok(())
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<(), KeyError> {
        self.bytes(tag::BYTES, v);
        Ok(())
    }
    fn serialize_none(self) -> Result<(), KeyError> {
        self.tag(tag::NONE);
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), KeyError> {
        self.tag(tag::SOME);
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), KeyError> {
        self.tag(tag::UNIT);
        Ok(())
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<(), KeyError> {
        self.bytes(tag::UNIT_STRUCT, name.as_bytes());
        Ok(())
    }
    fn serialize_unit_variant(self, _name: &'static str, index: u32, variant: &'static str) -> Result<(), KeyError> {
        self.variant(tag::UNIT_VARIANT, index, variant);
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, name: &'static str, value: &T) -> Result<(), KeyError> {
        self.bytes(tag::NEWTYPE_STRUCT, name.as_bytes());
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(self, _name: &'static str, index: u32, variant: &'static str, value: &T) -> Result<(), KeyError> {
        self.variant(tag::NEWTYPE_VARIANT, index, variant);
        value.serialize(self)
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Self, KeyError> {
        // a known length is written first; an unknown one leaves the END mark to close it
        match len {
            Some(n) => {
                self.tag(tag::SEQ);
                self.len(n);
            }
            None => self.tag(tag::SEQ_OPEN),
        }
        Ok(self)
    }
    fn serialize_tuple(self, len: usize) -> Result<Self, KeyError> {
        self.tag(tag::TUPLE);
        self.len(len);
        Ok(self)
    }
    fn serialize_tuple_struct(self, name: &'static str, len: usize) -> Result<Self, KeyError> {
        self.bytes(tag::TUPLE_STRUCT, name.as_bytes());
        self.len(len);
        Ok(self)
    }
    fn serialize_tuple_variant(self, _name: &'static str, index: u32, variant: &'static str, len: usize) -> Result<Self, KeyError> {
        self.variant(tag::TUPLE_VARIANT, index, variant);
        self.len(len);
        Ok(self)
    }
    fn serialize_map(self, len: Option<usize>) -> Result<Self, KeyError> {
        match len {
            Some(n) => {
                self.tag(tag::MAP);
                self.len(n);
            }
            None => self.tag(tag::MAP_OPEN),
        }
        Ok(self)
    }
    fn serialize_struct(self, name: &'static str, _len: usize) -> Result<Self, KeyError> {
        // the fields are named one by one (a skipped one leaves no trace but its absence)
        self.bytes(tag::STRUCT, name.as_bytes());
        Ok(self)
    }
    fn serialize_struct_variant(self, _name: &'static str, index: u32, variant: &'static str, _len: usize) -> Result<Self, KeyError> {
        self.variant(tag::STRUCT_VARIANT, index, variant);
        Ok(self)
    }
}

/// The compound serializers whose parts are values one after another (`$method` each), closed
/// by an END mark.
macro_rules! sequence_of_values {
    ($($trait:ident :: $method:ident),*) => {$(
        impl ser::$trait for &mut KeyWriter<'_> {
            type Ok = ();
            type Error = KeyError;
            fn $method<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), KeyError> {
                value.serialize(&mut **self)
            }
            fn end(self) -> Result<(), KeyError> {
                self.tag(tag::END);
                Ok(())
            }
        }
    )*};
}

sequence_of_values!(SerializeSeq::serialize_element, SerializeTuple::serialize_element, SerializeTupleStruct::serialize_field, SerializeTupleVariant::serialize_field);

/// The struct serializers: each field by its name (a skipped one marked as such), closed by an
/// END mark.
macro_rules! named_fields {
    ($($trait:ident),*) => {$(
        impl ser::$trait for &mut KeyWriter<'_> {
            type Ok = ();
            type Error = KeyError;
            fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Result<(), KeyError> {
                self.bytes(tag::FIELD, key.as_bytes());
                value.serialize(&mut **self)
            }
            fn skip_field(&mut self, key: &'static str) -> Result<(), KeyError> {
                self.bytes(tag::SKIPPED, key.as_bytes());
                Ok(())
            }
            fn end(self) -> Result<(), KeyError> {
                self.tag(tag::END);
                Ok(())
            }
        }
    )*};
}

named_fields!(SerializeStruct, SerializeStructVariant);

impl ser::SerializeMap for &mut KeyWriter<'_> {
    type Ok = ();
    type Error = KeyError;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), KeyError> {
        key.serialize(&mut **self)
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), KeyError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> Result<(), KeyError> {
        self.tag(tag::END);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;

    fn key<T: Serialize + ?Sized>(v: &T) -> Vec<u8> {
        let mut out = Vec::new();
        write_key(v, &mut out).expect("plain data");
        out
    }

    #[derive(Serialize)]
    struct Two {
        a: Option<f64>,
        #[serde(skip_serializing_if = "Option::is_none")]
        b: Option<f64>,
        #[serde(skip_serializing_if = "Option::is_none")]
        c: Option<f64>,
    }

    #[derive(Serialize)]
    #[serde(untagged)]
    enum OneOrMany {
        One(f64),
        Many(Vec<f64>),
    }

    #[test]
    fn numbers_are_keyed_by_their_bits() {
        assert_eq!(key(&1.5f64), key(&1.5f64));
        assert_ne!(key(&0.0f64), key(&-0.0f64), "0 and -0 step differently in a sign-sensitive path");
        assert_eq!(key(&f64::NAN), key(&f64::NAN));
        assert_ne!(key(&f64::NAN), key(&f64::from_bits(f64::NAN.to_bits() ^ 1)));
        assert_ne!(key(&f64::INFINITY), key(&f64::NAN));
        assert_ne!(key(&1.0f64), key(&1.0f64.next_up()));
        assert_ne!(key(&1u64), key(&1i64));
        assert_ne!(key(&1.0f64), key(&1u64));
    }

    #[test]
    fn lengths_tags_and_field_names_keep_different_values_apart() {
        // concatenations that would be the same bytes without lengths
        assert_ne!(key(&("ab", "c")), key(&("a", "bc")));
        assert_ne!(key(&vec![vec![1.0], vec![]]), key(&vec![vec![], vec![1.0]]));
        // a skipped field is told from its neighbour by its name
        assert_ne!(key(&Two { a: None, b: Some(1.0), c: None }), key(&Two { a: None, b: None, c: Some(1.0) }));
        assert_eq!(key(&Two { a: Some(2.0), b: None, c: Some(1.0) }), key(&Two { a: Some(2.0), b: None, c: Some(1.0) }));
        // untagged variants are told apart by the shape of what they write
        assert_ne!(key(&OneOrMany::One(1.0)), key(&OneOrMany::Many(vec![1.0])));
        assert_ne!(key(&Some(1.0)), key(&1.0));
        assert_ne!(key(&None::<f64>), key(&()));
    }
}
