//! The buffers every kernel runs with, kept on the `GpuContext` from one run to the next by
//! label and grown when a run needs more: a sweep calls the n-dimensional kernel once per host
//! batch (per (p, N) with `--direct`), a map once per run, and each fresh buffer costs an
//! allocation and wgpu's zeroing before first use. Kernels never rely on a buffer's contents
//! from an earlier run: they write what they read back, and upload what they read.

use std::collections::HashMap;

/// Buffers by label (each label is one kernel's one binding, e.g. "interior2d axis").
#[derive(Default)]
pub struct BufferPool(HashMap<&'static str, wgpu::Buffer>);

impl BufferPool {
    /// A buffer of at least `size` bytes for `label`, with `usage`. `limit` caps the growth
    /// (the device's largest storage binding).
    pub fn get(
        &mut self,
        device: &wgpu::Device,
        limit: u64,
        label: &'static str,
        size: u64,
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        let size = size.max(16);
        if let Some(b) = self.0.get(label).filter(|b| b.size() >= size && b.usage() == usage) {
            return b.clone();
        }
        // The next power of two within the adapter's limits, so that a sweep over growing N
        // reallocates a few times rather than once per call.
        let grown = grown_size(size, limit);
        let b = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: grown,
            usage,
            mapped_at_creation: false,
        });
        self.0.insert(label, b.clone());
        b
    }

    /// Forgets every buffer (after a failed run, which may leave one mapped or in use).
    pub fn clear(&mut self) {
        self.0.clear();
    }
}

/// The size a request of `size` bytes allocates: the next power of two, at most `limit`, at
/// least `size`.
pub fn grown_size(size: u64, limit: u64) -> u64 {
    size.checked_next_power_of_two().unwrap_or(size).min(limit).max(size)
}

#[cfg(test)]
mod tests {
    use super::grown_size;

    #[test]
    fn requests_grow_to_powers_of_two_within_the_limit() {
        assert_eq!(grown_size(16, 1 << 20), 16);
        assert_eq!(grown_size(17, 1 << 20), 32);
        assert_eq!(grown_size(3 << 18, 1 << 20), 1 << 20);
        // Past the limit the request itself (the kernel's own checks refuse it first).
        assert_eq!(grown_size((1 << 20) + 1, 1 << 20), (1 << 20) + 1);
        assert_eq!(grown_size(u64::MAX, 1 << 20), u64::MAX);
    }
}
