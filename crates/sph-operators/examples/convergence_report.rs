//! Convergence study of the operators on periodic lattices, printed as a markdown table.
//!
//! `cargo run --release -p sph-operators --example convergence_report`
//!
//! For every operator × kernel × particle distribution (regular lattice, lattice perturbed by
//! uniform noise of ±5 % and ±20 % of dx per coordinate) × dimension, the relative RMS error
//! against the exact value of a smooth periodic field is measured at three resolutions with h/dx
//! fixed (1.3 for the support-2 kernels, 1.05 for the support-3 kernels), and the observed order
//! p = log2(e(dx) / e(dx/2)) between the two finest resolutions is reported.

use sph_core::{Matrix, Vector};
use sph_kernels::{
    CubicSpline, Gaussian, Kernel, QuinticSpline, ScaledKernel, WendlandC2, WendlandC4,
};
use sph_neighbors::{CellLinkedList, ListVisitor, NeighborVisitor, Periodicity};
use sph_operators::{Operators, Renormalization, RenormalizationConfig, Uniform};
use std::f64::consts::PI;

const OPS: [&str; 6] = [
    "interpolation (Shepard)",
    "gradient, plain",
    "gradient, difference",
    "gradient, renormalised",
    "divergence, difference",
    "Laplacian, Morris",
];

