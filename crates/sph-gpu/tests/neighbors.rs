//! The GPU grid search against the brute-force reference: the conformance cases of
//! `sph-neighbors/tests/conformance.rs` (random clouds, far from the origin, periodic, cell faces
//! and r = R exactly, empty, one particle, coincident, bad input), f32 and f64, 2D and 3D.
//! Agreement is exact: the neighbour sets must be identical.

mod common;

use rand::{rngs::StdRng, Rng, SeedableRng};
use sph_core::{Real, SphError, Vector};
use sph_gpu::{GpuCellList, Precision};
use sph_neighbors::{BruteForce, NeighborList, NeighborSearch, Periodicity};

fn rows(list: &NeighborList) -> Vec<Vec<u32>> {
    (0..list.len())
        .map(|i| list.neighbors(i).to_vec())
        .collect()
}

/// GPU search equals brute force (twice, to exercise reuse); returns the number of pairs, or
/// `None` when skipped.
fn conform<T: Real, const D: usize>(
    pos: &[Vector<T, D>],
    radius: T,
    p: Periodicity<T, D>,
    test: &str,
) -> Option<usize> {
    let precision = if std::mem::size_of::<T>() == 4 {
        Precision::F32
    } else {
        Precision::F64
    };
    let ctx = common::device(precision, test)?;
    let mut reference = NeighborList::new();
    BruteForce::new(radius, p)
        .search(pos, &mut reference)
        .unwrap();
    let mut gpu = GpuCellList::with_context(ctx, radius, p).unwrap();
    let mut list = NeighborList::new();
    for pass in 0..2 {
        gpu.search(pos, &mut list).unwrap();
        let (got, want) = (rows(&list), rows(&reference));
        assert_eq!(got.len(), pos.len());
        if got != want {
            let i = (0..pos.len()).find(|&i| got[i] != want[i]).unwrap();
            panic!(
                "{test} pass {pass}: particle {i} at {:?}: gpu {:?}, brute force {:?}",
                pos[i].as_slice(),
                got[i],
                want[i]
            );
        }
    }
    Some(reference.pair_count())
}

fn cloud<const D: usize>(n: usize, seed: u64, lo: f64, hi: f64) -> Vec<Vector<f64, D>> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| Vector::<f64, D>::from_fn(|_, _| rng.gen_range(lo..hi)))
        .collect()
}

fn to_f32<const D: usize>(v: &[Vector<f64, D>]) -> Vec<Vector<f32, D>> {
    v.iter().map(|x| x.map(|c| c as f32)).collect()
}

#[test]
fn random_clouds() {
    let mut rng = StdRng::seed_from_u64(11);
    for seed in 0..12u64 {
        let n = rng.gen_range(0..2000);
        let r = rng.gen_range(0.02..0.3);
        let none2 = Periodicity::none();
        let none3 = Periodicity::none();
        if conform::<f64, 2>(&cloud::<2>(n, seed, 0.0, 1.0), r, none2, "random 2d f64").is_none() {
            return;
        }
        conform::<f64, 3>(&cloud::<3>(n, seed, 0.0, 1.0), r, none3, "random 3d f64");
        conform::<f32, 2>(
            &to_f32(&cloud::<2>(n, seed, 0.0, 1.0)),
            r as f32,
            Periodicity::none(),
            "random 2d f32",
        );
        conform::<f32, 3>(
            &to_f32(&cloud::<3>(n, seed, -0.5, 1.5)),
            r as f32,
            Periodicity::none(),
            "random 3d f32",
        );
    }
}

#[test]
fn far_from_origin_and_clustered() {
    for seed in 0..4u64 {
        let pos: Vec<Vector<f64, 3>> = cloud::<3>(500, seed, 0.0, 1.0)
            .iter()
            .map(|x| x.add_scalar(1e6))
            .collect();
        if conform::<f64, 3>(&pos, 0.1, Periodicity::none(), "far f64").is_none() {
            return;
        }
        let pos32: Vec<Vector<f32, 2>> = cloud::<2>(500, seed, 0.0, 200.0)
            .iter()
            .map(|x| x.map(|c| (c + 1e6) as f32))
            .collect();
        conform::<f32, 2>(&pos32, 8.0, Periodicity::none(), "far f32");
        // three tight clusters far apart: the grid coarsens instead of allocating ~1e13 cells
        let mut rng = StdRng::seed_from_u64(seed);
        let mut pos = Vec::new();
        for c in [0.0, 3.0e3, -7.0e4] {
            for _ in 0..200 {
                pos.push(Vector::<f64, 3>::from_fn(|k, _| {
                    c * (k as f64 + 1.0) + rng.gen_range(0.0..0.05)
                }));
            }
        }
        conform::<f64, 3>(&pos, 0.01, Periodicity::none(), "clusters");
    }
}

