//! The errors of the GPU path, one variant per way a run can fail. Their messages are the
//! one-line texts the command line prints (after "error: "), so that callers that still speak
//! `String` convert with `to_string()` and lose nothing.

use super::interior_nd::{WG_LANES, WG_MAX_DIMS};

/// Why a GPU operation failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GpuError {
    /// No adapter on any backend.
    #[error(
        "no GPU adapter found on Vulkan, Metal, DX12 or GL (install a driver, e.g. mesa-vulkan-drivers for lavapipe or libegl-mesa0 for llvmpipe on GL)"
    )]
    NoAdapter,
    /// No adapter matches the filter asked for.
    #[error(
        "no adapter is named by '{filter}' (a backend: vulkan, metal, dx12, gl; BACKEND:NAME; or part of a name); found: {found}"
    )]
    NoMatchingAdapter {
        /// The filter.
        filter: String,
        /// The adapters found.
        found: String,
    },
    /// Only a software adapter (named) was found and none was asked for.
    #[error("only a software adapter was found ({0}); the CPU path is faster")]
    SoftwareOnly(String),
    /// The adapter does not open a device.
    #[error("opening {adapter} failed: {message}")]
    OpenDevice {
        /// The adapter.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// The host's text substitution did not find what it replaces: the WGSL has drifted.
    #[error("{shader}: the host expects `{marker}` in the WGSL source and it is not there")]
    MissingMarker {
        /// The shader.
        shader: &'static str,
        /// The text it lacks.
        marker: &'static str,
    },
    /// A kernel's shader or pipeline does not build on the adapter.
    #[error("the {kernel} kernel does not build on {adapter}: {message}")]
    KernelBuild {
        /// The kernel.
        kernel: &'static str,
        /// The adapter.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// The adapter binds fewer buffers per shader stage than the kernel has (`caps::Bindings`).
    #[error(
        "the {kernel} kernel binds {need} {what} buffers, and {adapter} allows {limit} per shader stage (use {cpu})",
        cpu = crate::wording::CPU_BACKEND
    )]
    TooFewBindings {
        /// The kernel.
        kernel: &'static str,
        /// The adapter.
        adapter: String,
        /// `storage` or `uniform`.
        what: &'static str,
        /// Buffers the kernel binds.
        need: u32,
        /// Buffers the adapter allows.
        limit: u32,
    },
    /// Polling the device failed (wgpu's message).
    #[error("waiting for the GPU failed: {0}")]
    Wait(String),
    /// An uncaptured validation error or a device loss, reported by the device's callbacks.
    #[error("the GPU reported: {0}")]
    Reported(String),
    /// A readback's buffer was dropped before it was mapped.
    #[error("the GPU readback was dropped")]
    ReadbackDropped,
    /// Mapping a readback failed (wgpu's message).
    #[error("reading back from the GPU failed: {0}")]
    ReadBack(String),
    /// The axis table does not fit one storage binding.
    #[error("the axis table ({bytes} bytes) exceeds the adapter's storage binding limit ({limit} bytes)")]
    AxisTableTooLarge {
        /// Its size.
        bytes: u64,
        /// The binding limit.
        limit: u64,
    },
    /// An axis of the 2-D grid needs more workgroups per row than the adapter dispatches.
    #[error("a {points}-point axis needs {groups} workgroups per row, more than the adapter's {limit}")]
    RowTooWide {
        /// Points per axis.
        points: usize,
        /// Workgroups needed.
        groups: u64,
        /// The adapter's limit per dimension.
        limit: u32,
    },
    /// The bindings of an `interior_nd` run do not hold what its params make the kernel index.
    #[error("interior_nd: {0}")]
    Bindings(String),
    /// No layout of the n-dimensional kernel can run this size here.
    #[error("{} (use {})", join(.0), crate::wording::CPU_BACKEND)]
    NoLayout(Vec<LayoutRefusal>),
    /// The workgroup kernel did not finish every sample in its dispatches.
    #[error(
        "the workgroup kernel left {left} of {samples} samples unfinished after {dispatches} dispatches of {steps} steps"
    )]
    Unfinished {
        /// Samples left.
        left: u64,
        /// Samples in the run.
        samples: u64,
        /// Dispatches made.
        dispatches: u64,
        /// Steps per dispatch.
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
        /// The adapter.
        adapter: String,
        /// What the kernel does (the work estimated).
        what: &'static str,
        /// The dimension p.
        dims: u32,
        /// Vectors per set, N.
        n: u32,
        /// Loop iterations needed, about.
        need: u64,
    },
    /// The particle count, above `WG_MAX_DIMS`.
    #[error("the workgroup layout takes at most {WG_MAX_DIMS} particles, not {0}")]
    TooManyParticles(u32),
    /// The adapter runs fewer invocations per workgroup than the workgroup layout's lanes.
    #[error("{adapter} runs at most {limit} invocations per workgroup; the workgroup layout needs {WG_LANES}")]
    TooFewInvocations {
        /// The adapter.
        adapter: String,
        /// Its invocations per workgroup.
        limit: u32,
    },
}

fn join(refusals: &[LayoutRefusal]) -> String {
    refusals.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ")
}
