//! The symmetry orbits of a p-dimensional grid, by brute force, for checking the fold
//! (`fullgrid.rs`) without its own weight formula.

use std::collections::HashSet;

/// The number of distinct images of grid cell `k` (indices in `1..=points`) under every
/// permutation of the coordinates and every reflection `k -> points + 1 - k` of each.
pub fn orbit_size(k: &[u64], points: u64) -> u64 {
    let dims = k.len();
    let mut images = HashSet::new();
    let mut perm: Vec<usize> = (0..dims).collect();
    loop {
        for flips in 0..1u32 << dims {
            let image: Vec<u64> = (0..dims)
                .map(|i| {
                    let v = k[perm[i]];
                    if flips >> i & 1 == 1 { points + 1 - v } else { v }
                })
                .collect();
            images.insert(image);
        }
        // Next permutation, lexicographic.
        let Some(i) = (0..dims.saturating_sub(1)).rev().find(|&i| perm[i] < perm[i + 1]) else {
            break;
        };
        let j = (i + 1..dims).rev().find(|&j| perm[j] > perm[i]).unwrap();
        perm.swap(i, j);
        perm[i + 1..].reverse();
    }
    images.len() as u64
}

/// One canonical cell per orbit: the non-decreasing tuples with entries in
/// `1..=ceil(points / 2)`.
pub fn canonical_cells(points: u64, dims: usize) -> Vec<Vec<u64>> {
    let h = points.div_ceil(2);
    let mut out = Vec::new();
    let mut r = vec![1u64; dims];
    loop {
        out.push(r.clone());
        let Some(i) = (0..dims).rev().find(|&i| r[i] < h) else {
            break;
        };
        r[i] += 1;
        for j in i + 1..dims {
            r[j] = r[i];
        }
    }
    out
}

/// Row-major index of cell `k` in a grid of `points` per axis (`fullgrid`'s class order).
pub fn cell_index(k: &[u64], points: u64) -> usize {
    k.iter().fold(0u64, |acc, &v| acc * points + (v - 1)) as usize
}
