//! Code of the CPU path compiled for the widest vector unit the CPU has, chosen at run time
//! (AVX-512F, AVX2, else the portable build), for the simplex's row updates. The row update is
//! a loop of separate multiplies and subtractions, which Rust does not fuse into FMAs, so
//! every width gives the portable loop's bits; a test checks it.

/// Runs `body` compiled for the widest vector unit the CPU has: the closure is inlined into a
/// function built with AVX-512F or AVX2 enabled, chosen at run time, or runs as it is.
#[inline(always)]
pub fn widest<R>(body: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            return unsafe { with_avx512(body) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { with_avx2(body) };
        }
    }
    body()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn with_avx512<R>(body: impl FnOnce() -> R) -> R {
    body()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn with_avx2<R>(body: impl FnOnce() -> R) -> R {
    body()
}

/// `dst[k] -= f * src[k]` for every k (inlined into its caller, and so into `widest`'s).
#[inline(always)]
pub fn row_update(dst: &mut [f64], f: f64, src: &[f64]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d -= f * *s;
    }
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
        row_update(&mut want, f, &src);
        let mut got = start.clone();
        widest(|| row_update(&mut got, f, &src));
        assert_eq!(got, want);
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut got = start.clone();
                // SAFETY: the CPU has AVX2 (checked just above).
                unsafe { with_avx2(|| row_update(&mut got, f, &src)) };
                assert_eq!(got, want);
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                let mut got = start.clone();
                // SAFETY: the CPU has AVX-512F (checked just above).
                unsafe { with_avx512(|| row_update(&mut got, f, &src)) };
                assert_eq!(got, want);
            }
        }
        // The comparison sees a difference: fused multiply-adds do not give these bits.
        let fused: Vec<f64> = start.iter().zip(&src).map(|(d, s)| (-f).mul_add(*s, *d)).collect();
        assert_ne!(fused, want);
    }
}
