//! The errors of the GPU path, one variant per way a run can fail. Their messages are the
//! one-line texts the command line prints (after "error: "), so that callers that still speak
//! `String` convert with `to_string()` and lose nothing.

use super::interior_nd::{WG_LANES, WG_MAX_DIMS};

/// Why a GPU operation failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found on Vulkan, Metal, DX12 or GL (install a driver, e.g. mesa-vulkan-drivers for lavapipe or libegl-mesa0 for llvmpipe on GL)"
    )]
    NoAdapter,
    #[error(
        "no adapter is named by '{filter}' (a backend: vulkan, metal, dx12, gl; BACKEND:NAME; or part of a name); found: {found}"
    )]
    NoMatchingAdapter { filter: String, found: String },
    #[error("only a software adapter was found ({0}); the CPU path is faster")]
    SoftwareOnly(String),
    #[error("opening {adapter} failed: {message}")]
    OpenDevice { adapter: String, message: String },
    /// The host's text substitution did not find what it replaces: the WGSL has drifted.
    #[error("{shader}: the host expects `{marker}` in the WGSL source and it is not there")]
    MissingMarker { shader: &'static str, marker: &'static str },
    #[error("the {kernel} kernel does not build on {adapter}: {message}")]
    KernelBuild {
        kernel: &'static str,
        adapter: String,
        message: String,
    },
    /// The adapter binds fewer buffers per shader stage than the kernel has (`caps::Bindings`).
    #[error(
        "the {kernel} kernel binds {need} {what} buffers, and {adapter} allows {limit} per shader stage (use {cpu})",
        cpu = crate::wording::CPU_BACKEND
    )]
    TooFewBindings {
        kernel: &'static str,
        adapter: String,
        what: &'static str,
        need: u32,
        limit: u32,
    },
    #[error("waiting for the GPU failed: {0}")]
    Wait(String),
    /// An uncaptured validation error or a device loss, reported by the device's callbacks.
    #[error("the GPU reported: {0}")]
    Reported(String),
    #[error("the GPU readback was dropped")]
    ReadbackDropped,
    #[error("reading back from the GPU failed: {0}")]
    ReadBack(String),
    #[error("the axis table ({bytes} bytes) exceeds the adapter's storage binding limit ({limit} bytes)")]
    AxisTableTooLarge { bytes: u64, limit: u64 },
    #[error("a {points}-point axis needs {groups} workgroups per row, more than the adapter's {limit}")]
    RowTooWide { points: usize, groups: u64, limit: u32 },
    /// The bindings of an `interior_nd` run do not hold what its params make the kernel index.
    #[error("interior_nd: {0}")]
    Bindings(String),
    /// No layout of the n-dimensional kernel can run this size here.
    #[error("{} (use {})", join(.0), crate::wording::CPU_BACKEND)]
    NoLayout(Vec<LayoutRefusal>),
    #[error(
        "the workgroup kernel left {left} of {samples} samples unfinished after {dispatches} dispatches of {steps} steps"
    )]
    Unfinished {
        left: u64,
        samples: u64,
        dispatches: u64,
        steps: u64,
    },
}

/// Why one layout of the n-dimensional kernel cannot run a size on an adapter.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LayoutRefusal {
    /// A software adapter's loop budget (`SOFTWARE_LOOP_BUDGET`) against the estimate `need`.
    #[error(
        "{adapter} stops shader loops after 65,535 iterations, and {what} for {n} vectors in R^{dims} needs about {need}"
    )]
    LoopBudget {
        adapter: String,
        what: &'static str,
        dims: u32,
        n: u32,
        need: u64,
    },
    #[error("the workgroup layout takes at most {WG_MAX_DIMS} particles, not {0}")]
    TooManyParticles(u32),
    #[error("{adapter} runs at most {limit} invocations per workgroup; the workgroup layout needs {WG_LANES}")]
    TooFewInvocations { adapter: String, limit: u32 },
}

fn join(refusals: &[LayoutRefusal]) -> String {
    refusals.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ")
}