struct Rng(u64);
impl Rng {
    fn sym(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// f = Π_a sin(2π x_a + 0.3 a) on the unit periodic box; returns (f, ∇f, ∇²f).
fn field<const D: usize>(x: &Vector<f64, D>) -> (f64, Vector<f64, D>, f64) {
    let k = 2.0 * PI;
    let mut s = [0.0; D];
    let mut c = [0.0; D];
    for a in 0..D {
        let t = k * x[a] + 0.3 * a as f64;
        s[a] = t.sin();
        c[a] = t.cos();
    }
    let f: f64 = s.iter().product();
    let mut g = Vector::<f64, D>::zeros();
    for a in 0..D {
        let mut p = k * c[a];
        for b in 0..D {
            if b != a {
                p *= s[b];
            }
        }
        g[a] = p;
    }
    (f, g, -(D as f64) * k * k * f)
}

fn rel_rms<const D: usize>(num: &[f64], exact: &[f64]) -> f64 {
    let e: f64 = num.iter().zip(exact).map(|(a, b)| (a - b) * (a - b)).sum();
    let n: f64 = exact.iter().map(|b| b * b).sum();
    (e / n).sqrt()
}

/// Relative RMS errors of every operator at resolution n per axis.
fn errors<K: Kernel + Default, const D: usize>(n: usize, jitter: f64, wide: bool) -> [f64; 6] {
    let dx = 1.0 / n as f64;
    let ratio = match (K::default().support() <= 2.0, wide) {
        (true, false) => 1.3,
        (false, false) => 1.05,
        (true, true) => 2.0,
        (false, true) => 1.5,
    };
    let h = ratio * dx;
    let per = Periodicity::new([true; D], Vector::zeros(), Vector::repeat(1.0)).unwrap();
    let mut rng = Rng(12345 + n as u64);
    let pos: Vec<Vector<f64, D>> = (0..n.pow(D as u32))
        .map(|mut k| {
            let mut x = Vector::<f64, D>::zeros();
            for a in 0..D {
                x[a] = ((k % n) as f64 + 0.5 + jitter * rng.sym()) * dx;
                k /= n;
            }
            per.wrap(&x)
        })
        .collect();
    let kernel = ScaledKernel::<K, f64, D>::new(h);
    let mut list = ListVisitor::new(CellLinkedList::new(kernel.radius(), per));
    list.rebuild(&pos).unwrap();
    let ops = Operators::new(kernel, &list, &pos);
    let vol = Uniform(dx.powi(D as i32));
    let np = pos.len();
    let (mut f, mut g, mut lap) = (
        vec![0.0; np],
        vec![Vector::<f64, D>::zeros(); np],
        vec![0.0; np],
    );
    for i in 0..np {
        let (a, b, c) = field(&pos[i]);
        f[i] = a;
        g[i] = b;
        lap[i] = c;
    }
    let gflat: Vec<f64> = g
        .iter()
        .flat_map(|v| v.iter().copied().collect::<Vec<_>>())
        .collect();
    let flat = |v: &[Vector<f64, D>]| -> Vec<f64> {
        v.iter()
            .flat_map(|v| v.iter().copied().collect::<Vec<_>>())
            .collect()
    };
    let mut s = vec![0.0; np];
    let mut vg = vec![Vector::<f64, D>::zeros(); np];
    let mut out = [0.0; 6];
    ops.interpolate_shepard(vol, &f, &mut s).unwrap();
    out[0] = rel_rms::<D>(&s, &f);
    ops.gradient_plain(vol, &f, &mut vg).unwrap();
    out[1] = rel_rms::<D>(&flat(&vg), &gflat);
    ops.gradient_difference(vol, &f, &mut vg).unwrap();
    out[2] = rel_rms::<D>(&flat(&vg), &gflat);
    let mut ren = vec![Renormalization::<f64, D>::default(); np];
    ops.renormalization(vol, &RenormalizationConfig::default(), &mut ren)
        .unwrap();
    let l: Vec<Matrix<f64, D>> = ren.iter().map(|r| r.matrix).collect();
    ops.gradient_renormalized(vol, &l, &f, &mut vg).unwrap();
    out[3] = rel_rms::<D>(&flat(&vg), &gflat);
    ops.divergence_difference(vol, &g, &mut s).unwrap();
    out[4] = rel_rms::<D>(&s, &lap);
    ops.laplacian(vol, &f, 0.0, &mut s).unwrap();
    out[5] = rel_rms::<D>(&s, &lap);
    out
}

fn study<K: Kernel + Default, const D: usize>(ns: &[usize], wide: bool) {
    for (dist, jitter) in [
        ("regular", 0.0),
        ("perturbed 5%", 0.05),
        ("perturbed 20%", 0.2),
    ] {
        let errs: Vec<[f64; 6]> = ns
            .iter()
            .map(|&n| errors::<K, D>(n, jitter, wide))
            .collect();
        for (o, name) in OPS.iter().enumerate() {
            let e: Vec<f64> = errs.iter().map(|e| e[o]).collect();
            let m = e.len();
            let order = (e[m - 2] / e[m - 1]).log2();
            let cols: Vec<String> = e.iter().map(|v| format!("{v:.2e}")).collect();
            let hdx = if wide {
                if K::default().support() <= 2.0 {
                    2.0
                } else {
                    1.5
                }
            } else if K::default().support() <= 2.0 {
                1.3
            } else {
                1.05
            };
            println!(
                "| {D}D | {name} | {} | {hdx} | {dist} | {} | {order:.2} |",
                K::default().name(),
                cols.join(" | ")
            );
        }
    }
}

fn table<const D: usize>(ns: &[usize; 3], wide: bool) {
    println!(
        "| dim | operator | kernel | h/dx | distribution | e(L/{}) | e(L/{}) | e(L/{}) | order |",
        ns[0], ns[1], ns[2]
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    study::<WendlandC2, D>(ns, wide);
    study::<WendlandC4, D>(ns, wide);
    study::<Gaussian, D>(ns, wide);
    study::<QuinticSpline, D>(ns, wide);
    study::<CubicSpline, D>(ns, wide);
    println!();
}

fn main() {
    // `--wide` adds the tables at h/dx = 2.0 / 1.5 (support 2 / support 3).
    let wide = std::env::args().any(|a| a == "--wide");
    println!("### Standard h/dx (1.3 for support-2 kernels, 1.05 for support-3 kernels)\n");
    table::<2>(&[16, 32, 64], false);
    table::<3>(&[8, 16, 32], false);
    if wide {
        println!("### Wide h/dx (2.0 for support-2 kernels, 1.5 for support-3 kernels)\n");
        table::<2>(&[16, 32, 64], true);
        table::<3>(&[12, 24, 48], true);
    }
}
