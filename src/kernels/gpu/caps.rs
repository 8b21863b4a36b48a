//! What the host needs to know about a device, as plain numbers: the limits that size the
//! dispatches and allocations, the precision and whether the adapter is a software one. The
//! sizing and layout rules (`interior2d::chunk_rows`, `interior_nd::batch_samples`,
//! `interior_nd::layout_for`) are functions of this struct alone, so tests construct one for
//! any adapter without opening it.

use super::GpuError;

/// The buffers one kernel binds in its compute stage: the least a device must allow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bindings {
    /// The kernel's name.
    pub kernel: &'static str,
    /// Storage buffers.
    pub storage: u32,
    /// Uniform buffers.
    pub uniform: u32,
}

/// `shaders/interior2d.wgsl`: params (uniform); axis, classes, counts (storage).
pub const INTERIOR2D_BINDINGS: Bindings = Bindings {
    kernel: "interior2d",
    storage: 3,
    uniform: 1,
};
/// `shaders/interior_nd.wgsl`: params (uniform); bindings 1..6 (storage).
pub const INTERIOR_ND_BINDINGS: Bindings = Bindings {
    kernel: "interior_nd",
    storage: 6,
    uniform: 1,
};
/// `shaders/interior_nd_wg.wgsl`: params and rounds (uniform); bindings 1..8 (storage). Eight
/// storage buffers is also WebGPU's default limit, which it meets exactly.
pub const INTERIOR_ND_WG_BINDINGS: Bindings = Bindings {
    kernel: "interior_nd_wg",
    storage: 8,
    uniform: 2,
};

/// The limits and properties of one device that the kernels' hosts depend on.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceCaps {
    /// The adapter's name, for messages.
    pub name: String,
    /// The largest storage binding, bytes.
    pub max_storage_buffer_binding_size: u64,
    /// The largest buffer, bytes.
    pub max_buffer_size: u64,
    /// Workgroups per dispatch dimension.
    pub max_compute_workgroups_per_dimension: u32,
    /// Invocations per workgroup.
    pub max_compute_invocations_per_workgroup: u32,
    /// Storage and uniform buffers one compute shader may bind (`DeviceCaps::fit`).
    pub max_storage_buffers_per_shader_stage: u32,
    /// Uniform buffers, likewise.
    pub max_uniform_buffers_per_shader_stage: u32,
    /// The kernels run in f64 (SHADER_F64), else in f32.
    pub f64: bool,
    /// A software adapter (llvmpipe/lavapipe): loop budget, no barriers in `interior2d`.
    pub software: bool,
}

impl DeviceCaps {
    /// The caps of a device opened with `limits`.
    pub fn new(name: &str, limits: &wgpu::Limits, f64: bool, software: bool) -> DeviceCaps {
        DeviceCaps {
            name: name.to_string(),
            max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
            max_buffer_size: limits.max_buffer_size,
            max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
            max_compute_invocations_per_workgroup: limits.max_compute_invocations_per_workgroup,
            max_storage_buffers_per_shader_stage: limits.max_storage_buffers_per_shader_stage,
            max_uniform_buffers_per_shader_stage: limits.max_uniform_buffers_per_shader_stage,
            f64,
            software,
        }
    }

    /// The largest buffer a kernel can bind as storage on this device, in bytes.
    pub fn max_binding(&self) -> u64 {
        self.max_storage_buffer_binding_size.min(self.max_buffer_size)
    }

    /// Whether a kernel binding `need` fits this device, or the refusal naming the limit.
    pub fn fit(&self, need: &Bindings) -> Result<(), GpuError> {
        let short = |what, count, limit| GpuError::TooFewBindings {
            kernel: need.kernel,
            adapter: self.name.clone(),
            what,
            need: count,
            limit,
        };
        if self.max_storage_buffers_per_shader_stage < need.storage {
            return Err(short(
                "storage",
                need.storage,
                self.max_storage_buffers_per_shader_stage,
            ));
        }
        if self.max_uniform_buffers_per_shader_stage < need.uniform {
            return Err(short(
                "uniform",
                need.uniform,
                self.max_uniform_buffers_per_shader_stage,
            ));
        }
        Ok(())
    }

