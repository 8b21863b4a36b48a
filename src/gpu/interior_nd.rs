//! Host side of `shaders/interior_nd.wgsl` (mirror: `src/cpu/interior_nd.rs`): one invocation
//! per sample, each with its own scratch (tableau) in a storage buffer. Batches are sized
//! from the adapter's limits and capped in bytes, since software adapters abort on
//! out-of-memory rather than fail.

use super::GpuContext;
use crate::cpu::interior_nd::{INFEASIBLE_MARGIN, INPUT_GRID, InteriorNdParams};
use wgpu::util::DeviceExt;

/// The WGSL source, as shipped.
pub const SOURCE: &str = include_str!("../../shaders/interior_nd.wgsl");

/// Tolerances of the f32 build, in the order of the constants they replace (f32 rounding is
/// about 6e-8 relative, and a simplex accumulates it over its pivots).
pub const F32_TOLERANCES: [(&str, f32); 5] = [
    ("RANK_REL_TOL", 1e-4),
    ("MARGIN_TOL", 1e-4),
    ("PIVOT_TOL", 1e-5),
    ("COST_TOL", 1e-6),
    ("FEASIBILITY_TOL", 1e-4),
];

/// `@workgroup_size` of the kernel.
const WORKGROUP: u32 = 64;

/// The largest scratch buffer one batch allocates.
const SCRATCH_BYTES: u64 = 256 << 20;

/// The shader for the device's precision.
pub fn source(f64: bool) -> String {
    if f64 {
        return SOURCE.to_string();
    }
    let mut s = SOURCE.replace("alias real = f64;", "alias real = f32;");
    for (name, value) in F32_TOLERANCES {
        let prefix = format!("const {name}: real = ");
        if let Some(at) = s.find(&prefix) {
            let end = at + s[at..].find(';').expect("constant ends");
            s.replace_range(at..end, &format!("{prefix}{value:e}"));
        }
    }
    s
}

/// The margin tolerance the kernel runs with on this device.
pub fn margin_tol(f64: bool) -> f64 {
    if f64 {
        crate::cpu::interior_nd::MARGIN_TOL
    } else {
        F32_TOLERANCES[1].1 as f64
    }
}

/// Loop iterations one test may need on a software adapter. Mesa's llvmpipe (lavapipe) ends a
/// shader's loops after `LP_MAX_TGSI_LOOP_ITERATIONS` = 65,535 iterations, a budget shared by
/// every loop of a shader function (gallivm's guard against endless loops), so a large
/// test would end early with a wrong verdict; measured on lavapipe (Mesa 22.3): bit-identical
/// to the CPU body up to p = 16 (N = 34), p = 8 (N = 60), p = 4 (N = 100), and wrong from
/// p = 18 (N = 38) on. The estimate below (elimination plus ~2p pivots of the tableau) stays
/// under this budget exactly for the sizes that passed.
pub const SOFTWARE_LOOP_BUDGET: u64 = 40_000;

/// Estimated loop iterations of one classification of `n` vectors in R^dims.
pub fn loop_iterations(dims: u64, n: u64) -> u64 {
    n * dims * dims.min(n) + 2 * dims * (dims + 2) * (n + dims + 1)
}

/// Whether the kernel can run a test of this size on this adapter (`Err` says why not).
pub fn fits(ctx: &GpuContext, dims: u32, n: u32) -> Result<(), String> {
    let need = loop_iterations(dims as u64, n as u64);
    if ctx.software && need > SOFTWARE_LOOP_BUDGET {
        return Err(format!(
            "{} stops shader loops after 65,535 iterations, and a test of {n} vectors in R^{dims} needs about {need}; \
             the n-dimensional GPU kernel runs such sizes on hardware adapters only (use --backend cpu)",
            ctx.adapter.name
        ));
    }
    Ok(())
}

/// The compiled kernel on one device.
pub struct InteriorNdKernel {
    pipeline: wgpu::ComputePipeline,
}

fn storage(dev: &wgpu::Device, label: &str, size: u64, extra: wgpu::BufferUsages) -> wgpu::Buffer {
    dev.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage: wgpu::BufferUsages::STORAGE | extra,
        mapped_at_creation: false,
    })
}

