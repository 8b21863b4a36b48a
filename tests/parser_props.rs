//! Property tests of every parser in the library (issue 13, item 9): random text, text near
//! the valid syntax, and corrupted sweep parts give an `Err` or a value, never a panic.
//! (A panic fails the property; proptest then shrinks it to the smallest input.)

use gridmap::analysis::region::Region;
use gridmap::analysis::sweep::{SweepPart, merge_parts};
use gridmap::physics::equilibria::parse_fraction;
use gridmap::physics::model::ModeSet;
use gridmap::physics::units::{Decimal, Length, parse_number, parse_with_units};
use proptest::prelude::*;

/// Text made of the pieces the parsers look for, so that random input gets past the first
/// character often: digits, signs, exponents, units, operators, coordinates, separators.
fn near_syntax() -> impl Strategy<Value = String> {
    let piece = prop_oneof![
        "[0-9]{1,25}",
        Just("9223372036854775807".to_string()),
        Just("-9223372036854775808".to_string()),
        Just("170141183460469231731687303715884105727".to_string()),
        Just("2147483648".to_string()),
        "[-+.eE/,:() ]",
        "(um|µm|μm|mm|cm|nm|m|mPa s|Pa s|x1|x2|x3|x0|x99|<=|>=|==|<|>|=|\\*|inf|nan)",
        "e-?[0-9]{1,11}",
        Just("e-2147483648".to_string()),
        any::<char>().prop_map(|c| c.to_string()),
    ];
    prop::collection::vec(piece, 0..12).prop_map(|v| v.concat())
}

fn any_text() -> impl Strategy<Value = String> {
    prop_oneof![any::<String>(), near_syntax()]
}

/// Well-formed region constraints with numbers at the edges of 64-bit fractions, so that
/// the arithmetic of parsing (sums, products, quotients of coefficients) is exercised.
fn linear_constraints() -> impl Strategy<Value = String> {
    let number = prop_oneof![
        Just("9223372036854775807"),
        Just("4611686018427387904"),
        Just("3037000500"),
        Just("0.000000000000000001"),
        Just("1/3"),
        Just("2"),
        Just("0"),
    ];
    let factor = (
        number,
        prop_oneof![Just(""), Just("x1"), Just("x2")],
        prop_oneof![Just("*"), Just("/"), Just("")],
    )
        .prop_map(|(n, x, op)| format!("{n}{x}{op}"));
    let term = prop::collection::vec(factor, 1..4).prop_map(|f| f.concat().trim_end_matches(['*', '/']).to_string());
    let expr = prop::collection::vec((term, prop_oneof![Just(" + "), Just(" - ")]), 1..4).prop_map(|t| {
        t.into_iter()
            .map(|(t, op)| format!("{t}{op}"))
            .collect::<String>()
            .trim_end_matches([' ', '+', '-'])
            .to_string()
    });
    (
        expr.clone(),
        prop_oneof![Just("<"), Just("<="), Just("="), Just(">")],
        expr,
    )
        .prop_map(|(a, op, b)| format!("{a} {op} {b}"))
}

const VISCOSITY: &[(&str, f64)] = &[("Pas", 1.0), ("mPas", 1e-3)];

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn lengths_and_numbers_never_panic(text in any_text()) {
        if let Ok(l) = Length::parse(&text) {
            // What a parsed length is used for must not panic either.
            let _ = l.to_string();
            let _ = l.ratio(&Length::from_um(800));
            let _ = l.times(7);
        }
        let _ = Decimal::parse(&text).map(|d| d.value());
        let _ = parse_number(&text);
        let _ = parse_with_units(&text, "Pa s", VISCOSITY);
    }

    #[test]
    fn mode_sets_never_panic(text in prop_oneof![any_text(), "[0-9, -]{0,30}"]) {
        if let Ok(set) = ModeSet::parse_list(&text) {
            prop_assert!(!set.is_empty());
            let _ = set.describe();
        }
    }

    #[test]
    fn fractions_never_panic(text in any_text()) {
        let _ = parse_fraction(&text);
    }

    #[test]
    fn regions_never_panic(text in prop_oneof![any_text(), linear_constraints()], particles in 0usize..5) {
        if let Ok(region) = Region::parse(&text, particles) {
            // Evaluating it at a few exact points must not panic (checked arithmetic).
            use gridmap::physics::equilibria::frac;
            for x in [frac(1, 2), frac(1, 3), frac(2047, 2048), frac(i64::MAX, i64::MAX - 1)] {
                let _ = region.contains(&vec![x; particles]);
            }
        }
    }
}

