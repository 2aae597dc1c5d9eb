//! One conformance suite run against every method: each must return exactly the brute-force
//! neighbour set (issue 2, "sph-neighbors"). The reference is computed here by a plain double
//! loop over the shared predicate, not by `BruteForce`, so the brute-force method is tested too.

use proptest::prelude::*;
use rand::{rngs::StdRng, Rng, SeedableRng};
use sph_core::{Real, SphError, Vector};
use sph_neighbors::{
    BruteForce, CellLinkedList, ListVisitor, NeighborList, NeighborSearch, NeighborVisitor, Octree,
    Periodicity,
};

type V2 = Vector<f64, 2>;
type V3 = Vector<f64, 3>;

fn reference<T: Real, const D: usize>(
    pos: &[Vector<T, D>],
    radius: T,
    p: &Periodicity<T, D>,
) -> Vec<Vec<u32>> {
    (0..pos.len())
        .map(|i| {
            (0..pos.len())
                .filter(|&j| j != i && p.within(&pos[i], &pos[j], radius * radius).is_some())
                .map(|j| j as u32)
                .collect()
        })
        .collect()
}

fn as_rows(list: &NeighborList) -> Vec<Vec<u32>> {
    (0..list.len())
        .map(|i| list.neighbors(i).to_vec())
        .collect()
}

/// Run all three methods and compare with the reference; returns the number of pairs found.
fn conform<T: Real, const D: usize>(
    pos: &[Vector<T, D>],
    radius: T,
    p: Periodicity<T, D>,
) -> usize {
    let expect = reference(pos, radius, &p);
    let mut methods: Vec<Box<dyn NeighborSearch<T, D>>> = vec![
        Box::new(BruteForce::new(radius, p)),
        Box::new(CellLinkedList::new(radius, p)),
        Box::new(Octree::new(radius, p)),
    ];
    let mut list = NeighborList::new();
    for m in methods.iter_mut() {
        m.search(pos, &mut list).unwrap();
        assert_eq!(list.len(), pos.len(), "{}", m.name());
        let got = as_rows(&list);
        if got != expect {
            let i = (0..pos.len()).find(|&i| got[i] != expect[i]).unwrap();
            panic!(
                "{} differs from brute force at particle {i} ({:?}): got {:?}, expected {:?}",
                m.name(),
                pos[i].as_slice(),
                got[i],
                expect[i]
            );
        }
        // Same list twice: the structures are reusable without stale state.
        m.search(pos, &mut list).unwrap();
        assert_eq!(as_rows(&list), expect, "{} second search", m.name());
    }
    expect.iter().map(|r| r.len()).sum()
}

fn random_cloud<const D: usize>(n: usize, seed: u64, lo: f64, hi: f64) -> Vec<Vector<f64, D>> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| Vector::<f64, D>::from_fn(|_, _| rng.gen_range(lo..hi)))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn random_clouds_2d(n in 0usize..400, seed in any::<u64>(), r in 0.02f64..0.3) {
        conform::<f64, 2>(&random_cloud::<2>(n, seed, 0.0, 1.0), r, Periodicity::none());
    }

    #[test]
    fn random_clouds_3d(n in 0usize..400, seed in any::<u64>(), r in 0.05f64..0.4) {
        conform::<f64, 3>(&random_cloud::<3>(n, seed, -1.0, 1.0), r, Periodicity::none());
    }

    #[test]
    fn random_clouds_1d_f32(n in 0usize..300, seed in any::<u64>(), r in 0.001f32..0.2) {
        let pos: Vec<Vector<f32, 1>> = random_cloud::<1>(n, seed, 0.0, 1.0)
            .iter().map(|x| x.map(|c| c as f32)).collect();
        conform::<f32, 1>(&pos, r, Periodicity::none());
    }

    #[test]
    fn periodic_wrap_2d(n in 0usize..300, seed in any::<u64>(), r in 0.02f64..0.45, both in any::<bool>()) {
        let p = Periodicity::new([true, both], V2::new(0.0, 0.0), V2::new(1.0, 1.0)).unwrap();
        // a few particles outside the box too: the minimum image must still apply
        conform::<f64, 2>(&random_cloud::<2>(n, seed, -0.1, 1.1), r, p);
    }

    #[test]
    fn periodic_wrap_3d_f32(n in 0usize..300, seed in any::<u64>(), r in 0.05f32..0.3) {
        let p = Periodicity::new([true, false, true], Vector::<f32, 3>::zeros(), Vector::<f32, 3>::new(1.0, 1.0, 1.0)).unwrap();
        let pos: Vec<Vector<f32, 3>> = random_cloud::<3>(n, seed, 0.0, 1.0)
            .iter().map(|x| x.map(|c| c as f32)).collect();
        conform::<f32, 3>(&pos, r, p);
    }

    #[test]
    fn far_from_origin(n in 1usize..300, seed in any::<u64>(), r in 0.05f64..0.3) {
        let pos: Vec<Vector<f64, 3>> = random_cloud::<3>(n, seed, 0.0, 1.0)
            .iter().map(|x| x.add_scalar(1e6)).collect();
        conform::<f64, 3>(&pos, r, Periodicity::none());
        let pos32: Vec<Vector<f32, 2>> = random_cloud::<2>(n, seed, 0.0, 200.0)
            .iter().map(|x| x.map(|c| (c + 1e6) as f32)).collect();
        conform::<f32, 2>(&pos32, 8.0, Periodicity::none());
    }

    #[test]
    fn strongly_clustered(n in 1usize..200, seed in any::<u64>(), r in 0.001f64..0.05) {
        // Three tight clusters far apart: the dense grid would need ~1e13 cells.
        let mut pos = Vec::new();
        let mut rng = StdRng::seed_from_u64(seed);
        for c in [0.0, 3.0e3, -7.0e4] {
            for _ in 0..n {
                pos.push(Vector::<f64, 3>::from_fn(|k, _| c * (k as f64 + 1.0) + rng.gen_range(0.0..0.05)));
            }
        }
        conform::<f64, 3>(&pos, r, Periodicity::none());
    }

    #[test]
    fn variable_radius_octree(n in 0usize..300, seed in any::<u64>()) {
        let pos = random_cloud::<2>(n, seed, 0.0, 1.0);
        let mut rng = StdRng::seed_from_u64(seed ^ 7);
        let radii: Vec<f64> = (0..n).map(|_| rng.gen_range(0.01..0.2)).collect();
        let p = Periodicity::none();
        let expect: Vec<Vec<u32>> = (0..n).map(|i| (0..n)
            .filter(|&j| j != i && p.within(&pos[i], &pos[j], radii[i] * radii[i]).is_some())
            .map(|j| j as u32).collect()).collect();
        let mut list = NeighborList::new();
        Octree::new(0.1, p).search_variable(&pos, &radii, &mut list).unwrap();
        prop_assert_eq!(as_rows(&list), expect.clone());
        BruteForce::new(0.1, p).search_variable(&pos, &radii, &mut list).unwrap();
        prop_assert_eq!(as_rows(&list), expect);
    }
}

