//! Neighbour build + full traversal for 1e5 and 1e6 particles in 2D and 3D, cell list vs
//! octree, and the reference the issue sets for the build: `sort_unstable` of as many u32 cell
//! keys, measured in the same run.
//!
//! Particles sit on a lattice of spacing dp perturbed by ±dp/4, searched with R = 2h,
//! h = 1.3 dp (≈ 21 neighbours in 2D, ≈ 57 in 3D), in random order (a solver that sorts by
//! cell would be faster still).

// criterion's macros generate undocumented items.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{rngs::StdRng, seq::SliceRandom, Rng, SeedableRng};
use sph_core::Vector;
use sph_neighbors::{CellLinkedList, NeighborList, NeighborSearch, Octree, Periodicity};
use std::time::Duration;

fn cloud<const D: usize>(n: usize) -> (Vec<Vector<f64, D>>, f64) {
    let side = (n as f64).powf(1.0 / D as f64).round() as usize;
    let dp = 1.0 / side as f64;
    let mut rng = StdRng::seed_from_u64(1);
    let total = side.pow(D as u32);
    let mut pos: Vec<Vector<f64, D>> = (0..total)
        .map(|mut k| {
            Vector::<f64, D>::from_fn(|_, _| {
                let c = k % side;
                k /= side;
                (c as f64 + rng.gen_range(-0.25..0.25)) * dp
            })
        })
        .collect();
    pos.shuffle(&mut rng);
    (pos, 2.0 * 1.3 * dp)
}

fn bench_dim<const D: usize>(c: &mut Criterion, sizes: &[usize]) {
    let mut g = c.benchmark_group(format!("neighbors/{D}d"));
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(4));
    g.warm_up_time(Duration::from_secs(1));
    for &n in sizes {
        let (pos, r) = cloud::<D>(n);
        g.throughput(Throughput::Elements(pos.len() as u64));
        let mut cll = CellLinkedList::new(r, Periodicity::none());
        g.bench_with_input(BenchmarkId::new("cell-list build", n), &pos, |b, pos| {
            b.iter(|| cll.build(black_box(pos)).unwrap())
        });
        // Same number of u32 cell keys, sorted by the standard library (the yardstick).
        let mut rng = StdRng::seed_from_u64(2);
        let keys: Vec<u32> = (0..pos.len())
            .map(|_| rng.gen_range(0..(pos.len() as u32 / 4).max(1)))
            .collect();
        g.bench_with_input(
            BenchmarkId::new("sort_unstable u32 keys", n),
            &keys,
            |b, keys| {
                b.iter_batched_ref(
                    || keys.clone(),
                    |k| k.sort_unstable(),
                    criterion::BatchSize::LargeInput,
                )
            },
        );
        cll.build(&pos).unwrap();
        g.bench_with_input(
            BenchmarkId::new("cell-list traversal", n),
            &pos,
            |b, pos| {
                use rayon::prelude::*;
                b.iter(|| {
                    pos.par_iter()
                        .enumerate()
                        .map(|(i, x)| {
                            let mut cnt = 0usize;
                            cll.for_each_neighbor(x, i, |_, _, _| cnt += 1);
                            cnt
                        })
                        .sum::<usize>()
                })
            },
        );
        let mut list = NeighborList::new();
        g.bench_with_input(
            BenchmarkId::new("cell-list build+CSR", n),
            &pos,
            |b, pos| b.iter(|| cll.search(black_box(pos), &mut list).unwrap()),
        );
        let mut tree = Octree::new(r, Periodicity::none());
        g.bench_with_input(BenchmarkId::new("octree build+CSR", n), &pos, |b, pos| {
            b.iter(|| tree.search(black_box(pos), &mut list).unwrap())
        });
    }
    g.finish();
}

fn neighbors(c: &mut Criterion) {
    bench_dim::<2>(c, &[100_000, 1_000_000]);
    bench_dim::<3>(c, &[100_000, 1_000_000]);
}

criterion_group!(benches, neighbors);
criterion_main!(benches);