/// A part as `sweep --shard 1/2` writes it, for corrupting.
const PART: &str = r#"{"gridmap_sweep_part":1,"sweep":{"particles":[2,3],"modes":[3,4],"samples":40,"seed":4,"positions":"grid","hull":"strict","spacing":"5um","height":"800um"},"shard":[1,2],"counts":[[2,3,20,1],[2,4,20,2],[3,3,20,0],[3,4,20,0]]}"#;

/// Integers where the checks have edges: 0, 1, the type's top, and a few in between.
fn edge_u64() -> impl Strategy<Value = u64> {
    prop_oneof![
        Just(0u64),
        Just(1),
        Just(2),
        Just(u64::MAX),
        Just(u32::MAX as u64),
        0u64..50,
        any::<u64>()
    ]
}

fn edge_u32() -> impl Strategy<Value = u32> {
    prop_oneof![Just(0u32), Just(1), Just(u32::MAX), 0u32..8, any::<u32>()]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Corrupted bytes of a valid part, read and merged.
    #[test]
    fn corrupted_part_files_never_panic(
        cuts in prop::collection::vec((0usize..PART.len(), any::<char>()), 0..6),
        truncate in prop::option::of(0usize..PART.len()),
    ) {
        let mut text: Vec<char> = PART.chars().collect();
        for (at, c) in cuts {
            if at < text.len() {
                text[at] = c;
            }
        }
        let mut text: String = text.into_iter().collect();
        if let Some(n) = truncate {
            text = text.chars().take(n).collect();
        }
        if let Ok(part) = SweepPart::from_json(&text) {
            let _ = part.validate("p.json");
            let _ = merge_parts(&[("p.json".into(), part.clone())]);
            let _ = merge_parts(&[("a.json".into(), part.clone()), ("b.json".into(), part)]);
        }
    }

    /// Parts with every number free: well-formed JSON, nonsense values.
    #[test]
    fn parts_with_any_numbers_never_panic(
        particles in (edge_u32(), edge_u32()),
        modes in (edge_u32(), edge_u32()),
        samples in edge_u64(),
        shard in (edge_u64(), edge_u64()),
        rows in prop::collection::vec((edge_u32(), edge_u32(), edge_u64(), edge_u64()), 0..8),
        format in prop_oneof![Just(1u32), any::<u32>()],
    ) {
        let mut v: serde_json::Value = serde_json::from_str(PART).unwrap();
        v["gridmap_sweep_part"] = format.into();
        v["sweep"]["particles"] = serde_json::json!([particles.0, particles.1]);
        v["sweep"]["modes"] = serde_json::json!([modes.0, modes.1]);
        v["sweep"]["samples"] = samples.into();
        v["shard"] = serde_json::json!([shard.0, shard.1]);
        v["counts"] = serde_json::json!(rows);
        let part = SweepPart::from_json(&v.to_string()).unwrap();
        let mut second = part.clone();
        second.shard.0 = second.shard.0.wrapping_add(1);
        let _ = merge_parts(&[("a.json".into(), part.clone()), ("b.json".into(), second)]);
        if let Ok((key, counts)) = merge_parts(&[("a.json".into(), part)]) {
            // Whatever merges is consistent: what the statistics then take for granted.
            for c in &counts {
                prop_assert!(c.controllable <= c.samples);
                prop_assert_eq!(c.samples, key.samples);
            }
        }
    }
}

#[test]
fn the_part_used_for_corrupting_is_valid() {
    // Negative control of the two properties above: unchanged, it reads and merges.
    let part = SweepPart::from_json(PART).unwrap();
    let mut second = part.clone();
    second.shard.0 = 2;
    let (_, counts) = merge_parts(&[("a.json".into(), part), ("b.json".into(), second)]).unwrap();
    assert_eq!(counts[0].samples, 40);
    assert_eq!(counts[0].controllable, 2);
}

#[test]
fn inputs_that_panicked_before_are_errors() {
    // `i32::MIN.abs()` in the exponent check.
    assert!(Decimal::parse("1e-2147483648").is_none());
    assert!(Length::parse("1e-2147483648um").is_err());
    // `Ratio` division negating i64::MIN.
    assert!(parse_fraction("1/-9223372036854775808").is_err());
    // `Ratio` addition and multiplication past 64 bits.
    assert!(Region::parse("9223372036854775807x1 + 9223372036854775807x1 < 0", 2).is_err());
    assert!(Region::parse("x1 < 1/-9223372036854775808", 2).is_err());
    // A part with more controllable samples than samples (f64::clamp with min > max).
    let mut part = SweepPart::from_json(PART).unwrap();
    part.counts[0].3 = 21;
    let err = merge_parts(&[("p.json".into(), part)]).unwrap_err().to_string();
    assert!(
        err.contains("p.json: row (p = 2, N = 3) counts 21 controllable of only 20 samples"),
        "{err}"
    );
}
