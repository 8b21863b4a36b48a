//! Every shader in shaders/ parses, validates and translates to SPIR-V with naga (so a broken
//! shader fails `cargo test`, not a user's run, even where no GPU adapter is), as the host
//! builds it: the n-D kernels behind their common part, in the f64 build and in the f32 build
//! the host makes for adapters without SHADER_F64, with the override constants the host sets.
//! Each kernel keeps its CPU mirror's constants, read from naga's parsed module.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

use gridmap::kernels::gpu::Shader;
use gridmap::kernels::gpu::interior_nd::NdLayout;
use naga::valid::{Capabilities, ValidationFlags, Validator};
use naga::{Expression, Literal, Module, Scalar, TypeInner};
use std::path::PathBuf;

/// `shader` parsed, validated, its overrides set to the host's values and written as SPIR-V;
/// the module before and after the overrides.
fn validate(shader: &Shader, caps: Capabilities) -> Result<(Module, Module), String> {
    let (name, wgsl) = (shader.name, shader.text.as_str());
    let module = naga::front::wgsl::parse_str(wgsl).map_err(|e| format!("{name}: {}", e.emit_to_string(wgsl)))?;
    let info = Validator::new(ValidationFlags::all(), caps)
        .validate(&module)
        .map_err(|e| format!("{name}: {}", e.emit_to_string(wgsl)))?;
    let mut constants = naga::back::PipelineConstants::default();
    for &(c, v) in &shader.constants {
        constants.insert(c.to_string(), v);
    }
    let entry = (!module.entry_points.is_empty()).then_some((naga::ShaderStage::Compute, "main"));
    let (set, set_info) = naga::back::pipeline_constants::process_overrides(&module, &info, entry, &constants)
        .map_err(|e| format!("{name}: overrides: {e}"))?;
    // And the SPIR-V that wgpu hands to Vulkan drivers can be written: naga's writer can
    // reject (or panic on) a module its validator accepts.
    naga::back::spv::write_vec(&set, &set_info, &naga::back::spv::Options::default(), None)
        .map_err(|e| format!("{name}: SPIR-V: {e}"))?;
    Ok((module.clone(), set.into_owned()))
}

fn caps(f64: bool) -> Capabilities {
    if f64 {
        Capabilities::FLOAT64
    } else {
        Capabilities::empty()
    }
}

/// The value of a literal expression of the module's global expressions.
fn literal(module: &Module, init: naga::Handle<Expression>) -> f64 {
    match module.global_expressions[init] {
        Expression::Literal(Literal::F64(v)) => v,
        Expression::Literal(Literal::F32(v)) => v as f64,
        Expression::Literal(Literal::U32(v)) => v as f64,
        Expression::Literal(Literal::I32(v)) => v as f64,
        Expression::Literal(Literal::Bool(v)) => v as u8 as f64,
        ref e => panic!("not a literal: {e:?}"),
    }
}

/// The value of `const NAME` in a module, or the default of `override NAME`.
fn constant(module: &Module, name: &str) -> f64 {
    let named = |n: &Option<String>| n.as_deref() == Some(name);
    if let Some((_, c)) = module.constants.iter().find(|(_, c)| named(&c.name)) {
        return literal(module, c.init);
    }
    let (_, o) = module
        .overrides
        .iter()
        .find(|(_, o)| named(&o.name))
        .unwrap_or_else(|| panic!("no constant {name}"));
    literal(
        module,
        o.init.unwrap_or_else(|| panic!("override {name} has no default")),
    )
}

/// Whether `name` is an `override` (not a `const`) of the module.
fn is_override(module: &Module, name: &str) -> bool {
    module.overrides.iter().any(|(_, o)| o.name.as_deref() == Some(name))
}

/// Whether any type of the module is built on f64.
fn names_f64(module: &Module) -> bool {
    module.types.iter().any(|(_, t)| match t.inner {
        TypeInner::Scalar(s) | TypeInner::Vector { scalar: s, .. } | TypeInner::Matrix { scalar: s, .. } => {
            s == Scalar::F64
        }
        _ => false,
    })
}

/// Field names of struct `name`, all of them u32.
fn u32_fields(module: &Module, name: &str) -> Vec<String> {
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name}"));
    let TypeInner::Struct { ref members, .. } = ty.inner else {
        panic!("{name} is no struct")
    };
    members
        .iter()
        .map(|m| {
            assert_eq!(module.types[m.ty].inner, TypeInner::Scalar(Scalar::U32), "{name}");
            m.name.clone().unwrap_or_default()
        })
        .collect()
}

