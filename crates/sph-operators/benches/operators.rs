//! One benchmark per operator at 10⁵ particles, 2D and 3D (lattice perturbed by 10 % of dx,
//! Wendland C2, h = 1.3 dx, CSR neighbour list (`ListVisitor` over the cell list) built once
//! outside the timing).
//!
//! `cargo bench -p sph-operators --bench operators`
#![allow(missing_docs)] // criterion's macros generate undocumented items

use criterion::{criterion_group, criterion_main, Criterion};
use sph_core::ParticleKind;
use sph_core::{Matrix, Vector};
use sph_kernels::{ScaledKernel, WendlandC2};
use sph_neighbors::{CellLinkedList, ListVisitor, NeighborVisitor, Periodicity};
use sph_operators::pair::Hydrostatic;
use sph_operators::{
    DensityDiffusion, FickianShift, MlsFit, Operators, QForm, Renormalization,
    RenormalizationConfig, Shift, Uniform,
};
use std::time::Duration;

fn cloud<const D: usize>(n_total: usize, dx: f64) -> Vec<Vector<f64, D>> {
    let n = (n_total as f64).powf(1.0 / D as f64).round() as usize;
    let mut s = 1u64;
    (0..n.pow(D as u32))
        .map(|mut k| {
            let mut x = Vector::<f64, D>::zeros();
            for a in 0..D {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let r = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                x[a] = ((k % n) as f64 + 0.2 * r) * dx;
                k /= n;
            }
            x
        })
        .collect()
}

fn bench_dim<const D: usize>(c: &mut Criterion) {
    let dx = 0.01;
    let h = 1.3 * dx;
    let pos = cloud::<D>(100_000, dx);
    let np = pos.len();
    let kernel = ScaledKernel::<WendlandC2, f64, D>::new(h);
    // the CSR list of the cell-list search, built once
    let mut list = ListVisitor::new(CellLinkedList::new(kernel.radius(), Periodicity::none()));
    list.rebuild(&pos).unwrap();
    let ops = Operators::new(kernel, &list, &pos);
    let vol = Uniform(dx.powi(D as i32));
    let f: Vec<f64> = pos.iter().map(|x| x.norm_squared()).collect();
    let rho: Vec<f64> = pos.iter().map(|x| 1000.0 + x[0]).collect();
    let mass = Uniform(1000.0 * dx.powi(D as i32));
    let vel: Vec<Vector<f64, D>> = pos.iter().map(|x| x * 0.1).collect();
    let mut s = vec![0.0; np];
    let mut v = vec![Vector::<f64, D>::zeros(); np];
    let mut ren = vec![Renormalization::<f64, D>::default(); np];
    ops.renormalization(vol, &RenormalizationConfig::default(), &mut ren)
        .unwrap();
    let l: Vec<Matrix<f64, D>> = ren.iter().map(|r| r.matrix).collect();
    let mut fits: Vec<Option<MlsFit<f64, D>>> = vec![None; np];
    let mut shifts = vec![Shift::<f64, D>::default(); np];
    let kind = vec![ParticleKind::Fluid; np];
    let mut up = Vector::<f64, D>::zeros();
    up[D - 1] = 1.0;
    let hydro = Hydrostatic::new(1000.0, 9.81, 20.0);

    let mut g = c.benchmark_group(format!("operators-{D}d-1e5"));
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    g.bench_function("density_summation", |b| {
        b.iter(|| ops.density_summation(mass, &mut s).unwrap())
    });
    g.bench_function("interpolate_shepard", |b| {
        b.iter(|| ops.interpolate_shepard(vol, &f, &mut s).unwrap())
    });
    g.bench_function("gradient_difference", |b| {
        b.iter(|| ops.gradient_difference(vol, &f, &mut v).unwrap())
    });
    g.bench_function("gradient_renormalized", |b| {
        b.iter(|| ops.gradient_renormalized(vol, &l, &f, &mut v).unwrap())
    });
    g.bench_function("divergence_difference", |b| {
        b.iter(|| ops.divergence_difference(vol, &vel, &mut s).unwrap())
    });
    g.bench_function("q_form_q2", |b| {
        b.iter(|| {
            ops.gradient_q_form(QForm::Two, mass, &rho, &f, &mut v)
                .unwrap()
        })
    });
    g.bench_function("q_form_general", |b| {
        b.iter(|| {
            ops.gradient_q_form(QForm::General(1.5), mass, &rho, &f, &mut v)
                .unwrap()
        })
    });
    g.bench_function("laplacian_morris", |b| {
        b.iter(|| ops.laplacian(vol, &f, 0.01, &mut s).unwrap())
    });
    g.bench_function("viscous_morris", |b| {
        b.iter(|| {
            ops.viscous_morris(mass, &rho, Uniform(1e-3), &vel, 0.01, &mut v)
                .unwrap()
        })
    });
    g.bench_function("renormalization", |b| {
        b.iter(|| {
            ops.renormalization(vol, &RenormalizationConfig::default(), &mut ren)
                .unwrap()
        })
    });
    g.bench_function("mls_interpolate", |b| {
        b.iter(|| ops.mls_interpolate(vol, &f, &vel, 1e-3, &mut fits).unwrap())
    });
    g.bench_function("diffusion_molteni", |b| {
        b.iter(|| {
            ops.density_diffusion(DensityDiffusion::Molteni, 0.1, 20.0, vol, &rho, &mut s)
                .unwrap()
        })
    });
    g.bench_function("diffusion_fourtakas", |b| {
        b.iter(|| {
            ops.density_diffusion(
                DensityDiffusion::Fourtakas { hydro, up },
                0.1,
                20.0,
                vol,
                &rho,
                &mut s,
            )
            .unwrap()
        })
    });
    g.bench_function("fickian_shift", |b| {
        b.iter(|| {
            ops.fickian_shift(
                &FickianShift::new(2.0, 1e-4),
                vol,
                &kind,
                &rho,
                &vel,
                &mut shifts,
            )
            .unwrap()
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_dim::<2>(c);
    bench_dim::<3>(c);
}

criterion_group!(operators, benches);
criterion_main!(operators);
