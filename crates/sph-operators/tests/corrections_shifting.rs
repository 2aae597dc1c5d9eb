//! Fallbacks, free-surface detection, shifting and neighbourhood conformance.

mod common;

use common::Cloud;
use sph_core::{SphError, Vector};
use sph_kernels::{ScaledKernel, WendlandC2};
use sph_neighbors::{CellLinkedList, Periodicity};
use sph_operators::pair::{MlsAccumulator, MlsConfig, MlsStatus};
use sph_operators::{
    CellNeighborhood, FreeSurfaceDetector, Operators, Renormalization, RenormalizationConfig,
    ShiftParams, SurfaceTreatment, Uniform,
};

#[test]
fn renormalisation_falls_back_to_identity_for_a_particle_row() {
    // a single row of particles: M has rank 1, L must fall back to I and be flagged
    let dx = 0.1;
    let h = 1.3 * dx;
    let mut cloud = Cloud::<2>::lattice(20, dx, 0.0, 0, false, 2.0 * h);
    cloud.pos.truncate(20);
    cloud = {
        let pos = cloud.pos.clone();
        let mut c = Cloud::<2>::lattice(1, dx, 0.0, 0, false, 2.0 * h);
        c.pos = pos;
        let mut list = sph_neighbors::NeighborList::new();
        use sph_neighbors::NeighborSearch;
        CellLinkedList::new(2.0 * h, Periodicity::none())
            .search(&c.pos, &mut list)
            .unwrap();
        c.list = list;
        c
    };
    let ops = cloud.ops::<WendlandC2>(h);
    let mut ren = vec![Renormalization::<f64, 2>::default(); 20];
    ops.renormalization(
        Uniform(dx * dx),
        &RenormalizationConfig::default(),
        &mut ren,
    )
    .unwrap();
    for r in &ren {
        assert!(!r.regular);
        assert_eq!(r.matrix, sph_core::Matrix::<f64, 2>::identity());
        assert!(r.min_eigenvalue.abs() < 1e-12);
    }
    // MLS on collinear points: Shepard fallback
    let mut acc = MlsAccumulator::<f64, 2>::new();
    for k in 0..4 {
        acc.add(&Vector::<f64, 2>::new(k as f64 * dx, 0.0), 1.0, 2.0);
    }
    let fit = acc.solve(&MlsConfig::default());
    assert_eq!(fit.status, MlsStatus::Shepard);
    assert!((fit.value - 2.0).abs() < 1e-14);
    assert_eq!(
        MlsAccumulator::<f64, 2>::new()
            .solve(&MlsConfig::default())
            .status,
        MlsStatus::Empty
    );
}

#[test]
fn free_surface_detection_and_shifting_on_a_block() {
    let dx = 0.1;
    let h = 1.3 * dx;
    let n = 20;
    let cloud = Cloud::<2>::lattice(n, dx, 0.0, 0, false, 2.0 * h);
    let ops = cloud.ops::<WendlandC2>(h);
    let np = cloud.pos.len();
    let vel = vec![Vector::<f64, 2>::zeros(); np];
    let mut dxs = vec![Vector::<f64, 2>::zeros(); np];
    let mut surf = vec![false; np];
    for detector in [
        FreeSurfaceDetector::divergence_default(2),
        FreeSurfaceDetector::Eigenvalue { threshold: 0.75 },
    ] {
        let params = ShiftParams {
            detector,
            ..ShiftParams::lind(2)
        };
        ops.particle_shift(Uniform(dx * dx), &vel, &params, &mut dxs, &mut surf)
            .unwrap();
        for i in 0..np {
            let outer = !cloud.interior(i, 0.6 * dx); // outermost layer
            let deep = cloud.interior(i, 2.0 * h + 0.1 * dx); // full support
            if outer {
                assert!(surf[i], "{detector:?}: outer particle {i} not detected");
            }
            if deep {
                assert!(!surf[i], "{detector:?}: interior particle {i} detected");
                // regular lattice: ∇C = 0 by symmetry, no shift (round-off of 1/h-sized sums)
                assert!(dxs[i].norm() < 1e-12 * h);
            }
            if outer && params.treatment == SurfaceTreatment::SuppressNormal {
                // on a flat face the normal is the face normal: no shift through the surface
                let l = n as f64 * dx;
                let x = cloud.pos[i];
                let corner = (x.x < dx || x.x > l - dx) && (x.y < dx || x.y > l - dx);
                if !corner {
                    let normal_axis = if x.x < dx || x.x > l - dx { 0 } else { 1 };
                    assert!(
                        dxs[i][normal_axis].abs() < 1e-12 * h,
                        "particle {i}: {:?}",
                        dxs[i]
                    );
                }
            }
        }
    }
    // without treatment, surface particles are pulled outwards along −∇C (and capped at 0.2 h)
    let params = ShiftParams {
        detector: FreeSurfaceDetector::None,
        ..ShiftParams::lind(2)
    };
    ops.particle_shift(Uniform(dx * dx), &vel, &params, &mut dxs, &mut surf)
        .unwrap();
    assert!(dxs[0].x < 0.0 && dxs[0].y < 0.0 && dxs[0].norm() <= 0.2 * h * (1.0 + 1e-12));
}

