//! The SCHEMA text is derived from the real types, not just written beside them.
//!
//! A tracing serde `Deserializer` walks `Message::deserialize` the way postcard would,
//! recording every struct (name, fields in order, field types), every enum (variants
//! in order, their payloads) and every list's capacity (found by offering elements
//! until heapless refuses one). The recorded schema must equal `protocol::SCHEMA` line
//! for line, so changing any wire type without changing the text fails here; and the
//! worst-case sizes computed from the recorded schema must equal `MAX_FRAME` and the
//! per-variant bounds, so neither postcard's derived `MaxSize` nor the per-variant
//! table can drift either.

// Test code may panic and cast freely: the panic contract (`[workspace.lints]`,
// protocol/README.md "Panic contract") is for library code.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_possible_wrap,
    clippy::cast_precision_loss,
    clippy::cast_lossless
)]

use std::collections::{BTreeMap, HashMap};
use std::fmt;

use protocol::{MAX_FRAME, Message, SCHEMA, SCHEMA_ID, fnv1a32, varint_max_len};
use serde::Deserialize;
use serde::de::{
    self, DeserializeSeed, EnumAccess, IntoDeserializer, SeqAccess, VariantAccess, Visitor,
};

#[derive(Debug, Clone, PartialEq)]
enum Ty {
    Prim(&'static str),
    List(Box<Ty>, usize),
    /// A fixed-size array `[T; N]` (postcard: N elements, no length).
    Array(Box<Ty>, usize),
    Opt(Box<Ty>),
    Named(String),
}

impl fmt::Display for Ty {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Ty::Prim(p) => f.write_str(p),
            Ty::List(t, n) => write!(f, "Vec<{t}, {n}>"),
            Ty::Array(t, n) => write!(f, "[{t}; {n}]"),
            Ty::Opt(t) => write!(f, "Option<{t}>"),
            Ty::Named(n) => f.write_str(n),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Variant {
    Unit,
    Newtype(Ty),
    Struct(Vec<(String, Ty)>),
}

#[derive(Debug)]
struct TErr {
    msg: String,
    len: Option<usize>,
}

impl fmt::Display for TErr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.msg)
    }
}
impl std::error::Error for TErr {}
impl de::Error for TErr {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        TErr {
            msg: msg.to_string(),
            len: None,
        }
    }
    fn invalid_length(len: usize, exp: &dyn de::Expected) -> Self {
        TErr {
            msg: format!("invalid length {len}, expected {exp}"),
            len: Some(len),
        }
    }
}

#[derive(Default)]
struct Tracer {
    visits: HashMap<&'static str, usize>,
    last: Option<Ty>,
    path: Vec<String>,
    caps: HashMap<String, usize>,
    restart: bool,
    field_types: Vec<Vec<Ty>>,
    structs: BTreeMap<String, Vec<(String, Ty)>>,
    enums: BTreeMap<String, Vec<Option<(String, Variant)>>>,
}

impl Tracer {
    fn take_last(&mut self) -> Ty {
        self.last.take().expect("a value was traced")
    }

    /// Pops the field types recorded for a struct whose visitor returned `ok`.
    fn fields(&mut self, fields: &'static [&'static str], ok: bool) -> Vec<(String, Ty)> {
        let types = self.field_types.pop().expect("field frame pushed");
        if ok {
            assert_eq!(types.len(), fields.len(), "struct visitor read every field");
        }
        fields.iter().map(|f| f.to_string()).zip(types).collect()
    }
}

macro_rules! prim {
    ($($method:ident => $name:literal, $visit:ident($val:expr)),+ $(,)?) => {
        $(fn $method<V: Visitor<'de>>(self, v: V) -> Result<V::Value, TErr> {
            self.last = Some(Ty::Prim($name));
            v.$visit($val)
        })+
    };
}

macro_rules! unsupported {
    ($($method:ident),+ $(,)?) => {
        $(fn $method<V: Visitor<'de>>(self, _v: V) -> Result<V::Value, TErr> {
            Err(de::Error::custom(concat!("wire type not covered by the schema tracer: ", stringify!($method))))
        })+
    };
}

impl<'de> de::Deserializer<'de> for &mut Tracer {
    type Error = TErr;

    prim! {
        deserialize_bool => "bool", visit_bool(false),
        deserialize_u8 => "u8", visit_u8(0),
        deserialize_i8 => "i8", visit_i8(0),
        deserialize_u16 => "u16", visit_u16(0),
        deserialize_u32 => "u32", visit_u32(0),
        deserialize_u64 => "u64", visit_u64(0),
        deserialize_f32 => "f32", visit_f32(0.0),
    }

