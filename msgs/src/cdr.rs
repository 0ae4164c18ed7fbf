//! XCDR1 (plain CDR, little-endian) encoding of serde types, the wire format of ROS 2 topics and bags.
//!
//! A message is a 4-byte encapsulation header (`00 01 00 00`: CDR, little-endian) followed by the
//! body. Every primitive is aligned to its own size, counted from the start of the body; strings are
//! a `u32` length that includes the terminating NUL, then the bytes and the NUL; sequences are a
//! `u32` element count then the elements; fixed arrays (serde tuples) and structs are their elements
//! back to back. CDR is not self-describing, so decoding is driven by the target type.

use serde::de::{self, DeserializeSeed, SeqAccess, Visitor};
use serde::ser::{self, Serialize};

/// Encapsulation header of little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a value could not be encoded to or decoded from CDR.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum CdrError {
    /// The input ended before the value did.
    #[error("CDR data truncated: needed {needed} bytes at offset {offset}, only {available} left")]
    Truncated {
        offset: usize,
        needed: usize,
        available: usize,
    },
    /// The encapsulation header is missing or names an encoding we do not read.
    #[error(
        "unsupported CDR encapsulation header {0:02x?} (expected little-endian CDR 00 01 00 00)"
    )]
    Encapsulation(Vec<u8>),
    /// A string is not NUL-terminated, has length 0, or is not UTF-8.
    #[error("invalid CDR string at offset {offset}: {reason}")]
    InvalidString { offset: usize, reason: &'static str },
    /// A bool byte other than 0 or 1.
    #[error("invalid CDR bool {value} at offset {offset}")]
    InvalidBool { offset: usize, value: u8 },
    /// A sequence count that cannot fit in the bytes that are left.
    #[error(
        "CDR sequence of {count} elements at offset {offset} exceeds the {available} bytes left"
    )]
    SequenceTooLong {
        offset: usize,
        count: usize,
        available: usize,
    },
    /// A sequence or string longer than CDR's u32 length field allows.
    #[error("length {0} does not fit CDR's u32 length field")]
    LengthOverflow(usize),
    /// A serde construct with no CDR mapping in ROS 2 (maps, options, chars, untyped data).
    #[error("{0} has no ROS 2 CDR mapping")]
    Unsupported(&'static str),
    /// Error raised by a type's own Serialize/Deserialize implementation.
    #[error("{0}")]
    Custom(String),
}

impl ser::Error for CdrError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        CdrError::Custom(msg.to_string())
    }
}

impl de::Error for CdrError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        CdrError::Custom(msg.to_string())
    }
}

/// Encodes `value` as a complete CDR message (header included).
pub fn to_vec<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>, CdrError> {
    let mut ser = Serializer {
        buf: Vec::with_capacity(64),
    };
    ser.buf.extend_from_slice(&CDR_LE_HEADER);
    value.serialize(&mut ser)?;
    Ok(ser.buf)
}

/// Decodes a complete CDR message (header included) into `T`.
pub fn from_slice<T: de::DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    match bytes.get(..4) {
        Some(h) if h[..2] == CDR_LE_HEADER[..2] => {}
        Some(h) => return Err(CdrError::Encapsulation(h.to_vec())),
        None => return Err(CdrError::Encapsulation(bytes.to_vec())),
    }
    let mut de = Deserializer {
        body: &bytes[4..],
        pos: 0,
    };
    T::deserialize(&mut de)
}

struct Serializer {
    buf: Vec<u8>,
}

impl Serializer {
    /// Pads with zeros so the next write starts at a multiple of `align` within the body.
    fn align(&mut self, align: usize) {
        let body_len = self.buf.len() - CDR_LE_HEADER.len();
        let pad = (align - body_len % align) % align;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    fn put<const N: usize>(&mut self, bytes: [u8; N]) {
        self.align(N);
        self.buf.extend_from_slice(&bytes);
    }

    fn put_len(&mut self, len: usize) -> Result<(), CdrError> {
        let len = u32::try_from(len).map_err(|_| CdrError::LengthOverflow(len))?;
        self.put(len.to_le_bytes());
        Ok(())
    }
}

impl ser::Serializer for &mut Serializer {
    type Ok = ();
    type Error = CdrError;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = ser::Impossible<(), CdrError>;
    type SerializeMap = ser::Impossible<(), CdrError>;
    type SerializeStruct = Self;
    type SerializeStructVariant = ser::Impossible<(), CdrError>;

