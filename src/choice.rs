//! Enums a user picks by name: a hull definition, a backend, a sampling of positions, a
//! policy. Each has one name per variant, the same in the text output, in the JSON (serde)
//! and wherever a caller parses it (a flag, a Python string); [`choice!`](crate::choice!) defines the enum
//! together with that table so the three cannot drift apart. The library parses with
//! [`std::str::FromStr`]; a front end (the command line, the Python package) lists
//! [`Choice::ALL`] with [`Choice::help`] for its own help.

use std::fmt;

/// An enum chosen by name.
pub trait Choice: Copy + Eq + fmt::Debug + Send + Sync + 'static {
    /// Every variant, in the order help texts list them.
    const ALL: &'static [Self];
    /// What the enum chooses, in a few words ("hull definition"), for error messages.
    const WHAT: &'static str;
    /// The variant's name, as typed and as written in JSON.
    fn name(self) -> &'static str;
    /// One line on what the variant means.
    fn help(self) -> &'static str;

    /// The variant named `text` (exact, case-sensitive), or `None`.
    fn from_name(text: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.name() == text)
    }

    /// Every name, comma-separated, for a message.
    fn names() -> String {
        Self::ALL.iter().map(|v| v.name()).collect::<Vec<_>>().join(", ")
    }
}

/// A name that no variant has.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("'{given}' is not a {what}: expected one of {expected}")]
pub struct UnknownChoice {
    /// What was given.
    pub given: String,
    /// What the enum chooses.
    pub what: &'static str,
    /// The names it takes.
    pub expected: String,
}

/// Parses `text` as a variant of `T`, with an error that lists the names.
pub fn parse<T: Choice>(text: &str) -> Result<T, UnknownChoice> {
    T::from_name(text).ok_or_else(|| UnknownChoice {
        given: text.to_string(),
        what: T::WHAT,
        expected: T::names(),
    })
}

/// Defines a fieldless enum with its names and one-line help per variant, and implements
/// [`Choice`], `FromStr` and `Display` (the name) for it:
///
/// ```ignore
/// choice! {
///     /// Which points count as locally controllable.
///     #[derive(Serialize)]
///     #[serde(rename_all = "lowercase")]
///     pub enum Hull ("hull definition") {
///         Strict = "strict": "0 in the interior of co F(x) (eq. (13))",
///         Closed = "closed": "0 in the closed hull",
///     }
/// }
/// ```
///
/// The help line is also the variant's doc comment.
#[macro_export]
macro_rules! choice {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident ($what:literal) {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal : $help:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        $vis enum $name {
            $( #[doc = $help] $(#[$vmeta])* $variant, )+
        }

        impl $crate::choice::Choice for $name {
            const ALL: &'static [Self] = &[$($name::$variant),+];
            const WHAT: &'static str = $what;
            fn name(self) -> &'static str {
                match self { $($name::$variant => $text),+ }
            }
            fn help(self) -> &'static str {
                match self { $($name::$variant => $help),+ }
            }
        }

        impl $name {
            /// The variant's name, as typed and as written in JSON.
            pub fn name(self) -> &'static str {
                <Self as $crate::choice::Choice>::name(self)
            }
        }

        impl ::std::str::FromStr for $name {
            type Err = $crate::choice::UnknownChoice;
            fn from_str(text: &str) -> Result<Self, Self::Err> {
                $crate::choice::parse(text)
            }
        }

        impl ::std::fmt::Display for $name {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}