    unsupported! {
        deserialize_any, deserialize_i16, deserialize_i32, deserialize_i64, deserialize_u128,
        deserialize_i128, deserialize_f64, deserialize_char, deserialize_str,
        deserialize_string, deserialize_bytes, deserialize_byte_buf, deserialize_unit,
        deserialize_map, deserialize_identifier, deserialize_ignored_any,
    }

    fn deserialize_option<V: Visitor<'de>>(self, v: V) -> Result<V::Value, TErr> {
        let out = v.visit_some(&mut *self)?;
        let inner = self.take_last();
        self.last = Some(Ty::Opt(Box::new(inner)));
        Ok(out)
    }

    fn deserialize_seq<V: Visitor<'de>>(self, v: V) -> Result<V::Value, TErr> {
        let key = self.path.join("/");
        match self.caps.get(&key).copied() {
            Some(cap) => {
                let out = v.visit_seq(ListAccess {
                    t: &mut *self,
                    left: cap,
                    elem: None,
                })?;
                let elem = self.take_last();
                self.last = Some(Ty::List(Box::new(elem), cap));
                Ok(out)
            }
            None => {
                // Offer elements until the container refuses one: capacity = refused - 1.
                match v.visit_seq(ListAccess {
                    t: &mut *self,
                    left: 10_000,
                    elem: None,
                }) {
                    Err(TErr { len: Some(len), .. }) => {
                        self.caps.insert(key, len - 1);
                        self.restart = true;
                        Err(de::Error::custom("restart with the capacity known"))
                    }
                    Err(e) => Err(e),
                    Ok(_) => Err(de::Error::custom(format!(
                        "{key}: list accepted 10000 elements: unbounded lists are not allowed"
                    ))),
                }
            }
        }
    }

    /// Fixed-size arrays (`[T; N]`, which serde reads as a tuple of N): N elements of
    /// one type, no length on the wire. Tuples of mixed types are not in the schema.
    fn deserialize_tuple<V: Visitor<'de>>(self, l: usize, v: V) -> Result<V::Value, TErr> {
        let out = v.visit_seq(ListAccess {
            t: &mut *self,
            left: l,
            elem: None,
        })?;
        let elem = self.take_last();
        self.last = Some(Ty::Array(Box::new(elem), l));
        Ok(out)
    }

    fn deserialize_tuple_struct<V: Visitor<'de>>(
        self,
        _n: &'static str,
        _l: usize,
        _v: V,
    ) -> Result<V::Value, TErr> {
        Err(de::Error::custom("tuple structs are not in the schema"))
    }

    fn deserialize_unit_struct<V: Visitor<'de>>(
        self,
        _n: &'static str,
        _v: V,
    ) -> Result<V::Value, TErr> {
        Err(de::Error::custom("unit structs are not in the schema"))
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _n: &'static str,
        _v: V,
    ) -> Result<V::Value, TErr> {
        Err(de::Error::custom("newtype structs are not in the schema"))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, TErr> {
        self.field_types.push(Vec::new());
        let out = v.visit_seq(FieldAccess {
            t: &mut *self,
            owner: name,
            fields,
            i: 0,
        });
        let def = self.fields(fields, out.is_ok());
        let out = out?;
        if let Some(old) = self.structs.insert(name.to_string(), def.clone()) {
            assert_eq!(old, def, "struct {name} traced two ways");
        }
        self.last = Some(Ty::Named(name.to_string()));
        Ok(out)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        name: &'static str,
        variants: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, TErr> {
        // Round-robin per enum: its n-th visit takes variant n mod len, so after enough
        // passes every variant of every (nested) enum has been taken.
        let n = self.visits.entry(name).or_insert(0);
        let idx = *n % variants.len();
        *n += 1;
        self.enums
            .entry(name.to_string())
            .or_insert_with(|| vec![None; variants.len()]);
        let out = v.visit_enum(Choice {
            t: &mut *self,
            name,
            variants,
            idx,
        })?;
        self.last = Some(Ty::Named(name.to_string()));
        Ok(out)
    }
}

struct ListAccess<'a> {
    t: &'a mut Tracer,
    left: usize,
    elem: Option<Ty>,
}

