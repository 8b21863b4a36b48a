//! Every enum a user types or reads has its name in three places: `name()` (the text output and
//! the flag's value, through `Choice`), `FromStr` (what a flag or a Python string is parsed
//! with) and serde (the JSON). This holds them equal for every variant, so the three cannot
//! drift apart.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

use gridmap::choice::Choice;
use gridmap::field::export::Layout;
use gridmap::field::{FieldQuantity, Outside};
use gridmap::kernels::backend::BackendChoice;
use gridmap::kernels::class::{Class, Hull};
use gridmap::kernels::gpu::interior_nd::NdLayout;
use gridmap::physics::sampling::Positions;
use gridmap::steer::policy::Policy;
use gridmap::steer::simulate::Mixing;
use gridmap::steer::trials::Targets;
use std::str::FromStr;

fn serde_name(v: &impl serde::Serialize) -> String {
    serde_json::to_value(v).unwrap().as_str().unwrap().to_string()
}

fn check<T>(name: fn(&T) -> &'static str) -> usize
where
    T: Choice + serde::Serialize + FromStr,
    <T as FromStr>::Err: std::fmt::Debug,
{
    let mut seen = std::collections::HashSet::new();
    for v in T::ALL {
        assert_eq!(name(v), serde_name(v), "name() and serde differ");
        assert_eq!(
            T::from_str(name(v)).unwrap(),
            *v,
            "FromStr does not give back {}",
            name(v)
        );
        assert!(seen.insert(name(v)), "{} named twice", name(v));
        assert!(!v.help().is_empty(), "{} has no help line", name(v));
    }
    assert!(T::from_str("no-such-name").is_err());
    T::ALL.len()
}

#[test]
fn text_flags_and_json_name_every_variant_alike() {
    assert_eq!(check::<Hull>(|h| h.name()), 2);
    assert_eq!(check::<Positions>(|p| p.name()), 2);
    assert_eq!(check::<NdLayout>(|l| l.name()), 3);
    assert_eq!(check::<BackendChoice>(|b| b.name()), 3);
    assert_eq!(check::<Policy>(|p| p.name()), 2);
    assert_eq!(check::<Mixing>(|m| m.name()), 2);
    assert_eq!(check::<Targets>(|t| t.name()), 2);
    assert_eq!(check::<FieldQuantity>(|q| q.name()), 4);
    assert_eq!(check::<Outside>(|o| o.name()), 2);
    assert_eq!(check::<Layout>(|l| l.name()), 2);
    // Class has no flag: its text and its JSON agree.
    for c in Class::ALL {
        assert_eq!(c.name(), serde_name(&c));
    }
}

#[test]
fn an_unknown_name_is_refused_with_the_names() {
    let e = Hull::from_str("strikt").unwrap_err().to_string();
    assert_eq!(e, "'strikt' is not a hull definition: expected one of strict, closed");
}

#[test]
fn a_renamed_variant_is_seen() {
    // Negative control: a name() that drifted from the other two fails the check.
    let drifted = std::panic::catch_unwind(|| check::<Hull>(|h| if *h == Hull::Closed { "closd" } else { h.name() }));
    assert!(drifted.is_err());
}
