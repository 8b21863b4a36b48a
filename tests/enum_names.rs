//! Every enum a user types or reads has its name in three places: `name()` (the text output),
//! clap's `ValueEnum` (what `--flag VALUE` accepts) and serde (the JSON). This holds them
//! equal for every variant, so the three cannot drift apart.

use clap::ValueEnum;
use gridmap::backend::BackendChoice;
use gridmap::class::{Class, Hull};
use gridmap::gpu::interior_nd::NdLayout;
use gridmap::sampling::Positions;

fn serde_name(v: &impl serde::Serialize) -> String {
    serde_json::to_value(v).unwrap().as_str().unwrap().to_string()
}

fn check<T: ValueEnum + serde::Serialize>(name: fn(&T) -> &'static str) -> usize {
    for v in T::value_variants() {
        let clap_name = v.to_possible_value().unwrap().get_name().to_string();
        assert_eq!(name(v), clap_name, "name() and clap differ");
        assert_eq!(name(v), serde_name(v), "name() and serde differ");
    }
    T::value_variants().len()
}

#[test]
fn text_flags_and_json_name_every_variant_alike() {
    assert_eq!(check::<Hull>(|h| h.name()), 2);
    assert_eq!(check::<Positions>(|p| p.name()), 2);
    assert_eq!(check::<NdLayout>(|l| l.name()), 3);
    assert_eq!(check::<BackendChoice>(|b| b.name()), 3);
    // Class has no flag: its text and its JSON agree.
    for c in Class::ALL {
        assert_eq!(c.name(), serde_name(&c));
    }
}

#[test]
fn a_renamed_variant_is_seen() {
    // Negative control: a name() that drifted from the other two fails the check.
    let drifted = std::panic::catch_unwind(|| check::<Hull>(|h| if *h == Hull::Closed { "closd" } else { h.name() }));
    assert!(drifted.is_err());
}