    fn serialize_bool(self, v: bool) -> Result<(), CdrError> {
        self.put([u8::from(v)]);
        Ok(())
    }
    fn serialize_i8(self, v: i8) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_i16(self, v: i16) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_i32(self, v: i32) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_i64(self, v: i64) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_u8(self, v: u8) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_u16(self, v: u16) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_u32(self, v: u32) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_u64(self, v: u64) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_f32(self, v: f32) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_f64(self, v: f64) -> Result<(), CdrError> {
        self.put(v.to_le_bytes());
        Ok(())
    }
    fn serialize_char(self, _v: char) -> Result<(), CdrError> {
        Err(CdrError::Unsupported("char"))
    }
    fn serialize_str(self, v: &str) -> Result<(), CdrError> {
        self.put_len(v.len() + 1)?;
        self.buf.extend_from_slice(v.as_bytes());
        self.buf.push(0);
        Ok(())
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<(), CdrError> {
        self.put_len(v.len())?;
        self.buf.extend_from_slice(v);
        Ok(())
    }
    fn serialize_none(self) -> Result<(), CdrError> {
        Err(CdrError::Unsupported("Option"))
    }
    fn serialize_some<T: Serialize + ?Sized>(self, _value: &T) -> Result<(), CdrError> {
        Err(CdrError::Unsupported("Option"))
    }
    fn serialize_unit(self) -> Result<(), CdrError> {
        Ok(())
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<(), CdrError> {
        Ok(())
    }
    fn serialize_unit_variant(
        self,
        _name: &'static str,
        _variant_index: u32,
        _variant: &'static str,
    ) -> Result<(), CdrError> {
        // No message uses an enum; refusing both ways keeps encode and decode symmetric.
        Err(CdrError::Unsupported("enum"))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        value: &T,
    ) -> Result<(), CdrError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        _variant_index: u32,
        _variant: &'static str,
        _value: &T,
    ) -> Result<(), CdrError> {
        Err(CdrError::Unsupported("enum with data"))
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Self, CdrError> {
        let len = len.ok_or(CdrError::Unsupported("sequence of unknown length"))?;
        self.put_len(len)?;
        Ok(self)
    }
    fn serialize_tuple(self, _len: usize) -> Result<Self, CdrError> {
        Ok(self)
    }
    fn serialize_tuple_struct(self, _name: &'static str, _len: usize) -> Result<Self, CdrError> {
        Ok(self)
    }
    fn serialize_tuple_variant(
        self,
        _name: &'static str,
        _variant_index: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeTupleVariant, CdrError> {
        Err(CdrError::Unsupported("enum with data"))
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<Self::SerializeMap, CdrError> {
        Err(CdrError::Unsupported("map"))
    }
    fn serialize_struct(self, _name: &'static str, _len: usize) -> Result<Self, CdrError> {
        Ok(self)
    }
    fn serialize_struct_variant(
        self,
        _name: &'static str,
        _variant_index: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeStructVariant, CdrError> {
        Err(CdrError::Unsupported("enum with data"))
    }
}

impl ser::SerializeSeq for &mut Serializer {
    type Ok = ();
    type Error = CdrError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CdrError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

impl ser::SerializeTuple for &mut Serializer {
    type Ok = ();
    type Error = CdrError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CdrError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

impl ser::SerializeTupleStruct for &mut Serializer {
    type Ok = ();
    type Error = CdrError;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CdrError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

impl ser::SerializeStruct for &mut Serializer {
    type Ok = ();
    type Error = CdrError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        _key: &'static str,
        value: &T,
    ) -> Result<(), CdrError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

struct Deserializer<'a> {
    body: &'a [u8],
    pos: usize,
}

impl<'a> Deserializer<'a> {
    fn remaining(&self) -> usize {
        self.body.len().saturating_sub(self.pos)
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], CdrError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&end| end <= self.body.len())
            .ok_or(CdrError::Truncated {
                offset: self.pos + CDR_LE_HEADER.len(),
                needed: n,
                available: self.remaining(),
            })?;
        let out = &self.body[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    fn get<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        let pad = (N - self.pos % N) % N;
        if pad > 0 {
            self.take(pad)?;
        }
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    fn get_len(&mut self) -> Result<usize, CdrError> {
        Ok(u32::from_le_bytes(self.get()?) as usize)
    }

    fn get_str(&mut self) -> Result<&'a str, CdrError> {
        let len = self.get_len()?;
        let offset = self.pos + CDR_LE_HEADER.len();
        if len == 0 {
            return Err(CdrError::InvalidString {
                offset,
                reason: "length 0 (a CDR string always holds its NUL)",
            });
        }
        let raw = self.take(len)?;
        let (text, nul) = raw.split_at(len - 1);
        if nul != [0] {
            return Err(CdrError::InvalidString {
                offset,
                reason: "not NUL-terminated",
            });
        }
        std::str::from_utf8(text).map_err(|_| CdrError::InvalidString {
            offset,
            reason: "not UTF-8",
        })
    }
}

/// Reads exactly `len` elements back to back: a struct's fields, a fixed array, a sequence's body.
struct Elements<'d, 'a> {
    de: &'d mut Deserializer<'a>,
    left: usize,
}

impl<'de, 'a: 'de> SeqAccess<'de> for Elements<'_, 'a> {
    type Error = CdrError;
    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, CdrError> {
        if self.left == 0 {
            return Ok(None);
        }
        self.left -= 1;
        seed.deserialize(&mut *self.de).map(Some)
    }
    fn size_hint(&self) -> Option<usize> {
        Some(self.left)
    }
}

macro_rules! primitive {
    ($method:ident, $visit:ident, $ty:ty) => {
        fn $method<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
            visitor.$visit(<$ty>::from_le_bytes(self.get()?))
        }
    };
}

impl<'de, 'a: 'de> de::Deserializer<'de> for &mut Deserializer<'a> {
    type Error = CdrError;

    fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("untyped (self-describing) data"))
    }
    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        let offset = self.pos + CDR_LE_HEADER.len();
        match self.get::<1>()?[0] {
            0 => visitor.visit_bool(false),
            1 => visitor.visit_bool(true),
            value => Err(CdrError::InvalidBool { offset, value }),
        }
    }
    primitive!(deserialize_i8, visit_i8, i8);
    primitive!(deserialize_i16, visit_i16, i16);
    primitive!(deserialize_i32, visit_i32, i32);
    primitive!(deserialize_i64, visit_i64, i64);
    primitive!(deserialize_u8, visit_u8, u8);
    primitive!(deserialize_u16, visit_u16, u16);
    primitive!(deserialize_u32, visit_u32, u32);
    primitive!(deserialize_u64, visit_u64, u64);
    primitive!(deserialize_f32, visit_f32, f32);
    primitive!(deserialize_f64, visit_f64, f64);

    fn deserialize_char<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("char"))
    }
    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        visitor.visit_borrowed_str(self.get_str()?)
    }
    fn deserialize_string<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        self.deserialize_str(visitor)
    }
    fn deserialize_bytes<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        let len = self.get_len()?;
        visitor.visit_borrowed_bytes(self.take(len)?)
    }
    fn deserialize_byte_buf<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        self.deserialize_bytes(visitor)
    }
    fn deserialize_option<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("Option"))
    }
    fn deserialize_unit<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        visitor.visit_unit()
    }
    fn deserialize_unit_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        visitor.visit_unit()
    }
    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        visitor.visit_newtype_struct(self)
    }
    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        let count = self.get_len()?;
        // Every element of every ROS 2 type takes at least one byte: a larger count is corrupt,
        // and refusing it here keeps a hostile count from driving a huge allocation.
        if count > self.remaining() {
            return Err(CdrError::SequenceTooLong {
                offset: self.pos + CDR_LE_HEADER.len(),
                count,
                available: self.remaining(),
            });
        }
        visitor.visit_seq(Elements {
            de: self,
            left: count,
        })
    }
    fn deserialize_tuple<V: Visitor<'de>>(
        self,
        len: usize,
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        visitor.visit_seq(Elements {
            de: self,
            left: len,
        })
    }
    fn deserialize_tuple_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        len: usize,
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        self.deserialize_tuple(len, visitor)
    }
    fn deserialize_map<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("map"))
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        self.deserialize_tuple(fields.len(), visitor)
    }
    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("enum"))
    }
    fn deserialize_identifier<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("identifier"))
    }
    fn deserialize_ignored_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("ignored value"))
    }
    fn is_human_readable(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    struct Mixed {
        a: u8,
        b: f64,
        c: String,
        d: u16,
        e: Vec<f32>,
        f: bool,
    }

    #[test]
    fn aligns_from_the_body_not_the_buffer() {
        let m = Mixed {
            a: 7,
            b: 1.5,
            c: "ab".into(),
            d: 3,
            e: vec![2.0],
            f: true,
        };
        let bytes = to_vec(&m).unwrap();
        let mut expected = vec![0, 1, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0];
        expected.extend_from_slice(&1.5f64.to_le_bytes());
        expected.extend_from_slice(&[3, 0, 0, 0, b'a', b'b', 0]);
        expected.extend_from_slice(&[0, 3, 0]); // pad to 2, then d
        expected.extend_from_slice(&[0, 0]); // pad to 4 before the count
        expected.extend_from_slice(&[1, 0, 0, 0]);
        expected.extend_from_slice(&2.0f32.to_le_bytes());
        expected.push(1);
        assert_eq!(bytes, expected);
        assert_eq!(from_slice::<Mixed>(&bytes).unwrap(), m);
    }

    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        let m = Mixed {
            a: 1,
            b: 2.0,
            c: "hello".into(),
            d: 4,
            e: vec![1.0, 2.0, 3.0],
            f: false,
        };
        let bytes = to_vec(&m).unwrap();
        for cut in 0..bytes.len() {
            assert!(from_slice::<Mixed>(&bytes[..cut]).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn hostile_lengths_are_refused() {
        let mut bytes = CDR_LE_HEADER.to_vec();
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            from_slice::<Vec<f64>>(&bytes),
            Err(CdrError::SequenceTooLong { .. })
        ));
        assert!(matches!(
            from_slice::<String>(&bytes),
            Err(CdrError::Truncated { .. })
        ));
        let mut zero = CDR_LE_HEADER.to_vec();
        zero.extend_from_slice(&0u32.to_le_bytes());
        assert!(matches!(
            from_slice::<String>(&zero),
            Err(CdrError::InvalidString { .. })
        ));
    }

    #[test]
    fn big_endian_and_garbage_headers_are_named() {
        let err = from_slice::<u32>(&[0, 0, 0, 0, 1, 0, 0, 0]).unwrap_err();
        assert!(err.to_string().contains("00, 00, 00, 00"), "{err}");
        assert!(from_slice::<u32>(&[0, 1]).is_err());
    }
}
