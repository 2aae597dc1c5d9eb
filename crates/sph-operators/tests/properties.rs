//! Property tests of the operators on lattices and randomly perturbed lattices, 2D and 3D,
//! every kernel.

mod common;

use common::{dispatch, h_over_dx, kappa, test_n, Cloud, KernelTest, KERNELS};
use proptest::prelude::*;
use sph_core::{Matrix, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::{CellLinkedList, NeighborVisitor, Periodicity};
use sph_operators::pair::{self, Hydrostatic};
use sph_operators::{
    mls_at_probes, DensityDiffusion, MlsStatus, QForm, Renormalization, RenormalizationConfig,
    Uniform,
};

const EPS: f64 = f64::EPSILON;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 48,
        ..ProptestConfig::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Symmetric gradient of a constant field.

struct ConstGrad {
    jitter: f64,
    seed: u64,
    c: f64,
}

impl KernelTest for ConstGrad {
    fn run<K: Kernel + Default, const D: usize>(&self) {
        let n = test_n(D);
        let dx = 0.1;
        let h = h_over_dx::<K>() * dx;
        let cloud = Cloud::<D>::lattice(n, dx, self.jitter, self.seed, false, kappa::<K>() * h);
        let ops = cloud.ops::<K>(h);
        let f = vec![self.c; cloud.pos.len()];
        // non-uniform volumes: the property must not depend on them
        let vol: Vec<f64> = (0..f.len())
            .map(|i| cloud.vol() * (1.0 + 0.1 * ((i % 7) as f64 - 3.0) / 3.0))
            .collect();
        let mut g = vec![Vector::<f64, D>::zeros(); f.len()];
        ops.gradient_difference(vol.as_slice(), &f, &mut g).unwrap();
        // f_j − f_i is exactly 0 in floating point, so every pair term is exactly zero.
        assert!(
            g.iter().all(|g| g.norm() == 0.0),
            "difference gradient of a constant is not 0"
        );
        let mut dv = vec![0.0; f.len()];
        let v = vec![Vector::<f64, D>::repeat(self.c); f.len()];
        ops.divergence_difference(vol.as_slice(), &v, &mut dv)
            .unwrap();
        assert!(dv.iter().all(|d| *d == 0.0));
        // contrast: the plain form is not zero at the edge of the block (truncated support)
        ops.gradient_plain(vol.as_slice(), &f, &mut g).unwrap();
        assert!(g[0].norm() > 1e-3 * self.c.abs() / h);
    }
}

proptest! {
    #![proptest_config(config())]
    #[test]
    fn difference_gradient_of_constant_is_zero(k in 0..KERNELS, dim in 2usize..4, jitter in 0.0..0.3f64,
                                                seed in any::<u64>(), c in 0.5..1e3f64) {
        dispatch(&ConstGrad { jitter, seed, c }, k, dim);
    }
}

// ---------------------------------------------------------------------------------------------
// Renormalised gradient of a linear field.

struct LinearGrad {
    jitter: f64,
    seed: u64,
    a: f64,
    b: [f64; 3],
}

impl KernelTest for LinearGrad {
    fn run<K: Kernel + Default, const D: usize>(&self) {
        let n = test_n(D);
        let dx = 0.1;
        let h = h_over_dx::<K>() * dx;
        let cloud = Cloud::<D>::lattice(n, dx, self.jitter, self.seed, false, kappa::<K>() * h);
        let ops = cloud.ops::<K>(h);
        let b = Vector::<f64, D>::from_fn(|a, _| self.b[a]);
        let f: Vec<f64> = cloud.pos.iter().map(|x| self.a + b.dot(x)).collect();
        let np = f.len();
        let vol = Uniform(cloud.vol());
        let mut ren = vec![Renormalization::<f64, D>::default(); np];
        ops.renormalization(vol, &RenormalizationConfig::default(), &mut ren)
            .unwrap();
        let l: Vec<Matrix<f64, D>> = ren.iter().map(|r| r.matrix).collect();
        let mut g = vec![Vector::<f64, D>::zeros(); np];
        ops.gradient_renormalized(vol, &l, &f, &mut g).unwrap();
        let mut checked = 0;
        for i in 0..np {
            if !cloud.interior(i, kappa::<K>() * h + 0.3 * dx) {
                continue;
            }
            assert!(ren[i].regular, "full support must give a regular L");
            // Exact in exact arithmetic (M_i ∇f = Σ(f_j − f_i)∇W V_j by construction). Round-off:
            // f_j − f_i carries ε (|a| + |b| L) absolute error per pair, amplified by
            // Σ|∇W|V ≈ 1/h and by |L| ≈ 1 (≈ D in Frobenius norm): bound 64 ε (|a| + |b| L) D/h.
            let scale = (self.a.abs() + b.norm() * cloud.n as f64 * dx) * D as f64 / h;
            let err = (g[i] - b).norm();
            assert!(
                err <= 64.0 * EPS * scale,
                "particle {i}: error {err:e} vs {:e}",
                64.0 * EPS * scale
            );
            checked += 1;
        }
        assert!(checked > 0);
        // the uncorrected difference gradient is not exact on perturbed lattices (test can fail)
        if self.jitter > 0.05 {
            ops.gradient_difference(vol, &f, &mut g).unwrap();
            let worst = (0..np)
                .filter(|&i| cloud.interior(i, kappa::<K>() * h + 0.3 * dx))
                .map(|i| (g[i] - b).norm())
                .fold(0.0, f64::max);
            assert!(worst > 1e3 * 64.0 * EPS * b.norm());
        }
    }
}

proptest! {
    #![proptest_config(config())]
    #[test]
    fn renormalised_gradient_is_exact_for_linear_fields(k in 0..KERNELS, dim in 2usize..4, jitter in 0.0..0.3f64,
            seed in any::<u64>(), a in -10.0..10.0f64, b in proptest::array::uniform3(-5.0..5.0f64)) {
        dispatch(&LinearGrad { jitter, seed, a, b }, k, dim);
    }
}

// ---------------------------------------------------------------------------------------------
// Morris Laplacian of a quadratic field on a regular lattice.

/// Tolerance for the Morris Laplacian of a quadratic on a lattice, per kernel at our h/dx.
///
/// For f = ½ xᵀHx + b·x + c the pair sum is exactly H : Σ_j x_ij⊗x_ij F V_j (the linear part
/// cancels by lattice symmetry), and Σ_j x_ij⊗x_ij F V_j = m₂ I on a cubic lattice, with m₂ = 1
/// in the continuum (∫ x⊗x F dV = −∫ x⊗∇W dV = I). So the relative error is |m₂ − 1|: the
/// lattice quadrature error of the second moment, which by Poisson summation is the kernel's
/// Fourier transform at the first reciprocal-lattice vector 2π/dx — small for smooth kernels
/// at h/dx ≥ 1. Lattice sums of m₂ − 1 at our h/dx (2D, 3D): Wendland C2 −2.6 %, −2.1 %;
/// Wendland C4 −1.6 %, −0.7 %; cubic spline +1.1 %, −0.7 %; Gaussian −0.33 %, −0.46 %
/// (includes the truncation at 3h); quintic spline +0.02 %, +0.09 % (h/dx = 1.05 for these two). Each bound below is 1.5 ×
/// the larger of the two, so it pins the quadrature error (|tr H| ≤ √D |H|_F gives the margin
/// for the check against |H|_F).
fn laplacian_tolerance(name: &str) -> f64 {
    match name {
        "wendland-c2" => 0.04,
        "wendland-c4" => 0.025,
        "gaussian" => 0.007,
        "quintic-spline" => 0.0015,
        _ => 0.016,
    }
}

struct QuadLaplacian {
    h_coef: [f64; 6],
    b: [f64; 3],
}

impl KernelTest for QuadLaplacian {
    fn run<K: Kernel + Default, const D: usize>(&self) {
        let n = test_n(D);
        let dx = 0.1;
        let h = h_over_dx::<K>() * dx;
        let cloud = Cloud::<D>::lattice(n, dx, 0.0, 0, false, kappa::<K>() * h);
        let ops = cloud.ops::<K>(h);
        let mut hm = Matrix::<f64, D>::zeros();
        let mut c = 0;
        for a in 0..D {
            for bb in a..D {
                hm[(a, bb)] = self.h_coef[c];
                hm[(bb, a)] = self.h_coef[c];
                c += 1;
            }
        }
        let b = Vector::<f64, D>::from_fn(|a, _| self.b[a]);
        let f: Vec<f64> = cloud
            .pos
            .iter()
            .map(|x| 0.5 * x.dot(&(hm * x)) + b.dot(x) + 1.0)
            .collect();
        let exact = hm.trace();
        let mut lap = vec![0.0; f.len()];
        ops.laplacian(Uniform(cloud.vol()), &f, 0.0, &mut lap)
            .unwrap();
        let tol = laplacian_tolerance(K::default().name());
        // On the lattice, away from the edge, the linear part and the off-diagonal terms of H
        // cancel by symmetry and each axis carries the same lattice moment m, so the operator
        // gives m tr H exactly: the error is |m − 1| |tr H| (tol bounds |m − 1|), whatever the
        // size of H off the diagonal (scaling by |H| instead failed for a diagonal H in 3D,
        // where |tr H| reaches √3 |H|).
        let scale = exact.abs();
        for i in 0..f.len() {
            if cloud.interior(i, kappa::<K>() * h + 0.1 * dx) {
                let err = (lap[i] - exact).abs();
                // + round-off: terms of size |f| ε / dx² summed over ~30 neighbours
                let roundoff = 1e3 * EPS * (1.0 + b.norm() + hm.norm()) / (dx * dx);
                assert!(
                    err <= tol * scale + roundoff,
                    "{}: particle {i}: ∇²f = {} vs {exact}",
                    K::default().name(),
                    lap[i]
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(config())]
    #[test]
    fn morris_laplacian_of_quadratic_on_lattice(k in 0..KERNELS, dim in 2usize..4,
            h_coef in proptest::array::uniform6(-3.0..3.0f64), b in proptest::array::uniform3(-3.0..3.0f64)) {
        dispatch(&QuadLaplacian { h_coef, b }, k, dim);
    }
}

// ---------------------------------------------------------------------------------------------
// Momentum conservation of the q-form.

struct QMomentum {
    jitter: f64,
    seed: u64,
    q: f64,
}

impl KernelTest for QMomentum {
    fn run<K: Kernel + Default, const D: usize>(&self) {
        let n = test_n(D);
        let dx = 0.1;
        let h = h_over_dx::<K>() * dx;
        let cloud = Cloud::<D>::lattice(n, dx, self.jitter, self.seed, false, kappa::<K>() * h);
        let ops = cloud.ops::<K>(h);
        let np = cloud.pos.len();
        let mut rng = common::Rng(self.seed ^ 0xABCD);
        let rho: Vec<f64> = (0..np).map(|_| 1000.0 * (1.0 + 0.02 * rng.sym())).collect();
        let p: Vec<f64> = (0..np).map(|_| 1e4 * (1.0 + rng.sym())).collect();
        let m: Vec<f64> = (0..np)
            .map(|_| cloud.vol() * 1000.0 * (1.0 + 0.1 * rng.sym()))
            .collect();
        for q in [QForm::One, QForm::Two, QForm::General(self.q)] {
            let mut a = vec![Vector::<f64, D>::zeros(); np];
            ops.gradient_q_form(q, m.as_slice(), &rho, &p, &mut a)
                .unwrap();
            let total: Vector<f64, D> = (0..np).map(|i| a[i] * m[i]).sum();
            // Round-off scale: Σ_i m_i Σ_j m_j |c_ij| |∇W_ij|; the pair terms cancel exactly in
            // exact arithmetic, each carries a few ε of relative error.
            let mut abs = 0.0;
            for i in 0..np {
                for &j in cloud.list().neighbors(i) {
                    let j = j as usize;
                    let d = cloud.periodicity.displacement(&cloud.pos[i], &cloud.pos[j]);
                    let g = ScaledKernel::<K, f64, D>::new(h).grad(&d, d.norm());
                    abs += m[i] * m[j] * q.coefficient(p[i], p[j], rho[i], rho[j]).abs() * g.norm();
                }
            }
            assert!(
                total.norm() <= 32.0 * EPS * abs,
                "{q:?}: Σ m a = {:e}, scale {abs:e}",
                total.norm()
            );
            // not trivially zero
            assert!(
                a.iter().map(|v| v.norm()).fold(0.0, f64::max) * m[0]
                    > 1e3 * 32.0 * EPS * abs / np as f64
            );
        }
    }
}

proptest! {
    #![proptest_config(config())]
    #[test]
    fn q_form_conserves_momentum(k in 0..KERNELS, dim in 2usize..4, jitter in 0.0..0.3f64,
                                 seed in any::<u64>(), q in -1.0..3.0f64) {
        dispatch(&QMomentum { jitter, seed, q }, k, dim);
    }
}

// ---------------------------------------------------------------------------------------------
// Density diffusion: global conservation, diffusive sign, hydrostatic balance.

struct DiffusionConservation {
    jitter: f64,
    seed: u64,
}

impl KernelTest for DiffusionConservation {
    fn run<K: Kernel + Default, const D: usize>(&self) {
        let n = test_n(D);
        let dx = 0.1;
        let h = h_over_dx::<K>() * dx;
        let cloud = Cloud::<D>::lattice(n, dx, self.jitter, self.seed, false, kappa::<K>() * h);
        let ops = cloud.ops::<K>(h);
        let np = cloud.pos.len();
        let mut rng = common::Rng(self.seed ^ 0x5555);
        let rho: Vec<f64> = (0..np).map(|_| 1000.0 * (1.0 + 0.01 * rng.sym())).collect();
        let vol: Vec<f64> = (0..np)
            .map(|_| cloud.vol() * (1.0 + 0.1 * rng.sym()))
            .collect();
        let mut grad = vec![Vector::<f64, D>::zeros(); np];
        let mut ren = vec![Renormalization::<f64, D>::default(); np];
        ops.renormalization(vol.as_slice(), &RenormalizationConfig::default(), &mut ren)
            .unwrap();
        let l: Vec<Matrix<f64, D>> = ren.iter().map(|r| r.matrix).collect();
        ops.gradient_renormalized(vol.as_slice(), &l, &rho, &mut grad)
            .unwrap();
        let c0 = 20.0;
        let mut up = Vector::<f64, D>::zeros();
        up[D - 1] = 1.0;
        let hydro = Hydrostatic::new(1000.0, 9.81, c0);
        let variants = [
            DensityDiffusion::Molteni,
            DensityDiffusion::Antuono { grad_rho: &grad },
            DensityDiffusion::Fourtakas { hydro, up },
        ];
        for (v, variant) in variants.into_iter().enumerate() {
            let mut d = vec![0.0; np];
            ops.density_diffusion(variant, 0.1, c0, vol.as_slice(), &rho, &mut d)
                .unwrap();
            let total: f64 = (0..np).map(|i| vol[i] * d[i]).sum();
            let abs: f64 = (0..np).map(|i| (vol[i] * d[i]).abs()).sum();
            // Σ_i V_i 𝒟_i = Σ_{ij} 2 ψ_ij F_ij V_i V_j with ψ_ji = −ψ_ij (exactly, for all three
            // variants): zero up to round-off (each pair term has relative error of a few ε;
            // bound 64 ε Σ|V_i D_i| · √N_nb).
            let tol = 64.0 * EPS * abs * 8.0;
            assert!(
                total.abs() <= tol,
                "variant {v}: Σ V D = {total:e} > {tol:e}"
            );
            assert!(abs > 0.0);
        }
    }
}

proptest! {
    #![proptest_config(config())]
    #[test]
    fn density_diffusion_conserves_mass(k in 0..KERNELS, dim in 2usize..4, jitter in 0.0..0.3f64, seed in any::<u64>()) {
        dispatch(&DiffusionConservation { jitter, seed }, k, dim);
    }
}

struct DiffusionSign;

impl KernelTest for DiffusionSign {
    fn run<K: Kernel + Default, const D: usize>(&self) {
        let n = test_n(D);
        let dx = 0.1;
        let h = h_over_dx::<K>() * dx;
        let cloud = Cloud::<D>::lattice(n, dx, 0.0, 0, true, kappa::<K>() * h);
        let ops = cloud.ops::<K>(h);
        let np = cloud.pos.len();
        // a density bump at one particle: it must decrease, its neighbours increase
        let peak = np / 2 + n / 2;
        let mut rho = vec![1000.0; np];
        rho[peak] = 1010.0;
        let mut d = vec![0.0; np];
        ops.density_diffusion(
            DensityDiffusion::Molteni,
            0.1,
            20.0,
            Uniform(cloud.vol()),
            &rho,
            &mut d,
        )
        .unwrap();
        assert!(
            d[peak] < 0.0,
            "diffusion must lower a density maximum, got {}",
            d[peak]
        );
        for &j in cloud.list().neighbors(peak) {
            assert!(d[j as usize] >= 0.0);
        }
        // and it equals δ h c0 times the Morris Laplacian with ε = 0
        let mut lap = vec![0.0; np];
        ops.laplacian(Uniform(cloud.vol()), &rho, 0.0, &mut lap)
            .unwrap();
        for i in 0..np {
            assert!((d[i] - 0.1 * h * 20.0 * lap[i]).abs() <= 1e-12 * lap[peak].abs());
        }
    }
}

#[test]
fn density_diffusion_is_diffusive() {
    for k in 0..KERNELS {
        for dim in [2, 3] {
            dispatch(&DiffusionSign, k, dim);
        }
    }
}

/// In a hydrostatic column the Fourtakas ψ_ij removes the hydrostatic density difference to
/// first order: with ρ(z) = ρ0 (1 + P(z))^{1/γ} from the Tait equation, P = ρ0|g|(H − z)/B, the
/// mean value theorem gives ψ^Mo_ij = ρ0 (a/γ)(1 + ξ)^{−β} and ψ^F_ij = ρ0 (a/γ)[(1 + ξ)^{−β} − 1]
/// with a = ρ0|g|z_ij/B, β = 1 − 1/γ and ξ between P_i and P_j; Bernoulli's inequality
/// 1 − (1 + ξ)^{−β} ≤ βξ then bounds |ψ^F_ij| ≤ β P_max (1 + P_max)^β |ψ^Mo_ij|.
#[test]
fn fourtakas_vanishes_in_hydrostatic_column() {
    let (rho0, c0, gamma, g) = (1000.0_f64, 20.0, 7.0, 9.81);
    let b = c0 * c0 * rho0 / gamma;
    let beta = 1.0 - 1.0 / gamma;
    let dx = 0.02;
    let height = 20.0 * dx;
    let hk = 1.3 * dx;
    let cloud = Cloud::<2>::lattice(20, dx, 0.0, 0, false, 2.0 * hk);
    let rho: Vec<f64> = cloud
        .pos
        .iter()
        .map(|x| rho0 * (1.0 + rho0 * g * (height - x.y) / b).powf(1.0 / gamma))
        .collect();
    let hydro = Hydrostatic::new(rho0, g, c0);
    let pmax = rho0 * g * height / b;
    let bound = beta * pmax * (1.0 + pmax).powf(beta);
    let mut worst: f64 = 0.0;
    for i in 0..cloud.pos.len() {
        for &j in cloud.list().neighbors(i) {
            let j = j as usize;
            let z_ij = cloud.pos[i].y - cloud.pos[j].y;
            let mo = pair::psi_molteni(rho[i], rho[j]);
            let fo = pair::psi_fourtakas(rho[i], rho[j], z_ij, &hydro);
            // round-off: ρ_j − ρ_i of two powf values of size ρ0, a few ulps of ρ0
            assert!(
                fo.abs() <= bound * mo.abs() + 1e-12 * rho0,
                "pair {i},{j}: {fo:e} vs {mo:e}"
            );
            if z_ij != 0.0 {
                worst = worst.max(fo.abs() / mo.abs());
            }
        }
    }
    // the bound is nearly reached by the deepest pairs (ξ ≈ P_max there): a ψ^F that removed
    // less (or more) of the hydrostatic difference would break one side
    assert!(worst > 0.8 * bound && worst <= bound, "{worst} vs {bound}");
}

// ---------------------------------------------------------------------------------------------
// Convergence of gradient and Laplacian with h → 0 at fixed h/dx, regular periodic lattice.

/// Relative RMS errors of the difference gradient, the renormalised gradient and the Morris
/// Laplacian of f = Π sin(2π x_a + 0.3a) at n particles per unit length and h/dx = `ratio`.
fn conv_errors<K: Kernel + Default, const D: usize>(n: usize, ratio: f64) -> [f64; 3] {
    let dx = 1.0 / n as f64;
    let h = ratio * dx;
    let cloud = Cloud::<D>::lattice(n, dx, 0.0, 0, true, kappa::<K>() * h);
    let ops = cloud.ops::<K>(h);
    let np = cloud.pos.len();
    let k = 2.0 * std::f64::consts::PI;
    let f: Vec<f64> = cloud
        .pos
        .iter()
        .map(|x| (0..D).map(|a| (k * x[a] + 0.3 * a as f64).sin()).product())
        .collect();
    let grad_exact = |x: &Vector<f64, D>| {
        Vector::<f64, D>::from_fn(|a, _| {
            (0..D)
                .map(|b| {
                    if a == b {
                        k * (k * x[b] + 0.3 * b as f64).cos()
                    } else {
                        (k * x[b] + 0.3 * b as f64).sin()
                    }
                })
                .product()
        })
    };
    let vol = Uniform(cloud.vol());
    let mut g = vec![Vector::<f64, D>::zeros(); np];
    let mut out = [0.0; 3];
    let rel = |g: &[Vector<f64, D>]| {
        let e: f64 = (0..np)
            .map(|i| (g[i] - grad_exact(&cloud.pos[i])).norm_squared())
            .sum();
        let s: f64 = (0..np)
            .map(|i| grad_exact(&cloud.pos[i]).norm_squared())
            .sum();
        (e / s).sqrt()
    };
    ops.gradient_difference(vol, &f, &mut g).unwrap();
    out[0] = rel(&g);
    let mut ren = vec![Renormalization::<f64, D>::default(); np];
    ops.renormalization(vol, &RenormalizationConfig::default(), &mut ren)
        .unwrap();
    let l: Vec<Matrix<f64, D>> = ren.iter().map(|r| r.matrix).collect();
    ops.gradient_renormalized(vol, &l, &f, &mut g).unwrap();
    out[1] = rel(&g);
    let mut lap = vec![0.0; np];
    ops.laplacian(vol, &f, 0.0, &mut lap).unwrap();
    let e: f64 = (0..np)
        .map(|i| (lap[i] + D as f64 * k * k * f[i]).powi(2))
        .sum();
    let s: f64 = (0..np).map(|i| (D as f64 * k * k * f[i]).powi(2)).sum();
    out[2] = (e / s).sqrt();
    out
}

struct Convergence;

impl KernelTest for Convergence {
    fn run<K: Kernel + Default, const D: usize>(&self) {
        // Theory (Quinlan, Basa & Lastiwka 2006, IJNME 66): error = smoothing error O(h²) for a
        // symmetric kernel + lattice quadrature error that does not vanish at fixed h/dx but
        // decays fast with h/dx. At h/dx = 2 (support 2) / 1.5 (support 3) the quadrature term
        // is below the smoothing error at these resolutions, so the measured order must lie in
        // the band [1.7, 2.3] around the theoretical 2 for all three operators.
        let ratio = if kappa::<K>() <= 2.0 { 2.0 } else { 1.5 };
        let ns: [usize; 2] = if D == 2 { [16, 32] } else { [12, 24] };
        let e0 = conv_errors::<K, D>(ns[0], ratio);
        let e1 = conv_errors::<K, D>(ns[1], ratio);
        for (o, name) in [
            "difference gradient",
            "renormalised gradient",
            "Morris Laplacian",
        ]
        .iter()
        .enumerate()
        {
            let order = (e0[o] / e1[o]).log2();
            assert!(
                (1.7..=2.3).contains(&order),
                "{} {D}D {name}: order {order:.3} (errors {:e}, {:e})",
                K::default().name(),
                e0[o],
                e1[o]
            );
        }
    }
}

#[test]
fn convergence_order_is_two_on_lattices() {
    for k in 0..KERNELS {
        for dim in [2, 3] {
            dispatch(&Convergence, k, dim);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// MLS near a boundary.

struct MlsBoundary {
    jitter: f64,
    seed: u64,
    a: f64,
    b: [f64; 3],
}

impl KernelTest for MlsBoundary {
    fn run<K: Kernel + Default, const D: usize>(&self) {
        let n = test_n(D);
        let dx = 0.1;
        let h = h_over_dx::<K>() * dx;
        let cloud = Cloud::<D>::lattice(n, dx, self.jitter, self.seed, false, kappa::<K>() * h);
        let ops = cloud.ops::<K>(h);
        let b = Vector::<f64, D>::from_fn(|a, _| self.b[a]);
        let lin = |x: &Vector<f64, D>| self.a + b.dot(x);
        let f: Vec<f64> = cloud.pos.iter().map(lin).collect();
        // and a linear vector field v = c + G x (G_ab = ∂v_a/∂x_b)
        let c = Vector::<f64, D>::from_fn(|a, _| self.b[(a + 1) % D] - self.a);
        let gm =
            Matrix::<f64, D>::from_fn(|a, b| self.b[(a + 2 * b) % 3] * (a as f64 - b as f64 + 0.5));
        let linv = |x: &Vector<f64, D>| c + gm * x;
        let v: Vec<Vector<f64, D>> = cloud.pos.iter().map(linv).collect();
        let vol = Uniform(cloud.vol());
        let threshold = 1e-3;
        let mut fit = vec![None; f.len()];
        ops.mls_interpolate(vol, &f, &v, threshold, &mut fit)
            .unwrap();
        // Round-off: the fit solves a (D+1)² system of O(1) entries, condition ≲ 10³ down to
        // its determinant threshold, for |f| ≲ |a| + |b| L: bound 10³ · 16 ε (|a| + |b| L)
        // (and the same with |c| + |G| L for v).
        let scale = self.a.abs() + b.norm() * n as f64 * dx;
        let tol = 1e3 * 16.0 * EPS * scale;
        let vscale = c.norm() + gm.norm() * n as f64 * dx;
        let vtol = 1e3 * 16.0 * EPS * vscale;
        // Where two or more faces truncate the support (edges and corners of the block) a
        // disordered support may leave |det| below the threshold: the Shepard fallback is
        // allowed there, and flagged. Elsewhere the fit must be first order.
        let l = n as f64 * dx;
        let faces_near = |x: &Vector<f64, D>| {
            (0..D)
                .filter(|&a| x[a] < 2.0 * dx || x[a] > l - 2.0 * dx)
                .count()
        };
        for i in 0..f.len() {
            let fit = fit[i].unwrap();
            if fit.status == MlsStatus::Shepard && faces_near(&cloud.pos[i]) >= 2 {
                continue;
            }
            assert_eq!(
                fit.status,
                MlsStatus::Linear,
                "particle {i}: {:?}",
                cloud.pos[i]
            );
            assert!(
                (fit.rho - f[i]).abs() <= tol,
                "particle {i}: {} vs {}",
                fit.rho,
                f[i]
            );
            assert!((fit.grad_rho - b).norm() <= tol / dx);
            assert!(
                (fit.vel - v[i]).norm() <= vtol,
                "particle {i}: {:?}",
                fit.vel
            );
            assert!((fit.grad_vel - gm).norm() <= vtol / dx);
        }
        // mDBC ghost nodes: the mirror images x_g of wall particles x_w at 0.5, 1.5 and 2.5 dx
        // below the bottom face, inside the fluid, whose supports the face truncates; found
        // through the cell list's point queries. The fit at x_g, extrapolated to x_w, is exact.
        let mut cells = CellLinkedList::new(kappa::<K>() * h, Periodicity::none());
        cells.rebuild(&cloud.pos).unwrap();
        let walls: Vec<Vector<f64, D>> = (0..n)
            .flat_map(|k| {
                [0.5, 1.5, 2.5].map(move |depth| {
                    let mut x = Vector::<f64, D>::repeat(0.5 * n as f64 * dx);
                    x[0] = (k as f64 + 0.5) * dx;
                    x[D - 1] = -depth * dx;
                    x
                })
            })
            .collect();
        let probes: Vec<Vector<f64, D>> = walls
            .iter()
            .map(|x_w| {
                let mut x_g = *x_w;
                x_g[D - 1] = -x_w[D - 1];
                x_g
            })
            .collect();
        let mut pf = vec![None; probes.len()];
        mls_at_probes(
            ops.kernel(),
            &cells,
            vol,
            &f,
            &v,
            &probes,
            threshold,
            &mut pf,
        )
        .unwrap();
        for ((x_g, x_w), fit) in probes.iter().zip(&walls).zip(&pf) {
            let fit = fit.unwrap();
            // with the bottom face, a side face within 2 dx makes an edge (or corner)
            if fit.status == MlsStatus::Shepard && faces_near(x_g) >= 2 {
                continue;
            }
            assert_eq!(fit.status, MlsStatus::Linear, "ghost node {x_g:?}");
            assert!(
                (fit.rho - lin(x_g)).abs() <= tol,
                "ghost node {x_g:?}: {} vs {}",
                fit.rho,
                lin(x_g)
            );
            assert!((fit.vel - linv(x_g)).norm() <= vtol, "ghost node {x_g:?}");
            // extrapolated over |x_w − x_g| ≤ 5 dx with the gradient's error ≤ tol/dx
            let at_wall = fit.rho + fit.grad_rho.dot(&(x_w - x_g));
            assert!((at_wall - lin(x_w)).abs() <= 6.0 * tol, "wall {x_w:?}");
        }
        // Shepard (zeroth order) is not exact there: the test can fail
        let mut sh = vec![0.0; f.len()];
        ops.interpolate_shepard(vol, &f, &mut sh).unwrap();
        assert!((sh[0] - f[0]).abs() > 1e3 * tol || b.norm() < 1e-3);
    }
}

proptest! {
    #![proptest_config(config())]
    #[test]
    fn mls_reproduces_linear_fields_near_boundary(k in 0..KERNELS, dim in 2usize..4, jitter in 0.0..0.3f64,
            seed in any::<u64>(), a in -10.0..10.0f64, b in proptest::array::uniform3(-5.0..5.0f64)) {
        dispatch(&MlsBoundary { jitter, seed, a, b }, k, dim);
    }
}
