//! The CPU path's Gauss-Jordan pivot compiled for the widest vector unit the CPU has, chosen at
//! run time (AVX-512F, AVX2, else the portable build). Its row update is a loop of separate
//! multiplies and subtractions, which Rust does not fuse into FMAs, so every width gives the
//! portable build's bits; a test checks it.

/// The pivot of `kernels::cpu::interior_nd` (the mirror's, same operations in the same order) on
/// (`r`, `c`) over the first `rows_total` rows of `width` of `tab`. Only the test below uses
/// it (the LP paths pivot with [`pivot_narrow`]): it checks that every width gives the
/// portable bits.
#[cfg(test)]
pub fn pivot(tab: &mut [f64], pivot_row: &mut [f64], rows_total: usize, width: usize, r: usize, c: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            return unsafe { pivot_avx512(tab, pivot_row, rows_total, width, r, c) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { pivot_avx2(tab, pivot_row, rows_total, width, r, c) };
        }
    }
    pivot_portable(tab, pivot_row, rows_total, width, r, c);
}

#[cfg(all(test, target_arch = "x86_64"))]
#[target_feature(enable = "avx512f")]
unsafe fn pivot_avx512(tab: &mut [f64], pivot_row: &mut [f64], rows_total: usize, width: usize, r: usize, c: usize) {
    pivot_portable(tab, pivot_row, rows_total, width, r, c);
}

#[cfg(all(test, target_arch = "x86_64"))]
#[target_feature(enable = "avx2")]
unsafe fn pivot_avx2(tab: &mut [f64], pivot_row: &mut [f64], rows_total: usize, width: usize, r: usize, c: usize) {
    pivot_portable(tab, pivot_row, rows_total, width, r, c);
}

/// The portable build (inlined into the wide ones, which compile it for their unit); the
/// reference [`pivot_narrow_portable`] is tested against.
#[cfg(test)]
#[inline(always)]
pub fn pivot_portable(tab: &mut [f64], pivot_row: &mut [f64], rows_total: usize, width: usize, r: usize, c: usize) {
    let inv = 1.0 / tab[r * width + c];
    let pivot_row = &mut pivot_row[..width];
    for (p, t) in pivot_row.iter_mut().zip(&mut tab[r * width..(r + 1) * width]) {
        *p = *t * inv;
        *t = *p;
    }
    tab[r * width + c] = 1.0;
    for (i, row) in tab[..rows_total * width].chunks_exact_mut(width).enumerate() {
        let f = row[c];
        if i != r && f != 0.0 {
            for (d, s) in row.iter_mut().zip(&*pivot_row) {
                *d -= f * *s;
            }
            row[c] = 0.0;
        }
    }
}

/// `x . y` in four independent sums (vectorisable, and no chain of dependent adds).
#[inline(always)]
pub fn dot4(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        for k in 0..4 {
            acc[k] += a[k] * b[k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (a, b) in xr.iter().zip(yr) {
        s += a * b;
    }
    s
}

/// Defines `$name` as `$body` (an `#[inline(always)]` function of the same signature), or as
/// the block given, compiled for AVX2 and FMA where the CPU has them, chosen at run time. Rust fuses no multiply-add on
/// its own, so the bits are the portable build's.
macro_rules! wide {
    ($(#[$doc:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty $block:block) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) -> $ret {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn body($($arg: $ty),*) -> $ret $block
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn avx2($($arg: $ty),*) -> $ret {
                    body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: the CPU has AVX2 and FMA (checked just above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
    ($(#[$doc:meta])* $vis:vis fn $name:ident => $body:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn avx2($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: the CPU has AVX2 and FMA (checked just above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}
pub(crate) use wide;

/// `pivot_portable` on the first `cols` columns and the last (the right-hand side) only: the
/// same operations on each of them, the columns in between (the artificials) left as they are.
#[inline(always)]
pub fn pivot_narrow_portable(
    tab: &mut [f64],
    pivot_row: &mut [f64],
    rows_total: usize,
    width: usize,
    cols: usize,
    r: usize,
    c: usize,
) {
    let rhs = width - 1;
    let inv = 1.0 / tab[r * width + c];
    let pivot_row = &mut pivot_row[..width];
    for (p, t) in pivot_row[..cols].iter_mut().zip(&mut tab[r * width..r * width + cols]) {
        *p = *t * inv;
        *t = *p;
    }
    pivot_row[rhs] = tab[r * width + rhs] * inv;
    tab[r * width + rhs] = pivot_row[rhs];
    tab[r * width + c] = 1.0;
    for (i, row) in tab[..rows_total * width].chunks_exact_mut(width).enumerate() {
        let f = row[c];
        if i != r && f != 0.0 {
            for (d, s) in row[..cols].iter_mut().zip(&pivot_row[..cols]) {
                *d -= f * *s;
            }
            row[rhs] -= f * pivot_row[rhs];
            row[c] = 0.0;
        }
    }
}

wide! {
    /// [`pivot_narrow_portable`] compiled for the CPU's vector unit (the same bits).
    pub fn pivot_narrow => pivot_narrow_portable(
        tab: &mut [f64],
        pivot_row: &mut [f64],
        rows_total: usize,
        width: usize,
        cols: usize,
        r: usize,
        c: usize,
    ) -> ()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_width_gives_the_portable_bits() {
        let (rows, width) = (13, 257);
        let start: Vec<f64> = (0..rows * width)
            .map(|k| ((k * 104729) % 1000) as f64 / 991.0 - 0.6)
            .collect();
        let run = |f: &dyn Fn(&mut [f64], &mut [f64])| {
            let mut tab = start.clone();
            let mut row = vec![0.0; width];
            f(&mut tab, &mut row);
            tab
        };
        let want = run(&|t, p| pivot_portable(t, p, rows, width, 3, 17));
        assert_eq!(run(&|t, p| pivot(t, p, rows, width, 3, 17)), want);
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                assert_eq!(run(&|t, p| unsafe { pivot_avx2(t, p, rows, width, 3, 17) }), want);
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F (checked just above).
                assert_eq!(run(&|t, p| unsafe { pivot_avx512(t, p, rows, width, 3, 17) }), want);
            }
        }
        // The narrow pivot: the same bits on the columns it keeps.
        let (cols, rhs) = (200, width - 1);
        let narrow = run(&|t, p| pivot_narrow(t, p, rows, width, cols, 3, 17));
        for i in 0..rows {
            for k in (0..cols).chain([rhs]) {
                assert_eq!(
                    narrow[i * width + k].to_bits(),
                    want[i * width + k].to_bits(),
                    "({i}, {k})"
                );
            }
            for k in cols..rhs {
                assert_eq!(narrow[i * width + k], start[i * width + k]);
            }
        }
        // The comparison sees a difference: the same pivot with fused multiply-adds.
        let fused = run(&|t, p| {
            let inv = 1.0 / t[3 * width + 17];
            for k in 0..width {
                p[k] = t[3 * width + k] * inv;
            }
            for i in (0..rows).filter(|&i| i != 3) {
                let f = t[i * width + 17];
                for k in 0..width {
                    t[i * width + k] = (-f).mul_add(p[k], t[i * width + k]);
                }
            }
        });
        assert_ne!(fused, want);
    }
}
