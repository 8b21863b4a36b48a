//! The four verdicts of the local-controllability test (DESIGN.md section 2) and their counts.

use serde::{Deserialize, Serialize};

/// Where 0 lies with respect to the convex hull co F(x) of the mode vectors.
/// The numeric codes are the ones the kernels write (one byte per cell on the CPU).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Class {
    /// 0 in int co F(x): locally controllable (the paper's eq. (13)).
    Interior = 0,
    /// 0 in co F(x) but not in its interior; co F(x) is full-dimensional.
    Boundary = 1,
    /// 0 not in co F(x); co F(x) is full-dimensional.
    Outside = 2,
    /// The mode vectors span less than R^n: co F(x) has no interior.
    Degenerate = 3,
}

impl Class {
    /// The four classes, in code order.
    pub const ALL: [Class; 4] = [Class::Interior, Class::Boundary, Class::Outside, Class::Degenerate];

    /// The class of a kernel's code (its low two bits).
    pub fn from_code(code: u8) -> Class {
        Class::ALL[code as usize & 3]
    }

    /// Its name in reports (`interior`).
    pub fn name(self) -> &'static str {
        match self {
            Class::Interior => "interior",
            Class::Boundary => "boundary",
            Class::Outside => "outside",
            Class::Degenerate => "degenerate",
        }
    }
}

crate::choice! {
    /// Which points count as locally controllable.
    #[derive(Serialize, Deserialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Hull ("hull definition") {
        Strict = "strict": "0 in the interior of co F(x): the paper's definition, eq. (13).",
        Closed = "closed": "0 in the closed hull: interior + boundary, what a Delaunay point-in-hull test reports.",
    }
}

impl Hull {
    /// Whether `class` counts as locally controllable under this hull.
    pub fn counts(self, class: Class) -> bool {
        match self {
            Hull::Strict => class == Class::Interior,
            Hull::Closed => matches!(class, Class::Interior | Class::Boundary),
        }
    }
}

/// Cells per class, indexed by `Class as usize`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ClassCounts(pub [u64; 4]);

impl ClassCounts {
    /// Counts one cell of `class`.
    pub fn add(&mut self, class: Class) {
        self.0[class as usize] += 1;
    }

    /// Adds `weight` cells of `class` (a folded visit's orbit).
    pub fn add_weighted(&mut self, class: Class, weight: u64) {
        self.0[class as usize] += weight;
    }

    /// The cells of `class`.
    pub fn get(&self, class: Class) -> u64 {
        self.0[class as usize]
    }

    /// Every cell counted.
    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }

    /// The cells that count under `hull`.
    pub fn controllable(&self, hull: Hull) -> u64 {
        Class::ALL
            .iter()
            .filter(|&&c| hull.counts(c))
            .map(|&c| self.get(c))
            .sum()
    }

    /// `controllable(hull)` in % of the total (0 for no cell).
    pub fn percent(&self, hull: Hull) -> f64 {
        let total = self.total();
        if total == 0 {
            0.0
        } else {
            100.0 * self.controllable(hull) as f64 / total as f64
        }
    }

    /// The sum of two counts.
    pub fn merge(mut self, other: ClassCounts) -> ClassCounts {
        for i in 0..4 {
            self.0[i] += other.0[i];
        }
        self
    }
}