    /// Bytes of one `real` of the kernels.
    pub fn real_bytes(&self) -> u64 {
        if self.f64 { 8 } else { 4 }
    }
}

/// Caps of two published adapters, for the sizing tests.
#[cfg(test)]
pub(crate) mod published {
    use super::DeviceCaps;

    /// Mesa's lavapipe (Debian 12's Mesa 22.3.6, `vulkaninfo`): maxStorageBufferRange
    /// 128 MiB, maxMemoryAllocationSize 2 GiB (wgpu-hal caps the buffer size at 2^31 - 1 on
    /// Linux), 65,535 workgroups per dimension, 1,024 invocations per workgroup, shaderFloat64.
    pub fn lavapipe() -> DeviceCaps {
        DeviceCaps {
            name: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
            max_storage_buffer_binding_size: 128 << 20,
            max_buffer_size: (1 << 31) - 1,
            max_compute_workgroups_per_dimension: 65_535,
            max_compute_invocations_per_workgroup: 1024,
            max_storage_buffers_per_shader_stage: 32,
            max_uniform_buffers_per_shader_stage: 15,
            f64: true,
            software: true,
        }
    }

    /// An NVIDIA H100's published Vulkan limits (maxStorageBufferRange 2^32 - 1,
    /// maxComputeWorkGroupCount 2^31 - 1 x 65,535 x 65,535, maxComputeWorkGroupInvocations
    /// 1,024, maintenance4 maxBufferSize 2^40, shaderFloat64) as wgpu-hal 30 turns them into
    /// wgpu limits: the binding range clamped to 2^31 - 1, the workgroup count to the least
    /// of the three dimensions.
    pub fn h100() -> DeviceCaps {
        DeviceCaps {
            name: "NVIDIA H100 PCIe".into(),
            max_storage_buffer_binding_size: (1 << 31) - 1,
            max_buffer_size: 1 << 40,
            max_compute_workgroups_per_dimension: 65_535,
            max_compute_invocations_per_workgroup: 1024,
            max_storage_buffers_per_shader_stage: 32,
            max_uniform_buffers_per_shader_stage: 12,
            f64: true,
            software: false,
        }
    }

    /// WebGPU's default limits (8 storage, 12 uniform buffers per stage) on the H100's others.
    pub fn webgpu_default() -> DeviceCaps {
        DeviceCaps {
            name: "WebGPU defaults".into(),
            max_storage_buffers_per_shader_stage: 8,
            max_uniform_buffers_per_shader_stage: 12,
            ..h100()
        }
    }

    /// The same adapter without SHADER_F64 (the kernels' f32 build).
    pub fn without_f64(caps: DeviceCaps) -> DeviceCaps {
        DeviceCaps { f64: false, ..caps }
    }
}

#[cfg(test)]
mod tests {
    use super::published::{h100, lavapipe, webgpu_default};
    use super::*;

    #[test]
    fn every_kernel_fits_the_published_adapters_and_webgpu_defaults() {
        let kernels = [INTERIOR2D_BINDINGS, INTERIOR_ND_BINDINGS, INTERIOR_ND_WG_BINDINGS];
        for caps in [lavapipe(), h100(), webgpu_default()] {
            for k in kernels {
                assert_eq!(caps.fit(&k), Ok(()), "{} on {}", k.kernel, caps.name);
            }
        }
    }

    #[test]
    fn fewer_bindings_than_a_kernel_needs_are_refused_by_name() {
        let seven = DeviceCaps {
            max_storage_buffers_per_shader_stage: 7,
            ..h100()
        };
        assert!(seven.fit(&INTERIOR_ND_BINDINGS).is_ok());
        let err = seven.fit(&INTERIOR_ND_WG_BINDINGS).unwrap_err().to_string();
        assert!(
            err.contains("interior_nd_wg") && err.contains("8 storage") && err.contains("7"),
            "{err}"
        );
        let one = DeviceCaps {
            max_uniform_buffers_per_shader_stage: 1,
            ..h100()
        };
        let err = one.fit(&INTERIOR_ND_WG_BINDINGS).unwrap_err().to_string();
        assert!(err.contains("2 uniform"), "{err}");
    }
}