impl InteriorNdKernel {
    pub fn new(ctx: &GpuContext) -> Result<InteriorNdKernel, String> {
        // Checked (bounds checks on): the indices depend on sizes the host passes in.
        let pipeline = ctx.compute_pipeline("interior_nd", |device| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("interior_nd"),
                source: wgpu::ShaderSource::Wgsl(source(ctx.f64).into()),
            })
        })?;
        Ok(InteriorNdKernel { pipeline })
    }

    /// Samples per dispatch on this device for these sizes (at least 1).
    pub fn batch_samples(ctx: &GpuContext, params: &InteriorNdParams) -> u64 {
        let real = if ctx.f64 { 8 } else { 4 };
        let limits = &ctx.limits;
        let binding = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
        let scratch = params.scratch_stride as u64 * real;
        let input = if params.input == INPUT_GRID {
            params.dims as u64 * 4
        } else {
            params.stride as u64 * params.dims as u64 * real
        };
        let per_binding = [scratch, input, params.dims as u64 * 4, 8, real];
        let mut batch = SCRATCH_BYTES.min(binding) / scratch.max(1);
        for b in per_binding {
            batch = batch.min(binding / b.max(1));
        }
        batch = batch.min(limits.max_compute_workgroups_per_dimension as u64 * WORKGROUP as u64);
        batch.max(1)
    }

    /// Runs `params.samples` samples (bindings as in the CPU mirror), in batches.
    pub fn run(
        &self,
        ctx: &GpuContext,
        params: &InteriorNdParams,
        vectors: &[f64],
        indices: &[u32],
        codes: &mut [u32],
        margins: &mut [f64],
    ) -> Result<(), String> {
        fits(ctx, params.dims, params.n_hi)?;
        let dev = &ctx.device;
        let real = if ctx.f64 { 8u64 } else { 4 };
        let to_bytes = |v: &[f64]| -> Vec<u8> {
            if ctx.f64 {
                bytemuck::cast_slice(v).to_vec()
            } else {
                let w: Vec<f32> = v.iter().map(|&x| x as f32).collect();
                bytemuck::cast_slice(&w).to_vec()
            }
        };
        let total = params.samples as u64;
        let batch = Self::batch_samples(ctx, params).min(total.max(1));
        let dims = params.dims as u64;
        let grid = params.input == INPUT_GRID;
        let per_sample_input = params.stride as u64 * dims;
        let binding = ctx
            .limits
            .max_storage_buffer_binding_size
            .min(ctx.limits.max_buffer_size);
        // The axis table goes up once; per-sample vectors batch by batch.
        let vectors_buf = if grid {
            let bytes = to_bytes(vectors);
            if bytes.len() as u64 > binding {
                return Err(format!(
                    "the axis table ({} bytes) exceeds the adapter's storage binding limit ({binding} bytes)",
                    bytes.len()
                ));
            }
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("interior_nd axis"),
                contents: &bytes,
                usage: wgpu::BufferUsages::STORAGE,
            })
        } else {
            storage(
                dev,
                "interior_nd vectors",
                batch * per_sample_input * real,
                wgpu::BufferUsages::COPY_DST,
            )
        };
        let params_buf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("interior_nd params"),
            size: std::mem::size_of::<InteriorNdParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let indices_buf = storage(
            dev,
            "interior_nd indices",
            if grid { batch * dims * 4 } else { 4 },
            wgpu::BufferUsages::COPY_DST,
        );
        let scratch_buf = storage(
            dev,
            "interior_nd scratch",
            batch * params.scratch_stride as u64 * real,
            wgpu::BufferUsages::empty(),
        );
        let basis_buf = storage(dev, "interior_nd basis", batch * dims * 4, wgpu::BufferUsages::empty());
        let codes_bytes = batch * 8;
        let margins_bytes = batch * real;
        let codes_buf = storage(dev, "interior_nd codes", codes_bytes, wgpu::BufferUsages::COPY_SRC);
        let margins_buf = storage(dev, "interior_nd margins", margins_bytes, wgpu::BufferUsages::COPY_SRC);
        let staging = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("interior_nd readback"),
            size: codes_bytes + margins_bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let entries: Vec<wgpu::BindGroupEntry> = [
            &params_buf,
            &vectors_buf,
            &indices_buf,
            &scratch_buf,
            &basis_buf,
            &codes_buf,
            &margins_buf,
        ]
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("interior_nd"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let mut start = 0u64;
        while start < total {
            let n = batch.min(total - start);
            let p = InteriorNdParams {
                samples: n as u32,
                ..*params
            };
            ctx.queue.write_buffer(&params_buf, 0, bytemuck::bytes_of(&p));
            if grid {
                let s = (start * dims) as usize..((start + n) * dims) as usize;
                ctx.queue
                    .write_buffer(&indices_buf, 0, bytemuck::cast_slice(&indices[s]));
            } else {
                let s = (start * per_sample_input) as usize..((start + n) * per_sample_input) as usize;
                ctx.queue.write_buffer(&vectors_buf, 0, &to_bytes(&vectors[s]));
            }
            let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("interior_nd"),
            });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("interior_nd"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(n.div_ceil(WORKGROUP as u64) as u32, 1, 1);
            }
            enc.copy_buffer_to_buffer(&codes_buf, 0, &staging, 0, n * 8);
            enc.copy_buffer_to_buffer(&margins_buf, 0, &staging, codes_bytes, n * real);
            ctx.queue.submit([enc.finish()]);
            let slice = staging.slice(..);
            {
                let view = ctx.read_back(&slice)?;
                let (s, e) = (start as usize, (start + n) as usize);
                codes[2 * s..2 * e].copy_from_slice(bytemuck::cast_slice(&view[..(n * 8) as usize]));
                let m = &view[codes_bytes as usize..(codes_bytes + n * real) as usize];
                let read = |x: f64| if x <= INFEASIBLE_MARGIN { f64::NEG_INFINITY } else { x };
                if ctx.f64 {
                    for (o, &x) in margins[s..e].iter_mut().zip(bytemuck::cast_slice::<u8, f64>(m)) {
                        *o = read(x);
                    }
                } else {
                    for (o, &x) in margins[s..e].iter_mut().zip(bytemuck::cast_slice::<u8, f32>(m)) {
                        *o = read(x as f64);
                    }
                }
            }
            staging.unmap();
            start += n;
        }
        Ok(())
    }
}