#[test]
fn empty_and_single() {
    assert_eq!(conform::<f64, 2>(&[], 0.1, Periodicity::none()), 0);
    assert_eq!(
        conform::<f64, 3>(&[V3::new(1.0, 2.0, 3.0)], 0.1, Periodicity::none()),
        0
    );
}

#[test]
fn all_coincident() {
    let pos = vec![Vector::<f64, 2>::new(0.3, 0.7); 50];
    // every particle sees the 49 others
    assert_eq!(conform::<f64, 2>(&pos, 0.1, Periodicity::none()), 50 * 49);
}

#[test]
fn particles_on_cell_faces_and_at_the_radius() {
    // Lattice with spacing exactly the radius (a power of two, so all distances are exact):
    // particles lie on cell faces and axis neighbours sit at exactly r = R, which is included.
    let dx = 0.125;
    let mut pos = Vec::new();
    for i in 0..12 {
        for j in 0..12 {
            pos.push(Vector::<f64, 2>::new(i as f64 * dx, j as f64 * dx));
        }
    }
    let pairs = conform::<f64, 2>(&pos, dx, Periodicity::none());
    // interior lattice nodes have exactly 4 neighbours at distance R: count 2·(2·12·11) pairs
    assert_eq!(pairs, 2 * 2 * 12 * 11);
    let mut list = NeighborList::new();
    CellLinkedList::new(dx, Periodicity::none())
        .search(&pos, &mut list)
        .unwrap();
    assert_eq!(list.neighbors(13), &[1, 12, 14, 25]);
    // 3D, diagonal at exactly the radius: (1,1,0)·d with R = √2·d is not exact in floats, so
    // use a 3-4-5 triangle instead: distance 5·0.25 = 1.25 exactly.
    let pos3 = vec![
        Vector::<f64, 3>::new(0.0, 0.0, 0.0),
        V3::new(0.75, 1.0, 0.0),
        V3::new(0.75, 1.0, 1.25),
    ];
    assert_eq!(conform::<f64, 3>(&pos3, 1.25, Periodicity::none()), 4);
}

#[test]
fn periodic_lattice_wraps() {
    // 10 × 10 periodic lattice, R = spacing: every node has exactly 4 neighbours, also at edges.
    let n = 10;
    let dx = 0.125;
    let l = n as f64 * dx;
    let pos: Vec<Vector<f64, 2>> = (0..n * n)
        .map(|k| V2::new((k % n) as f64 * dx, (k / n) as f64 * dx))
        .collect();
    let p = Periodicity::new([true, true], Vector::zeros(), V2::new(l, l)).unwrap();
    assert_eq!(conform::<f64, 2>(&pos, dx, p), 4 * n * n);
    // Few cells per period (n < 3 along an axis) must not count a neighbour twice.
    let p2 = Periodicity::new([true, true], Vector::zeros(), V2::new(0.5, 0.5)).unwrap();
    let small = random_cloud::<2>(60, 3, 0.0, 0.5);
    conform::<f64, 2>(&small, 0.2, p2);
}

