//! Kernel evaluation throughput: W and F (∇W = −x F) over 1e5 distances, f32 and f64.

// criterion's macros generate undocumented items.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use sph_core::Real;
use sph_kernels::{
    CubicSpline, Gaussian, Kernel, QuinticSpline, ScaledKernel, WendlandC2, WendlandC4,
};

const N: usize = 100_000;

fn bench_kernel<K: Kernel + Default, T: Real>(c: &mut Criterion, ty: &str) {
    let h = T::lit(0.02);
    let k = ScaledKernel::<K, T, 3>::new(h);
    let rs: Vec<T> = (0..N)
        .map(|i| T::lit(K::default().support() * 0.02 * i as f64 / N as f64))
        .collect();
    let mut g = c.benchmark_group(format!("kernel/{}/{ty}", K::default().name()));
    g.throughput(Throughput::Elements(N as u64));
    g.sample_size(20);
    g.bench_function("w", |b| {
        b.iter(|| rs.iter().fold(T::zero(), |a, &r| a + k.w(black_box(r))))
    });
    g.bench_function("w+f", |b| {
        b.iter(|| {
            rs.iter()
                .fold(T::zero(), |a, &r| a + k.w(black_box(r)) + k.f(r))
        })
    });
    g.finish();
}

fn kernels(c: &mut Criterion) {
    bench_kernel::<WendlandC2, f64>(c, "f64");
    bench_kernel::<WendlandC2, f32>(c, "f32");
    bench_kernel::<WendlandC4, f64>(c, "f64");
    bench_kernel::<Gaussian, f64>(c, "f64");
    bench_kernel::<QuinticSpline, f64>(c, "f64");
    bench_kernel::<CubicSpline, f64>(c, "f64");
}

criterion_group!(benches, kernels);
criterion_main!(benches);
