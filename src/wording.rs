//! The library's words for the options a caller sets, as its messages say them. A message
//! that tells the caller what to change names the option with one of these, never with a
//! front end's spelling; each front end maps them to its own once, at its edge (the command
//! line to its flags, `cli::error::flagged`; the Python package to its keyword arguments).

/// Running on the CPU path instead of a GPU adapter.
pub const CPU_BACKEND: &str = "the CPU backend";
/// Asking for a GPU adapter (and failing when none opens).
pub const GPU_BACKEND: &str = "the GPU backend";
/// The text that picks an adapter by backend or name.
pub const ADAPTER_FILTER: &str = "the adapter filter";
/// The units given with a field file, `key=unit` pairs (`x=um,value=um/s,step=0.2s`).
pub const FIELD_UNITS: &str = "the field's units";
/// The channel height H, as the caller sets it.
pub const CHANNEL_HEIGHT: &str = "the channel-height setting";
/// What a field gives outside its measured range.
pub const FIELD_OUTSIDE: &str = "the field's outside rule";
/// Switching edges in the controllability graph.
pub const SWITCHING: &str = "switching edges";
/// The shortened run of `reproduce`.
pub const QUICK: &str = "the quick run";
/// A part written by a sharded sweep.
pub const SWEEP_PART: &str = "a sweep shard's part";

/// Every word with its name, for a front end's mapping and its test.
pub const ALL: [(&str, &str); 9] = [
    ("cpu_backend", CPU_BACKEND),
    ("gpu_backend", GPU_BACKEND),
    ("adapter_filter", ADAPTER_FILTER),
    ("field_units", FIELD_UNITS),
    ("field_outside", FIELD_OUTSIDE),
    ("channel_height", CHANNEL_HEIGHT),
    ("switching", SWITCHING),
    ("quick", QUICK),
    ("sweep_part", SWEEP_PART),
];
