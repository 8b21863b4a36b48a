//! Every shader in shaders/ parses, validates and translates to SPIR-V with naga (so a broken
//! shader fails `cargo test`, not a user's run, even where no GPU adapter is), in the f64
//! build and in the f32 build the host makes for adapters without SHADER_F64; and each kernel
//! keeps its CPU mirror's constants.

use gridmap::cpu::interior2d::CROSS_REL_TOL;
use gridmap::gpu::interior2d::{CROSS_REL_TOL_F32, SOURCE, source, source_for};
use naga::valid::{Capabilities, ValidationFlags, Validator};
use std::path::PathBuf;

fn validate(name: &str, wgsl: &str, caps: Capabilities) -> Result<(), String> {
    let module = naga::front::wgsl::parse_str(wgsl).map_err(|e| format!("{name}: {}", e.emit_to_string(wgsl)))?;
    let info = Validator::new(ValidationFlags::all(), caps)
        .validate(&module)
        .map_err(|e| format!("{name}: {}", e.emit_to_string(wgsl)))?;
    // And the SPIR-V that wgpu hands to Vulkan drivers can be written: naga's writer can
    // reject (or panic on) a module its validator accepts.
    naga::back::spv::write_vec(&module, &info, &naga::back::spv::Options::default(), None)
        .map(|_| ())
        .map_err(|e| format!("{name}: SPIR-V: {e}"))
}

#[test]
fn every_shader_validates() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        validate(&name, &text, Capabilities::all()).unwrap();
        seen += 1;
    }
    assert!(seen >= 1, "no shader found in {}", dir.display());
}

#[test]
fn interior2d_builds_in_both_precisions() {
    validate("interior2d f64", &source(true), Capabilities::FLOAT64).unwrap();
    let f32_build = source(false);
    assert!(f32_build.contains("alias real = f32;"));
    assert!(!f32_build.contains("f64"), "the f32 build still names f64");
    validate("interior2d f32", &f32_build, Capabilities::empty()).unwrap();
    // Negative control: the f64 build needs the FLOAT64 capability.
    assert!(validate("interior2d f64 without FLOAT64", &source(true), Capabilities::empty()).is_err());
    // The software adapters' build: valid, with the workgroup reduction (and its barriers)
    // switched off; the hardware build keeps it.
    for f64 in [true, false] {
        let caps = if f64 {
            Capabilities::FLOAT64
        } else {
            Capabilities::empty()
        };
        let soft = source_for(f64, true);
        assert!(soft.contains("const REDUCE_IN_WORKGROUP: bool = false;"));
        validate("interior2d software", &soft, caps).unwrap();
        assert_eq!(source_for(f64, false), source(f64));
        assert!(source(f64).contains("const REDUCE_IN_WORKGROUP: bool = true;"));
    }
    // And a broken shader does fail.
    assert!(validate("broken", &SOURCE.replace("fn side(", "fn side(("), Capabilities::all()).is_err());
}

/// The value of `const CROSS_REL_TOL` in a WGSL source.
fn tolerance_in(wgsl: &str) -> f64 {
    let line = wgsl
        .lines()
        .find(|l| l.starts_with("const CROSS_REL_TOL: real ="))
        .expect("tolerance constant");
    line.trim_end_matches(';')
        .rsplit('=')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap()
}

#[test]
fn interior2d_keeps_the_cpu_constants() {
    assert_eq!(tolerance_in(SOURCE), CROSS_REL_TOL);
    assert_eq!(tolerance_in(&source(false)) as f32, CROSS_REL_TOL_F32);
    // The uniform block matches the Rust struct: 8 u32 fields, 32 bytes.
    assert_eq!(std::mem::size_of::<gridmap::cpu::interior2d::Interior2dParams>(), 32);
    let block = &SOURCE[SOURCE.find("struct Interior2dParams {").unwrap()..];
    let block = &block[..block.find('}').unwrap()];
    let fields: Vec<&str> = block.lines().skip(1).map(str::trim).filter(|l| !l.is_empty()).collect();
    assert_eq!(
        fields,
        [
            "points: u32,",
            "n_modes: u32,",
            "row_offset: u32,",
            "rows: u32,",
            "folded: u32,",
            "write_classes: u32,",
            "_pad0: u32,",
            "_pad1: u32,"
        ]
    );
}

