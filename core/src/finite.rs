//! Whether a fitted model holds only finite numbers: every fit ends with
//! [`check_finite`], so a NaN or an infinity becomes an [`Error`] the user
//! reads, never a model the studio draws or saves (`serde_json` writes a NaN
//! as `null`, which no reader accepts back).
//!
//! The check walks the model through its own `Serialize` impl (a
//! serializer that only looks at numbers), so it sees exactly what a saved
//! file would hold and needs no per-model code.

use serde::ser::{self, Serialize};

use crate::error::{Error, Result};

/// `Err(Error::Numerical)` naming the first non-finite number's path (as
/// `what.field[index]…`) when `model` holds one.
pub fn check_finite<T: Serialize + ?Sized>(what: &str, model: &T) -> Result<()> {
    let mut walker = Walker {
        path: Vec::new(),
        found: None,
    };
    // The walker's only error is `Stop` (found, or a type it cannot walk).
    let _ = model.serialize(&mut walker);
    match walker.found {
        Some(path) => Err(Error::numerical_at(
            crate::error::NumericalFailure::NonFinite,
            format!("the fit of {what} produced it at {what}{path}"),
        )),
        None => Ok(()),
    }
}

struct Walker {
    path: Vec<Step>,
    found: Option<String>,
}

/// One step of the path to a number, formatted only when a non-finite one
/// is found (formatting every element's index took a tenth of a DMP fit).
#[derive(Clone, Copy)]
enum Step {
    Field(&'static str),
    Index(usize),
}

impl std::fmt::Display for Step {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Step::Field(name) => write!(f, ".{name}"),
            Step::Index(i) => write!(f, "[{i}]"),
        }
    }
}

#[derive(Debug)]
struct Stop;

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a non-finite number")
    }
}

impl std::error::Error for Stop {}

impl ser::Error for Stop {
    fn custom<T: std::fmt::Display>(_: T) -> Self {
        Stop
    }
}

impl Walker {
    fn number(&mut self, v: f64) -> std::result::Result<(), Stop> {
        if v.is_finite() {
            Ok(())
        } else {
            self.found = Some(self.path.iter().map(Step::to_string).collect());
            Err(Stop)
        }
    }

    fn at<T: Serialize + ?Sized>(
        &mut self,
        step: Step,
        value: &T,
    ) -> std::result::Result<(), Stop> {
        self.path.push(step);
        let out = value.serialize(&mut *self);
        self.path.pop();
        out
    }
}

type Done = std::result::Result<(), Stop>;

/// Sequences and maps count their elements for the path.
struct Compound<'a> {
    walker: &'a mut Walker,
    index: usize,
}

impl<'a> ser::Serializer for &'a mut Walker {
    type Ok = ();
    type Error = Stop;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Compound<'a>;
    type SerializeMap = Compound<'a>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Compound<'a>;

    fn serialize_bool(self, _: bool) -> Done {
        Ok(())
    }
    fn serialize_i8(self, _: i8) -> Done {
        Ok(())
    }
    fn serialize_i16(self, _: i16) -> Done {
        Ok(())
    }
    fn serialize_i32(self, _: i32) -> Done {
        Ok(())
    }
    fn serialize_i64(self, _: i64) -> Done {
        Ok(())
    }
    fn serialize_u8(self, _: u8) -> Done {
        Ok(())
    }
    fn serialize_u16(self, _: u16) -> Done {
        Ok(())
    }
    fn serialize_u32(self, _: u32) -> Done {
        Ok(())
    }
    fn serialize_u64(self, _: u64) -> Done {
        Ok(())
    }
    fn serialize_f32(self, v: f32) -> Done {
        self.number(f64::from(v))
    }
    fn serialize_f64(self, v: f64) -> Done {
        self.number(v)
    }
    fn serialize_char(self, _: char) -> Done {
        Ok(())
    }
    fn serialize_str(self, _: &str) -> Done {
        Ok(())
    }
    fn serialize_bytes(self, _: &[u8]) -> Done {
        Ok(())
    }
    fn serialize_none(self) -> Done {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Done {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Done {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Done {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Done {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, value: &T) -> Done {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        value: &T,
    ) -> Done {
        self.at(Step::Field(variant), value)
    }
    fn serialize_seq(self, _: Option<usize>) -> std::result::Result<Compound<'a>, Stop> {
        Ok(Compound {
            walker: self,
            index: 0,
        })
    }
    fn serialize_tuple(self, _: usize) -> std::result::Result<Compound<'a>, Stop> {
        self.serialize_seq(None)
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Compound<'a>, Stop> {
        self.serialize_seq(None)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Compound<'a>, Stop> {
        self.serialize_seq(None)
    }
    fn serialize_map(self, _: Option<usize>) -> std::result::Result<Compound<'a>, Stop> {
        self.serialize_seq(None)
    }
    fn serialize_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Compound<'a>, Stop> {
        self.serialize_seq(None)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Compound<'a>, Stop> {
        self.serialize_seq(None)
    }
}

impl Compound<'_> {
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Done {
        let step = Step::Index(self.index);
        self.index += 1;
        self.walker.at(step, value)
    }
}

impl ser::SerializeSeq for Compound<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Done {
        self.element(value)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeTuple for Compound<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Done {
        self.element(value)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeTupleStruct for Compound<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Done {
        self.element(value)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeTupleVariant for Compound<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Done {
        self.element(value)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeMap for Compound<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, _: &T) -> Done {
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Done {
        self.element(value)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeStruct for Compound<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Done {
        self.walker.at(Step::Field(key), value)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeStructVariant for Compound<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Done {
        self.walker.at(Step::Field(key), value)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Serialize)]
    struct Model {
        weights: Vec<f64>,
        inner: Option<Inner>,
    }

    #[derive(serde::Serialize)]
    struct Inner {
        scale: f32,
    }

    #[test]
    fn a_non_finite_number_is_found_with_its_path() {
        let fine = Model {
            weights: vec![1.0, -2.0],
            inner: Some(Inner { scale: 3.0 }),
        };
        assert_eq!(check_finite("model", &fine), Ok(()));
        let nan = Model {
            weights: vec![1.0, f64::NAN],
            inner: None,
        };
        assert_eq!(
            check_finite("model", &nan),
            Err(Error::numerical_at(
                crate::error::NumericalFailure::NonFinite,
                "the fit of model produced it at model.weights[1]"
            ))
        );
        let inf = Model {
            weights: vec![],
            inner: Some(Inner {
                scale: f32::INFINITY,
            }),
        };
        assert!(matches!(
            check_finite("m", &inf),
            Err(Error::Numerical { detail: Some(s), .. }) if s.ends_with("m.inner.scale")
        ));
        // nalgebra's serde: matrices are sequences of numbers too.
        let m = nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 2.0, f64::NEG_INFINITY, 4.0]);
        assert!(check_finite("w", &m).is_err());
    }
}