impl<'de> SeqAccess<'de> for ListAccess<'_> {
    type Error = TErr;
    fn next_element_seed<S: DeserializeSeed<'de>>(
        &mut self,
        seed: S,
    ) -> Result<Option<S::Value>, TErr> {
        if self.left == 0 {
            // Leave the element type as the list's "last" for deserialize_seq.
            self.t.last = self.elem.take();
            return Ok(None);
        }
        self.left -= 1;
        let value = seed.deserialize(&mut *self.t)?;
        let ty = self.t.take_last();
        if let Some(prev) = &self.elem {
            assert_eq!(prev, &ty, "list elements of one type");
        }
        self.elem = Some(ty.clone());
        self.t.last = Some(ty);
        Ok(Some(value))
    }
}

struct FieldAccess<'a> {
    t: &'a mut Tracer,
    owner: &'static str,
    fields: &'static [&'static str],
    i: usize,
}

impl<'de> SeqAccess<'de> for FieldAccess<'_> {
    type Error = TErr;
    fn next_element_seed<S: DeserializeSeed<'de>>(
        &mut self,
        seed: S,
    ) -> Result<Option<S::Value>, TErr> {
        let Some(field) = self.fields.get(self.i) else {
            return Ok(None);
        };
        self.i += 1;
        self.t.path.push(format!("{}.{field}", self.owner));
        let value = seed.deserialize(&mut *self.t);
        self.t.path.pop();
        let value = value?;
        let ty = self.t.take_last();
        self.t
            .field_types
            .last_mut()
            .expect("field frame pushed")
            .push(ty);
        Ok(Some(value))
    }
}

struct Choice<'a> {
    t: &'a mut Tracer,
    name: &'static str,
    variants: &'static [&'static str],
    idx: usize,
}

impl<'de, 'a> EnumAccess<'de> for Choice<'a> {
    type Error = TErr;
    type Variant = Choice<'a>;
    fn variant_seed<S: DeserializeSeed<'de>>(self, seed: S) -> Result<(S::Value, Self), TErr> {
        let v = seed.deserialize((self.idx as u32).into_deserializer())?;
        Ok((v, self))
    }
}

impl Choice<'_> {
    fn record(&mut self, variant: Variant) {
        let slot = &mut self.t.enums.get_mut(self.name).expect("enum entry")[self.idx];
        let def = (self.variants[self.idx].to_string(), variant);
        if let Some(old) = slot {
            assert_eq!(old, &def, "variant traced two ways");
        }
        *slot = Some(def);
    }
}

impl<'de> VariantAccess<'de> for Choice<'_> {
    type Error = TErr;
    fn unit_variant(mut self) -> Result<(), TErr> {
        self.record(Variant::Unit);
        Ok(())
    }
    fn newtype_variant_seed<S: DeserializeSeed<'de>>(mut self, seed: S) -> Result<S::Value, TErr> {
        self.t
            .path
            .push(format!("{}::{}", self.name, self.variants[self.idx]));
        let v = seed.deserialize(&mut *self.t);
        self.t.path.pop();
        let v = v?;
        let ty = self.t.take_last();
        self.record(Variant::Newtype(ty));
        Ok(v)
    }
    fn tuple_variant<V: Visitor<'de>>(self, _l: usize, _v: V) -> Result<V::Value, TErr> {
        Err(de::Error::custom("tuple variants are not in the schema"))
    }
    fn struct_variant<V: Visitor<'de>>(
        mut self,
        fields: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, TErr> {
        self.t.field_types.push(Vec::new());
        let owner = self.variants[self.idx];
        let out = v.visit_seq(FieldAccess {
            t: &mut *self.t,
            owner,
            fields,
            i: 0,
        });
        let def = self.t.fields(fields, out.is_ok());
        let out = out?;
        self.record(Variant::Struct(def));
        Ok(out)
    }
}

/// Traces `Message` pass after pass (each enum taking its variants in turn) until every
/// variant of every enum has been seen.
fn trace() -> Tracer {
    let mut t = Tracer::default();
    for _pass in 0..1000 {
        let mut restarts = 0;
        loop {
            t.last = None;
            t.path.clear();
            t.field_types.clear();
            match Message::deserialize(&mut t) {
                Ok(_) => break,
                Err(_) if t.restart => {
                    t.restart = false;
                    restarts += 1;
                    assert!(restarts < 100, "tracer did not converge (capacities)");
                }
                Err(e) => panic!("tracing failed at {:?}: {e}", t.path),
            }
        }
        let done = t.enums.values().all(|vs| vs.iter().all(Option::is_some));
        if done {
            return t;
        }
    }
    panic!("not every variant was reached in 1000 passes");
}