#[test]
fn interior_nd_kernels_build_in_both_precisions_and_keep_the_cpu_constants() {
    use gridmap::gpu::interior_nd::{F32_TOLERANCES, SOURCE, WG_LANES, WG_MAX_DIMS, WG_SOURCE, source, wg_source};
    type Build = fn(bool) -> String;
    let kernels: [(&str, &str, Build); 2] = [
        ("interior_nd", SOURCE, source),
        ("interior_nd_wg", WG_SOURCE, wg_source),
    ];
    for (name, nd, build) in kernels {
        interior_nd_kernel_keeps_the_cpu_constants(name, nd, build, &F32_TOLERANCES);
    }
    // The workgroup layout's sizes as the host assumes them.
    let constant = |name: &str| -> u64 {
        let prefix = format!("const {name}: u32 = ");
        let line = WG_SOURCE.lines().find(|l| l.starts_with(&prefix)).unwrap();
        line[prefix.len()..]
            .trim_end_matches(';')
            .trim_end_matches('u')
            .parse()
            .unwrap()
    };
    assert_eq!(constant("WG"), WG_LANES);
    assert_eq!(constant("GROUP") * constant("GROUP"), WG_LANES);
    assert_eq!(constant("MAX_ROWS"), WG_MAX_DIMS as u64 + 2);
    assert!(WG_SOURCE.contains("@compute @workgroup_size(64)"));
    // The state block is as many words as the host allocates per sample (12).
    let block = &WG_SOURCE[WG_SOURCE.find("struct State {").unwrap()..];
    let block = &block[..block.find('}').unwrap()];
    assert_eq!(block.matches(": u32,").count(), 12);
}

fn interior_nd_kernel_keeps_the_cpu_constants(
    name: &str,
    nd: &str,
    build: fn(bool) -> String,
    f32_tolerances: &[(&str, f32)],
) {
    use gridmap::cpu::interior_nd as cpu;
    validate(&format!("{name} f64"), &build(true), Capabilities::FLOAT64).unwrap();
    let f32_build = build(false);
    assert!(!f32_build.contains("f64"), "{name}: the f32 build still names f64");
    validate(&format!("{name} f32"), &f32_build, Capabilities::empty()).unwrap();
    assert!(
        validate(
            &format!("{name} f64 without FLOAT64"),
            &build(true),
            Capabilities::empty()
        )
        .is_err()
    );
    let constant = |wgsl: &str, c: &str| -> f64 {
        let prefix = format!("const {c}: ");
        let line = wgsl
            .lines()
            .find(|l| l.starts_with(&prefix))
            .unwrap_or_else(|| panic!("{name}: no {c}"));
        let v = line.trim_end_matches(';').rsplit('=').next().unwrap().trim();
        v.trim_end_matches('u').parse().unwrap()
    };
    for (c, value) in [
        ("RANK_REL_TOL", cpu::RANK_REL_TOL),
        ("MARGIN_TOL", cpu::MARGIN_TOL),
        ("PIVOT_TOL", cpu::PIVOT_TOL),
        ("COST_TOL", cpu::COST_TOL),
        ("FEASIBILITY_TOL", cpu::FEASIBILITY_TOL),
        ("DEGENERATE_STEP", cpu::DEGENERATE_STEP),
        ("DEGENERATE_STREAK", cpu::DEGENERATE_STREAK as f64),
        ("PIVOT_CAP_FACTOR", cpu::PIVOT_CAP_FACTOR as f64),
        ("INFEASIBLE_MARGIN", cpu::INFEASIBLE_MARGIN),
        ("INPUT_GRID", cpu::INPUT_GRID as f64),
    ] {
        assert_eq!(constant(nd, c), value, "{name}: {c}");
    }
    for &(c, value) in f32_tolerances {
        assert_eq!(constant(&f32_build, c) as f32, value, "{name}: f32 {c}");
    }
    // The uniform block matches the Rust struct field for field.
    assert_eq!(std::mem::size_of::<cpu::InteriorNdParams>(), 48);
    let block = &nd[nd.find("struct InteriorNdParams {").unwrap()..];
    let block = &block[..block.find('}').unwrap()];
    let fields: Vec<&str> = block.lines().skip(1).map(str::trim).filter(|l| !l.is_empty()).collect();
    assert_eq!(
        fields,
        [
            "dims: u32,",
            "stride: u32,",
            "samples: u32,",
            "input: u32,",
            "search: u32,",
            "n_lo: u32,",
            "n_hi: u32,",
            "closed: u32,",
            "scratch_stride: u32,",
            "_pad0: u32,",
            "_pad1: u32,",
            "_pad2: u32,"
        ],
        "{name}"
    );
    // Bindings 0..6 in the CPU mirror's order.
    for (i, var) in ["params", "vectors", "indices", "scratch", "basis", "codes", "margins"]
        .iter()
        .enumerate()
    {
        let decl = nd
            .lines()
            .find(|l| l.starts_with(&format!("@group(0) @binding({i})")))
            .unwrap_or_else(|| panic!("{name}: no binding {i}"));
        assert!(decl.contains(&format!(" {var}: ")), "{name}: binding {i} is {decl}");
    }
}