/// The variable at `@group(0) @binding(i)`.
fn binding(module: &Module, i: u32) -> Option<String> {
    module
        .global_variables
        .iter()
        .find(|(_, v)| v.binding.as_ref().is_some_and(|b| b.group == 0 && b.binding == i))
        .and_then(|(_, v)| v.name.clone())
}

/// The host's build of each file in shaders/ (the f64 build for hardware adapters).
fn built(file: &str) -> Shader {
    use gridmap::kernels::gpu::{interior_nd, interior2d};
    match file {
        "interior2d.wgsl" => interior2d::shader(true, true).unwrap(),
        "interior_nd.wgsl" => interior_nd::shader(NdLayout::Invocation, true).unwrap(),
        "interior_nd_wg.wgsl" => interior_nd::shader(NdLayout::Workgroup, true).unwrap(),
        // Built into both n-D kernels; on its own a module without an entry point.
        "interior_nd_common.wgsl" => Shader::new("interior_nd_common", &[interior_nd::COMMON_SOURCE]),
        other => panic!("shaders/{other}: no host build known to this test; add it"),
    }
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
        let file = path.file_name().unwrap().to_string_lossy().to_string();
        let shader = built(&file);
        assert!(
            shader.text.contains(&text),
            "{file}: the host's build does not contain the file"
        );
        validate(&shader, Capabilities::all()).unwrap();
        seen += 1;
    }
    assert!(seen >= 4, "only {seen} shaders found in {}", dir.display());
}

#[test]
fn interior2d_builds_in_both_precisions() {
    use gridmap::kernels::gpu::interior2d::{SOURCE, shader};
    for f64 in [true, false] {
        let (plain, set) = validate(&shader(f64, true).unwrap(), caps(f64)).unwrap();
        assert_eq!(names_f64(&plain), f64, "f64 = {f64}");
        // The software adapters' build: valid, with the workgroup reduction (and its barriers)
        // switched off; the hardware build keeps it.
        let (_, soft) = validate(&shader(f64, false).unwrap(), caps(f64)).unwrap();
        assert_eq!(constant(&set, "REDUCE_IN_WORKGROUP"), 1.0);
        assert_eq!(constant(&soft, "REDUCE_IN_WORKGROUP"), 0.0);
        assert_eq!(constant(&plain, "REDUCE_IN_WORKGROUP"), 1.0, "the WGSL default");
    }
    // Negative control: the f64 build needs the FLOAT64 capability.
    assert!(validate(&shader(true, true).unwrap(), Capabilities::empty()).is_err());
    // And a broken shader does fail.
    let broken = Shader::new("broken", &[&SOURCE.replace("fn side(", "fn side((")]);
    assert!(validate(&broken, Capabilities::all()).is_err());
}

#[test]
fn interior2d_keeps_the_cpu_constants() {
    use gridmap::kernels::cpu::interior2d::{CROSS_REL_TOL, Interior2dParams};
    use gridmap::kernels::gpu::interior2d::{CROSS_REL_TOL_F32, shader};
    let (plain, set64) = validate(&shader(true, true).unwrap(), Capabilities::all()).unwrap();
    let (_, set32) = validate(&shader(false, true).unwrap(), Capabilities::empty()).unwrap();
    assert!(is_override(&plain, "CROSS_REL_TOL"));
    assert_eq!(constant(&plain, "CROSS_REL_TOL"), CROSS_REL_TOL);
    assert_eq!(constant(&set64, "CROSS_REL_TOL"), CROSS_REL_TOL);
    assert_eq!(constant(&set32, "CROSS_REL_TOL") as f32, CROSS_REL_TOL_F32);
    // The uniform block matches the Rust struct: 8 u32 fields, 32 bytes.
    assert_eq!(std::mem::size_of::<Interior2dParams>(), 32);
    assert_eq!(
        u32_fields(&plain, "Interior2dParams"),
        [
            "points",
            "n_modes",
            "row_offset",
            "rows",
            "folded",
            "write_classes",
            "_pad0",
            "_pad1"
        ]
    );
    for (i, var) in ["params", "axis", "classes", "counts"].iter().enumerate() {
        assert_eq!(binding(&plain, i as u32).as_deref(), Some(*var), "binding {i}");
    }
    assert_eq!(plain.entry_points[0].workgroup_size, [256, 1, 1]);
}