fn fields_text(fields: &[(String, Ty)]) -> String {
    let f: Vec<String> = fields.iter().map(|(n, t)| format!("{n}: {t}")).collect();
    format!("{{ {} }}", f.join(", "))
}

fn render(t: &Tracer) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for (name, fields) in &t.structs {
        out.insert(name.clone(), format!("struct {}", fields_text(fields)));
    }
    for (name, vs) in &t.enums {
        let items: Vec<String> = vs
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let (vname, v) = v.as_ref().expect("every variant traced");
                match v {
                    Variant::Unit => format!("{i} {vname}"),
                    Variant::Newtype(ty) => format!("{i} {vname}({ty})"),
                    Variant::Struct(fields) => format!("{i} {vname} {}", fields_text(fields)),
                }
            })
            .collect();
        out.insert(name.clone(), format!("enum {{ {} }}", items.join(", ")));
    }
    out
}

fn schema_lines() -> BTreeMap<String, String> {
    let mut lines = SCHEMA.lines();
    assert_eq!(lines.next(), Some("crill-protocol schema"), "header line");
    let mut out = BTreeMap::new();
    for line in lines {
        let (name, def) = line
            .split_once(" = ")
            .unwrap_or_else(|| panic!("schema line without ' = ': {line}"));
        assert!(
            out.insert(name.to_string(), def.to_string()).is_none(),
            "{name} defined twice in SCHEMA"
        );
    }
    out
}

#[test]
fn schema_text_matches_the_rust_types() {
    let traced = render(&trace());
    let written = schema_lines();
    for (name, def) in &traced {
        assert_eq!(
            written.get(name),
            Some(def),
            "SCHEMA line for {name} differs from the type; it should read:\n{name} = {def}"
        );
    }
    let extra: Vec<_> = written
        .keys()
        .filter(|k| !traced.contains_key(*k))
        .collect();
    assert!(
        extra.is_empty(),
        "SCHEMA names types not on the wire: {extra:?}"
    );
    assert!(SCHEMA.ends_with('\n'));
    assert_eq!(SCHEMA_ID, fnv1a32(SCHEMA.as_bytes()));
}

fn max_size(t: &Tracer, ty: &Ty) -> usize {
    match ty {
        Ty::Prim("bool" | "u8" | "i8") => 1,
        Ty::Prim("f32") => 4,
        Ty::Prim("u16") => 3,
        Ty::Prim("u32") => 5,
        Ty::Prim("u64") => 10,
        Ty::Prim(p) => panic!("no size rule for {p}"),
        Ty::List(e, n) => varint_max_len(*n as u64) + n * max_size(t, e),
        Ty::Array(e, n) => n * max_size(t, e),
        Ty::Opt(e) => 1 + max_size(t, e),
        Ty::Named(name) => {
            if let Some(fields) = t.structs.get(name) {
                fields.iter().map(|(_, f)| max_size(t, f)).sum()
            } else {
                let vs = &t.enums[name];
                varint_max_len(vs.len() as u64 - 1)
                    + vs.iter()
                        .map(|v| variant_size(t, &v.as_ref().expect("traced").1))
                        .max()
                        .unwrap_or(0)
            }
        }
    }
}

fn variant_size(t: &Tracer, v: &Variant) -> usize {
    match v {
        Variant::Unit => 0,
        Variant::Newtype(ty) => max_size(t, ty),
        Variant::Struct(fields) => fields.iter().map(|(_, f)| max_size(t, f)).sum(),
    }
}

#[test]
fn size_bounds_match_the_traced_schema() {
    let t = trace();
    assert_eq!(max_size(&t, &Ty::Named("Message".into())), MAX_FRAME);
    let tag = varint_max_len(Message::VARIANT_COUNT as u64 - 1);
    let per: Vec<usize> = t.enums["Message"]
        .iter()
        .map(|v| tag + variant_size(&t, &v.as_ref().expect("traced").1))
        .collect();
    assert_eq!(per, Message::MAX_VARIANT_SIZES.to_vec());
}

#[test]
fn tracer_detects_a_changed_capacity() {
    // Guard the guard: the tracer must see capacities (a renamed or resized field must
    // show up in its output).
    let rendered = render(&trace());
    assert_eq!(
        rendered["SensorFrame"],
        "struct { tick: u32, bump: Vec<bool, 8>, range: Vec<f32, 12>, \
         light: Vec<f32, 4>, extra: Vec<f32, 4> }"
    );
    assert!(rendered["Telemetry"].contains("module: Option<u8>"));
}
