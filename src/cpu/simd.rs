//! Row updates of the CPU path's simplex, compiled for the widest vector unit the CPU has
//! (chosen at run time: AVX-512, AVX2, else the portable build). Each is the same loop of
//! separate multiplies and subtractions (Rust does not fuse them into FMAs), so every
//! choice gives the same bits as the portable loop; a test checks it.

/// `dst[k] -= f * src[k]` for every k.
pub fn row_update(dst: &mut [f64], f: f64, src: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            return unsafe { row_update_avx512(dst, f, src) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { row_update_avx2(dst, f, src) };
        }
    }
    row_update_portable(dst, f, src);
}

/// The portable loop.
#[inline(always)]
pub fn row_update_portable(dst: &mut [f64], f: f64, src: &[f64]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d -= f * *s;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn row_update_avx2(dst: &mut [f64], f: f64, src: &[f64]) {
    row_update_portable(dst, f, src);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn row_update_avx512(dst: &mut [f64], f: f64, src: &[f64]) {
    row_update_portable(dst, f, src);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_width_gives_the_portable_bits() {
        let src: Vec<f64> = (0..1003).map(|k| ((k * 7919) % 1000) as f64 / 997.0 - 0.4).collect();
        let start: Vec<f64> = (0..1003).map(|k| ((k * 104729) % 1000) as f64 / 991.0 - 0.6).collect();
        let f = 0.123456789012345;
        let mut want = start.clone();
        row_update_portable(&mut want, f, &src);
        let mut got = start.clone();
        row_update(&mut got, f, &src);
        assert_eq!(got, want);
        // The comparison sees a difference: a fused multiply-add does not give these bits.
        let fused: Vec<f64> = start.iter().zip(&src).map(|(d, s)| (-f).mul_add(*s, *d)).collect();
        assert_ne!(fused, want);
        #[cfg(target_arch = "x86_64")]
        for (has, run) in [
            (
                std::arch::is_x86_feature_detected!("avx2"),
                row_update_avx2 as unsafe fn(&mut [f64], f64, &[f64]),
            ),
            (std::arch::is_x86_feature_detected!("avx512f"), row_update_avx512),
        ] {
            if has {
                let mut got = start.clone();
                // SAFETY: the CPU has the feature (checked in the same row).
                unsafe { run(&mut got, f, &src) };
                assert_eq!(got, want);
            }
        }
    }
}
