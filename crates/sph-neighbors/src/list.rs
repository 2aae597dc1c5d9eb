//! The CSR neighbour list.

use rayon::prelude::*;

/// Neighbours of every particle in compressed sparse row form.
///
/// The neighbours of particle i are `indices[offsets[i]..offsets[i + 1]]`, in ascending order,
/// never containing i itself. The same two arrays upload directly to a GPU buffer.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NeighborList {
    offsets: Vec<u32>,
    indices: Vec<u32>,
}

impl NeighborList {
    /// An empty list.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles the list covers.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Whether the list covers no particle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Neighbours of particle `i`, ascending.
    #[inline(always)]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Row offsets (length `len() + 1`).
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// Concatenated neighbour indices.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// Total number of (ordered) pairs.
    pub fn pair_count(&self) -> usize {
        self.indices.len()
    }

    /// A list from CSR arrays computed elsewhere (a GPU search reads them back).
    ///
    /// Checks the invariants every consumer relies on and names the field that breaks them:
    /// `offsets` starts at 0, never decreases and ends at `indices.len()`; each row is strictly
    /// ascending, within `0..n` (n = `offsets.len() − 1`) and never contains its own particle.
    pub fn from_csr(offsets: Vec<u32>, indices: Vec<u32>) -> sph_core::SphResult<Self> {
        use sph_core::SphError;
        let bad = |field: &str, reason: String| Err(SphError::invalid(field, reason));
        if offsets.first() != Some(&0) {
            return bad("offsets", "must start with 0".into());
        }
        if *offsets.last().unwrap_or(&0) as usize != indices.len() {
            return bad(
                "offsets",
                format!("must end at indices.len() = {}", indices.len()),
            );
        }
        let n = offsets.len() - 1;
        for i in 0..n {
            let (lo, hi) = (offsets[i] as usize, offsets[i + 1] as usize);
            if hi < lo {
                return bad("offsets", format!("decreases at particle {i}"));
            }
            let row = &indices[lo..hi];
            if row.iter().any(|&j| j as usize >= n || j as usize == i)
                || row.windows(2).any(|w| w[0] >= w[1])
            {
                return bad(
                    "indices",
                    format!("row of particle {i} is not strictly ascending in 0..{n} without {i}"),
                );
            }
        }
        Ok(Self { offsets, indices })
    }

    /// Fill the list for `n` particles from a per-particle gatherer, in parallel.
    ///
    /// `gather(i, out)` pushes the neighbours of `i` (any order); they are sorted here. Work is
    /// split into chunks whose results are concatenated, so no per-particle allocation happens.
    pub(crate) fn fill_with<G>(&mut self, n: usize, gather: G)
    where
        G: Fn(usize, &mut Vec<u32>) + Sync,
    {
        const CHUNK: usize = 2048;
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let lo = c * CHUNK;
                let hi = (lo + CHUNK).min(n);
                let mut idx = Vec::with_capacity((hi - lo) * 32);
                let mut counts = Vec::with_capacity(hi - lo);
                for i in lo..hi {
                    let start = idx.len();
                    gather(i, &mut idx);
                    idx[start..].sort_unstable();
                    counts.push((idx.len() - start) as u32);
                }
                (idx, counts)
            })
            .collect();
        self.offsets.clear();
        self.indices.clear();
        self.offsets.reserve(n + 1);
        self.offsets.push(0);
        let mut total = 0u32;
        for (idx, counts) in &chunks {
            for c in counts {
                total += c;
                self.offsets.push(total);
            }
            self.indices.extend_from_slice(idx);
        }
    }
}