#[test]
fn shifting_reduces_disorder() {
    // periodic perturbed lattice: one shift step lowers the spread of the Shepard factor
    let dx = 0.1;
    let h = 1.3 * dx;
    let cloud = Cloud::<2>::lattice(20, dx, 0.2, 7, true, 2.0 * h);
    let ops = cloud.ops::<WendlandC2>(h);
    let np = cloud.pos.len();
    let spread = |ops: &Operators<WendlandC2, f64, 2, _>| {
        let mut g = vec![0.0; np];
        ops.shepard(Uniform(dx * dx), &mut g).unwrap();
        let mean = g.iter().sum::<f64>() / np as f64;
        (g.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / np as f64).sqrt()
    };
    let before = spread(&ops);
    let mut dxs = vec![Vector::<f64, 2>::zeros(); np];
    let mut surf = vec![false; np];
    let params = ShiftParams {
        detector: FreeSurfaceDetector::None,
        ..ShiftParams::lind(2)
    };
    ops.particle_shift(
        Uniform(dx * dx),
        &vec![Vector::zeros(); np],
        &params,
        &mut dxs,
        &mut surf,
    )
    .unwrap();
    let mut moved = Cloud::<2>::lattice(20, dx, 0.2, 7, true, 2.0 * h);
    for i in 0..np {
        moved.pos[i] = moved.periodicity.wrap(&(moved.pos[i] + dxs[i]));
    }
    let mut list = sph_neighbors::NeighborList::new();
    use sph_neighbors::NeighborSearch;
    CellLinkedList::new(2.0 * h, moved.periodicity)
        .search(&moved.pos, &mut list)
        .unwrap();
    moved.list = list;
    let after = spread(&moved.ops::<WendlandC2>(h));
    assert!(after < 0.7 * before, "spread {before:e} -> {after:e}");
}

#[test]
fn cell_list_and_neighbor_list_give_the_same_results() {
    let dx = 0.1;
    let h = 1.3 * dx;
    let cloud = Cloud::<3>::lattice(8, dx, 0.2, 3, false, 2.0 * h);
    let np = cloud.pos.len();
    let mut cells = CellLinkedList::new(2.0 * h, Periodicity::none());
    cells.build(&cloud.pos).unwrap();
    let a = cloud.ops::<WendlandC2>(h);
    let b = Operators::new(
        ScaledKernel::<WendlandC2, f64, 3>::new(h),
        CellNeighborhood::new(&cells, &cloud.pos),
    );
    let f: Vec<f64> = cloud.pos.iter().map(|x| x.x * x.y + x.z).collect();
    let (mut la, mut lb) = (vec![0.0; np], vec![0.0; np]);
    a.laplacian(Uniform(dx.powi(3)), &f, 0.01, &mut la).unwrap();
    b.laplacian(Uniform(dx.powi(3)), &f, 0.01, &mut lb).unwrap();
    for i in 0..np {
        // same pairs, summed in a different order: equal to round-off
        assert!(
            (la[i] - lb[i]).abs() <= 1e-12 * (1.0 + la[i].abs()),
            "{i}: {} vs {}",
            la[i],
            lb[i]
        );
    }
}

#[test]
fn length_mismatch_is_reported() {
    let cloud = Cloud::<2>::lattice(4, 0.1, 0.0, 0, false, 0.26);
    let ops = cloud.ops::<WendlandC2>(0.13);
    let mut out = vec![0.0; 16];
    let err = ops
        .interpolate(Uniform(0.01), &[1.0; 3], &mut out)
        .unwrap_err();
    assert!(matches!(
        err,
        SphError::LengthMismatch {
            field: "f",
            found: 3,
            expected: 16
        }
    ));
    let err = ops.shepard(&[1.0; 15][..], &mut out).unwrap_err();
    assert!(matches!(err, SphError::LengthMismatch { field: "vol", .. }));
}