#[test]
fn non_finite_positions_are_named() {
    let mut pos = random_cloud::<2>(20, 1, 0.0, 1.0);
    pos[7].y = f64::NAN;
    let p = Periodicity::none();
    let mut list = NeighborList::new();
    let mut methods: Vec<Box<dyn NeighborSearch<f64, 2>>> = vec![
        Box::new(BruteForce::new(0.1, p)),
        Box::new(CellLinkedList::new(0.1, p)),
        Box::new(Octree::new(0.1, p)),
    ];
    for m in methods.iter_mut() {
        match m.search(&pos, &mut list) {
            Err(SphError::NonFinite { index, field, .. }) => {
                assert_eq!((index, field), (7, "position"), "{}", m.name())
            }
            other => panic!("{}: expected NonFinite, got {other:?}", m.name()),
        }
    }
    pos[7].y = f64::INFINITY;
    assert!(CellLinkedList::new(0.1, p).build(&pos).is_err());
    // invalid radius
    pos[7].y = 0.5;
    assert!(matches!(
        CellLinkedList::new(0.0, p).build(&pos),
        Err(SphError::InvalidParameter { .. })
    ));
    assert!(CellLinkedList::new(f64::NAN, p).build(&pos).is_err());
    let pp = Periodicity::new([true, false], Vector::zeros(), V2::new(1.0, 1.0)).unwrap();
    assert!(
        CellLinkedList::new(0.6, pp).build(&pos).is_err(),
        "R ≥ L/2 must be rejected"
    );
}

#[test]
fn sparse_grid_is_used_for_clusters_and_dense_otherwise() {
    let mut cll2 = CellLinkedList::new(0.01, Periodicity::none());
    cll2.build(&random_cloud::<2>(1000, 5, 0.0, 1.0)).unwrap();
    assert!(cll2.is_dense());
    let mut cll = CellLinkedList::new(0.01, Periodicity::none());
    let mut far = random_cloud::<3>(100, 5, 0.0, 0.1);
    far.push(V3::new(1e5, 1e5, 1e5));
    cll.build(&far).unwrap();
    assert!(!cll.is_dense());
}

#[test]
fn probe_queries_match_reference() {
    // for_each_neighbor also serves points that are not particles (probes), also outside the grid
    let pos = random_cloud::<2>(500, 11, 0.0, 1.0);
    let mut cll = CellLinkedList::new(0.1, Periodicity::none());
    cll.build(&pos).unwrap();
    let p = Periodicity::<f64, 2>::none();
    for probe in [
        V2::new(0.5, 0.5),
        V2::new(-0.05, 0.3),
        V2::new(1.08, 1.02),
        V2::new(5.0, 5.0),
    ] {
        let mut got = Vec::new();
        cll.for_each_neighbor(&probe, usize::MAX, |j, _, _| got.push(j));
        got.sort_unstable();
        let expect: Vec<usize> = (0..pos.len())
            .filter(|&j| p.within(&probe, &pos[j], 0.01).is_some())
            .collect();
        assert_eq!(got, expect);
        // the visitor seam's point query (mDBC ghost nodes), for the cell list and a list
        let mut via = Vec::new();
        NeighborVisitor::for_each_near_point(&cll, &probe, |j, _, _| via.push(j));
        via.sort_unstable();
        assert_eq!(via, expect);
        let mut lv = ListVisitor::new(Octree::new(0.1, Periodicity::none()));
        lv.rebuild(&pos).unwrap();
        let mut via = Vec::new();
        lv.for_each_near_point(&probe, |j, _, _| via.push(j));
        assert_eq!(via, expect);
        // both know how many particles they were rebuilt for
        assert_eq!(lv.particle_count(), Some(pos.len()));
        assert_eq!(NeighborVisitor::particle_count(&cll), Some(pos.len()));
    }
}

#[test]
fn pairs_after_i_cover_each_pair_once() {
    // for_each_neighbor_after visits exactly the pairs j > i of the reference, before and after
    // the caller permutes its arrays into cell order.
    for periodic in [false, true] {
        let p = if periodic {
            Periodicity::new([true, false], Vector::zeros(), V2::new(1.0, 1.0)).unwrap()
        } else {
            Periodicity::none()
        };
        let mut pos = random_cloud::<2>(400, 9, 0.0, 1.0);
        for round in 0..2 {
            let expect = reference(&pos, 0.08, &p);
            let mut cll = CellLinkedList::new(0.08, p);
            cll.build(&pos).unwrap();
            if round == 1 {
                let order = cll.order().to_vec();
                pos = order.iter().map(|&o| pos[o as usize]).collect();
                cll.mark_permuted();
            }
            let expect = if round == 1 {
                reference(&pos, 0.08, &p)
            } else {
                expect
            };
            for i in 0..pos.len() {
                let mut got = Vec::new();
                cll.for_each_neighbor_after(&pos[i], i, |j, _, _| got.push(j as u32));
                got.sort_unstable();
                let want: Vec<u32> = expect[i]
                    .iter()
                    .copied()
                    .filter(|&j| j as usize > i)
                    .collect();
                assert_eq!(
                    got, want,
                    "particle {i}, round {round}, periodic {periodic}"
                );
            }
        }
    }
}
