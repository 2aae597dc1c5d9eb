//! Shared helpers for the operator tests: lattices, perturbations, kernel dispatch.
#![allow(dead_code)]

use sph_core::Vector;
use sph_kernels::{
    CubicSpline, Gaussian, Kernel, QuinticSpline, ScaledKernel, WendlandC2, WendlandC4,
};
use sph_neighbors::{CellLinkedList, ListVisitor, NeighborList, NeighborVisitor, Periodicity};
use sph_operators::Operators;

/// The neighbours of a test cloud: the CSR list of the cell-list search.
pub type Nbrs<const D: usize> = ListVisitor<f64, D, CellLinkedList<f64, D>>;

/// Deterministic splitmix64 generator (no external RNG needed; proptest supplies seeds).
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    pub fn sym(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// The support factor κ of the kernel type `K`.
pub fn kappa<K: Kernel + Default>() -> f64 {
    K::default().support()
}

/// h/dx used for a kernel: 1.3 for support-2 kernels, 1.05 for support-3 kernels (radius 2.6 dx
/// and 3.15 dx: 20 resp. 28 neighbours in 2D; no lattice point lies at the support radius, where
/// the truncated Gaussian jumps).
pub fn h_over_dx<K: Kernel + Default>() -> f64 {
    if kappa::<K>() <= 2.0 {
        1.3
    } else {
        1.05
    }
}

/// A particle cloud with its neighbour list.
pub struct Cloud<const D: usize> {
    pub pos: Vec<Vector<f64, D>>,
    pub dx: f64,
    pub n: usize,
    pub periodicity: Periodicity<f64, D>,
    pub nbrs: Nbrs<D>,
}

impl<const D: usize> Cloud<D> {
    /// n^D lattice, spacing dx, cell-centred in [0, n dx)^D, each coordinate perturbed by
    /// uniform noise of amplitude `jitter` dx; periodic in all axes when `periodic`.
    pub fn lattice(n: usize, dx: f64, jitter: f64, seed: u64, periodic: bool, radius: f64) -> Self {
        let mut rng = Rng(seed);
        let total = n.pow(D as u32);
        let periodicity = if periodic {
            Periodicity::new([true; D], Vector::zeros(), Vector::repeat(n as f64 * dx)).unwrap()
        } else {
            Periodicity::none()
        };
        let pos: Vec<Vector<f64, D>> = (0..total)
            .map(|mut k| {
                let mut x = Vector::<f64, D>::zeros();
                for a in 0..D {
                    x[a] = ((k % n) as f64 + 0.5 + jitter * rng.sym()) * dx;
                    k /= n;
                }
                periodicity.wrap(&x)
            })
            .collect();
        let mut nbrs = ListVisitor::new(CellLinkedList::new(radius, periodicity));
        nbrs.rebuild(&pos).unwrap();
        Self {
            pos,
            dx,
            n,
            periodicity,
            nbrs,
        }
    }

    /// Search the neighbours again, after the positions changed.
    pub fn rebuild(&mut self) {
        self.nbrs.rebuild(&self.pos).unwrap();
    }

    /// The CSR neighbour list.
    pub fn list(&self) -> &NeighborList {
        self.nbrs.list()
    }

    pub fn vol(&self) -> f64 {
        self.dx.powi(D as i32)
    }

    pub fn ops<K: Kernel + Default>(&self, h: f64) -> Operators<'_, K, f64, D, Nbrs<D>> {
        Operators::new(ScaledKernel::new(h), &self.nbrs, &self.pos)
    }

    /// Whether particle i is at least `dist` away from every face of the block [0, n dx]^D.
    pub fn interior(&self, i: usize, dist: f64) -> bool {
        let l = self.n as f64 * self.dx;
        (0..D).all(|a| self.pos[i][a] >= dist && self.pos[i][a] <= l - dist)
    }
}

/// A test generic over kernel and dimension.
pub trait KernelTest {
    fn run<K: Kernel + Default, const D: usize>(&self);
}

pub const KERNELS: usize = 5;

pub fn kernel_name(k: usize) -> &'static str {
    [
        WendlandC2.name(),
        WendlandC4.name(),
        Gaussian.name(),
        QuinticSpline.name(),
        CubicSpline.name(),
    ][k]
}

/// Run `t` with kernel number `k` (0..5) in dimension `dim` (2 or 3).
pub fn dispatch<T: KernelTest>(t: &T, k: usize, dim: usize) {
    match (k, dim) {
        (0, 2) => t.run::<WendlandC2, 2>(),
        (1, 2) => t.run::<WendlandC4, 2>(),
        (2, 2) => t.run::<Gaussian, 2>(),
        (3, 2) => t.run::<QuinticSpline, 2>(),
        (4, 2) => t.run::<CubicSpline, 2>(),
        (0, 3) => t.run::<WendlandC2, 3>(),
        (1, 3) => t.run::<WendlandC4, 3>(),
        (2, 3) => t.run::<Gaussian, 3>(),
        (3, 3) => t.run::<QuinticSpline, 3>(),
        (4, 3) => t.run::<CubicSpline, 3>(),
        _ => panic!("no kernel {k} in {dim}D"),
    }
}

/// Lattice size per dimension that keeps tests fast: 20 x 20 or 10 x 10 x 10.
pub fn test_n(dim: usize) -> usize {
    if dim == 2 {
        20
    } else {
        10
    }
}