#[test]
fn periodic_clouds() {
    for seed in 0..8u64 {
        let p = Periodicity::new(
            [true, seed % 2 == 0],
            Vector::zeros(),
            Vector::<f64, 2>::new(1.0, 1.0),
        )
        .unwrap();
        // a few particles outside the box: the minimum image must still apply
        if conform::<f64, 2>(
            &cloud::<2>(800, seed, -0.1, 1.1),
            0.02 + 0.05 * seed as f64,
            p,
            "periodic 2d",
        )
        .is_none()
        {
            return;
        }
        let p3 = Periodicity::new(
            [true, false, true],
            Vector::<f32, 3>::zeros(),
            Vector::<f32, 3>::new(1.0, 1.0, 1.0),
        )
        .unwrap();
        conform::<f32, 3>(
            &to_f32(&cloud::<3>(800, seed, 0.0, 1.0)),
            0.05 + 0.03 * seed as f32,
            p3,
            "periodic 3d f32",
        );
    }
    // fewer than three cells per period: each cell visited once, no neighbour twice
    let p2 = Periodicity::new(
        [true, true],
        Vector::zeros(),
        Vector::<f64, 2>::new(0.5, 0.5),
    )
    .unwrap();
    conform::<f64, 2>(
        &cloud::<2>(60, 3, 0.0, 0.5),
        0.2,
        p2,
        "two cells per period",
    );
    // lattice with R = spacing: every node has exactly 4 neighbours, across the edges too
    let (n, dx) = (10usize, 0.125);
    let l = n as f64 * dx;
    let pos: Vec<Vector<f64, 2>> = (0..n * n)
        .map(|k| Vector::<f64, 2>::new((k % n) as f64 * dx, (k / n) as f64 * dx))
        .collect();
    let p = Periodicity::new([true, true], Vector::zeros(), Vector::<f64, 2>::new(l, l)).unwrap();
    assert_eq!(
        conform::<f64, 2>(&pos, dx, p, "periodic lattice"),
        Some(4 * n * n)
    );
}

#[test]
fn cell_faces_and_exact_radius() {
    // spacing exactly R (a power of two): particles on cell faces, neighbours at r = R included
    let dx = 0.125;
    let pos: Vec<Vector<f64, 2>> = (0..144)
        .map(|k| Vector::<f64, 2>::new((k % 12) as f64 * dx, (k / 12) as f64 * dx))
        .collect();
    if conform::<f64, 2>(&pos, dx, Periodicity::none(), "faces f64").is_none() {
        return;
    }
    assert_eq!(
        conform::<f32, 2>(&to_f32(&pos), dx as f32, Periodicity::none(), "faces f32"),
        Some(2 * 2 * 12 * 11)
    );
    // 3-4-5 triangle: distance 1.25 exactly at R = 1.25
    let pos3 = vec![
        Vector::<f64, 3>::new(0.0, 0.0, 0.0),
        Vector::<f64, 3>::new(0.75, 1.0, 0.0),
        Vector::<f64, 3>::new(0.75, 1.0, 1.25),
    ];
    assert_eq!(
        conform::<f64, 3>(&pos3, 1.25, Periodicity::none(), "3-4-5"),
        Some(4)
    );
    assert_eq!(
        conform::<f32, 3>(&to_f32(&pos3), 1.25, Periodicity::none(), "3-4-5 f32"),
        Some(4)
    );
    // a lattice at a non-representable spacing, R = spacing: the pairs at r ≈ R are the ones
    // the margin sends to the host predicate
    let dp = 0.1;
    let pos: Vec<Vector<f64, 3>> = (0..1000)
        .map(|k| {
            Vector::<f64, 3>::new(
                (k % 10) as f64 * dp,
                (k / 10 % 10) as f64 * dp,
                (k / 100) as f64 * dp,
            )
        })
        .collect();
    conform::<f64, 3>(&pos, dp, Periodicity::none(), "lattice 0.1 f64");
    conform::<f32, 3>(
        &to_f32(&pos),
        dp as f32,
        Periodicity::none(),
        "lattice 0.1 f32",
    );
}

#[test]
fn empty_single_coincident() {
    if conform::<f64, 2>(&[], 0.1, Periodicity::none(), "empty").is_none() {
        return;
    }
    assert_eq!(
        conform::<f64, 2>(&[], 0.1, Periodicity::none(), "empty"),
        Some(0)
    );
    assert_eq!(
        conform::<f64, 3>(
            &[Vector::<f64, 3>::new(1.0, 2.0, 3.0)],
            0.1,
            Periodicity::none(),
            "one"
        ),
        Some(0)
    );
    let pos = vec![Vector::<f64, 2>::new(0.3, 0.7); 50];
    assert_eq!(
        conform::<f64, 2>(&pos, 0.1, Periodicity::none(), "coincident"),
        Some(50 * 49)
    );
}

#[test]
fn bad_input_is_an_error_naming_the_particle() {
    let Some(ctx) = common::device(Precision::F64, "bad input") else {
        return;
    };
    let mut pos = cloud::<2>(20, 1, 0.0, 1.0);
    pos[7].y = f64::NAN;
    let mut list = NeighborList::new();
    let mut gpu = GpuCellList::with_context(ctx.clone(), 0.1, Periodicity::none()).unwrap();
    match gpu.search(&pos, &mut list) {
        Err(SphError::NonFinite { index, field, .. }) => {
            assert_eq!((index, field), (7, "position"))
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    pos[7].y = 0.5;
    let mut bad = GpuCellList::with_context(ctx.clone(), 0.0, Periodicity::none()).unwrap();
    assert!(matches!(
        bad.search(&pos, &mut list),
        Err(SphError::InvalidParameter { .. })
    ));
    let pp = Periodicity::new(
        [true, false],
        Vector::zeros(),
        Vector::<f64, 2>::new(1.0, 1.0),
    )
    .unwrap();
    let mut big = GpuCellList::with_context(ctx.clone(), 0.6, pp).unwrap();
    assert!(
        big.search(&pos, &mut list).is_err(),
        "R ≥ L/2 must be rejected"
    );
    // a device of the other precision is refused, not reinterpreted
    assert!(GpuCellList::<f32, 2>::with_context(ctx, 0.1, Periodicity::none()).is_err());
}