#[test]
fn interior_nd_kernels_build_in_both_precisions_and_keep_the_cpu_constants() {
    use gridmap::kernels::gpu::interior_nd::{WG_LANES, WG_MAX_DIMS, WG_STATE_WORDS};
    for layout in [NdLayout::Invocation, NdLayout::Workgroup] {
        interior_nd_kernel_keeps_the_cpu_constants(layout);
    }
    // The workgroup layout's sizes as the host assumes them.
    let (wg, _) = validate(
        &gridmap::kernels::gpu::interior_nd::shader(NdLayout::Workgroup, true).unwrap(),
        Capabilities::FLOAT64,
    )
    .unwrap();
    assert_eq!(constant(&wg, "WG") as u64, WG_LANES);
    assert_eq!((constant(&wg, "GROUP") * constant(&wg, "GROUP")) as u64, WG_LANES);
    assert_eq!(constant(&wg, "MAX_ROWS") as u32, WG_MAX_DIMS + 2);
    assert_eq!(wg.entry_points[0].workgroup_size, [64, 1, 1]);
    // The state block is as many words as the host allocates per sample (12).
    assert_eq!(u32_fields(&wg, "State").len() as u64, WG_STATE_WORDS);
    for (i, var) in [(7, "state"), (8, "finished"), (9, "rounds")] {
        assert_eq!(binding(&wg, i).as_deref(), Some(var), "binding {i}");
    }
}

fn interior_nd_kernel_keeps_the_cpu_constants(layout: NdLayout) {
    use gridmap::kernels::cpu::interior_nd as cpu;
    use gridmap::kernels::gpu::interior_nd::{F32_TOLERANCES, shader};
    let name = layout.name();
    let (nd, set64) = validate(&shader(layout, true).unwrap(), Capabilities::FLOAT64).unwrap();
    let (nd32, set32) = validate(&shader(layout, false).unwrap(), Capabilities::empty()).unwrap();
    assert!(names_f64(&nd), "{name}: the f64 build has no f64");
    assert!(!names_f64(&nd32), "{name}: the f32 build still names f64");
    assert!(validate(&shader(layout, true).unwrap(), Capabilities::empty()).is_err());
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
        ("INTERIOR", gridmap::kernels::class::Class::Interior as u8 as f64),
        ("BOUNDARY", gridmap::kernels::class::Class::Boundary as u8 as f64),
        ("OUTSIDE", gridmap::kernels::class::Class::Outside as u8 as f64),
        ("DEGENERATE", gridmap::kernels::class::Class::Degenerate as u8 as f64),
    ] {
        assert_eq!(constant(&nd, c), value, "{name}: {c}");
        assert_eq!(constant(&set64, c), value, "{name}: {c} as set for f64");
    }
    for (c, value) in F32_TOLERANCES {
        assert!(is_override(&nd, c), "{name}: {c} is no override");
        assert_eq!(constant(&set32, c) as f32, value, "{name}: f32 {c}");
    }
    // The uniform block matches the Rust struct field for field.
    assert_eq!(std::mem::size_of::<cpu::InteriorNdParams>(), 48);
    assert_eq!(
        u32_fields(&nd, "InteriorNdParams"),
        [
            "dims",
            "stride",
            "samples",
            "input",
            "search",
            "n_lo",
            "n_hi",
            "closed",
            "scratch_stride",
            "_pad0",
            "_pad1",
            "_pad2"
        ],
        "{name}"
    );
    // Bindings 0..6 in the CPU mirror's order.
    for (i, var) in ["params", "vectors", "indices", "scratch", "basis", "codes", "margins"]
        .iter()
        .enumerate()
    {
        assert_eq!(binding(&nd, i as u32).as_deref(), Some(*var), "{name}: binding {i}");
    }
}

#[test]
fn the_host_refuses_a_source_that_has_drifted() {
    // The one text substitution left (the f32 build's `real`) fails loudly without its marker.
    let drifted = Shader::new("interior2d", &["alias real=f64;\n"]);
    let err = drifted.for_precision(false).unwrap_err().to_string();
    assert!(err.contains("alias real = f64;"), "{err}");
    // Negative control for the constant checks: a module whose tolerance differs is seen.
    let src = gridmap::kernels::gpu::interior2d::SOURCE.replace("= 1e-12;", "= 1e-11;");
    let (plain, _) = validate(&Shader::new("x", &[&src]), Capabilities::all()).unwrap();
    assert_ne!(
        constant(&plain, "CROSS_REL_TOL"),
        gridmap::kernels::cpu::interior2d::CROSS_REL_TOL
    );
}
