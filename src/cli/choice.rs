//! The library's named enums ([`gridmap::choice::Choice`]) as flag values: clap lists every
//! name with its help line in `--help`, completes them and suggests the nearest on a typo, as
//! a derived `ValueEnum` would, while the library itself knows nothing of clap.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use gridmap::choice::Choice;
use std::marker::PhantomData;

/// Parses a flag's value as a variant of `T`.
#[derive(Clone, Copy)]
pub struct ChoiceParser<T>(PhantomData<T>);

/// The value parser for `T`: `#[arg(long, value_parser = choice::<Hull>())]`.
pub fn choice<T: Choice>() -> ChoiceParser<T> {
    ChoiceParser(PhantomData)
}

impl<T: Choice> ChoiceParser<T> {
    fn possible() -> impl Iterator<Item = PossibleValue> {
        T::ALL.iter().map(|v| PossibleValue::new(v.name()).help(v.help()))
    }
}

impl<T: Choice + Clone> TypedValueParser for ChoiceParser<T> {
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<T, clap::Error> {
        let name = PossibleValuesParser::new(Self::possible()).parse_ref(cmd, arg, value)?;
        // The names parsed are T's own, so the look-up cannot miss.
        T::from_name(&name).ok_or_else(|| clap::Error::new(clap::error::ErrorKind::InvalidValue).with_cmd(cmd))
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(Self::possible()))
    }
}
