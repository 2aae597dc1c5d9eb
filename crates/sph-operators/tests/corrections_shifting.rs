//! Fallbacks, Fickian shifting and neighbour-visitor conformance.

mod common;

use common::Cloud;
use sph_core::{Matrix, ParticleKind, SphError, Vector};
use sph_kernels::{ScaledKernel, WendlandC2};
use sph_neighbors::{BruteForce, CellLinkedList, ListVisitor, NeighborVisitor, Periodicity};
use sph_operators::{
    FickianShift, MlsMoments, MlsStatus, Operators, Renormalization, RenormalizationConfig, Shift,
    Uniform, TRUNCATED_SUPPORT,
};

#[test]
fn renormalisation_falls_back_to_identity_for_a_particle_row() {
    // a single row of particles: M has rank 1, L must fall back to I and be flagged
    let dx = 0.1;
    let h = 1.3 * dx;
    let mut cloud = Cloud::<2>::lattice(20, dx, 0.0, 0, false, 2.0 * h);
    cloud.pos.truncate(20);
    cloud.rebuild();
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
    // MLS on collinear points: singular moment matrix, Shepard fallback with the exact values
    // of a constant field
    let k = ScaledKernel::<WendlandC2, f64, 2>::new(h);
    let mut acc = MlsMoments::<f64, 2>::default();
    let v = Vector::<f64, 2>::new(0.5, -1.0);
    for j in 1..4 {
        let x_jg = Vector::<f64, 2>::new(j as f64 * dx, 0.0);
        let r = x_jg.norm();
        acc.add(1.0, 2.0, &v, k.w(r), &(x_jg * k.f(r)), &x_jg);
    }
    let fit = acc.fit(1e-3).unwrap();
    assert_eq!(fit.status, MlsStatus::Shepard);
    assert!((fit.rho - 2.0).abs() < 1e-14 && (fit.vel - v).norm() < 1e-14);
    assert_eq!(fit.grad_rho, Vector::<f64, 2>::zeros());
    assert!(MlsMoments::<f64, 2>::default().fit(1e-3).is_none());
}

/// A block of fluid inside `layers` rows of wall particles (kind `Boundary`) on a lattice of
/// spacing dx, cell-centred in [0, n dx)², jittered by `jitter` dx.
fn walled_block(
    n: usize,
    layers: usize,
    jitter: f64,
    seed: u64,
    h: f64,
) -> (Cloud<2>, Vec<ParticleKind>) {
    let dx = 0.1;
    let mut cloud = Cloud::<2>::lattice(n, dx, jitter, seed, false, 2.0 * h);
    let l = layers as f64 * dx;
    let top = n as f64 * dx - l;
    let kind = cloud
        .pos
        .iter()
        .map(|x| {
            if x.x < l || x.y < l || x.x > top || x.y > top {
                ParticleKind::Boundary
            } else {
                ParticleKind::Fluid
            }
        })
        .collect();
    cloud.rebuild();
    (cloud, kind)
}

#[test]
fn fickian_shift_follows_the_concentration_gradient_and_skips_truncated_supports() {
    // a fluid block (no walls) with a free surface on every side, slightly disordered
    let dx = 0.1;
    let h = 1.3 * dx;
    let cloud = Cloud::<2>::lattice(20, dx, 0.1, 5, false, 2.0 * h);
    let ops = cloud.ops::<WendlandC2>(h);
    let np = cloud.pos.len();
    let vol = Uniform(dx * dx);
    let mut kind = vec![ParticleKind::Fluid; np];
    // speeds up to 2 m/s among the fluid; a faster wall particle does not count in U
    let mut vel: Vec<Vector<f64, 2>> = (0..np)
        .map(|i| Vector::<f64, 2>::new(2.0 * (i as f64 / np as f64), 0.0))
        .collect();
    kind[np - 1] = ParticleKind::Boundary;
    vel[np - 1] = Vector::<f64, 2>::new(50.0, 0.0);
    let u_max = sph_operators::max_fluid_speed(&vel, &kind);
    assert_eq!(u_max, vel[np - 2].norm());
    let rho = vec![1000.0; np];
    let params = FickianShift::new(2.0, 1e-3);
    let mut out = vec![Shift::default(); np];
    ops.fickian_shift(&params, vol, &kind, &rho, &vel, &mut out)
        .unwrap();
    let mut grad_c = vec![Vector::zeros(); np];
    ops.concentration_gradient(vol, &mut grad_c).unwrap();
    let mut gamma = vec![0.0; np];
    ops.shepard(vol, &mut gamma).unwrap();
    let scale = 2.0 * h * u_max * 1e-3;
    let (mut shifted, mut skipped) = (0, 0);
    for i in 0..np - 1 {
        if gamma[i] < TRUNCATED_SUPPORT {
            // surface rows: left where they are
            assert_eq!(out[i], Shift::default(), "particle {i} (γ = {})", gamma[i]);
            skipped += 1;
        } else {
            // δx = −A h U Δt ∇C, the same sums as the concentration gradient
            assert_eq!(out[i].dx, grad_c[i] * (-scale), "particle {i}");
            shifted += 1;
        }
        // uniform density: no density correction
        assert_eq!(out[i].drho, 0.0);
    }
    assert_eq!(out[np - 1], Shift::default(), "walls are not shifted");
    assert!(
        shifted > np / 2 && skipped >= 4 * 19,
        "{shifted} shifted, {skipped} skipped"
    );
    // the disordered interior is actually moved
    assert!(out.iter().any(|s| s.dx.norm() > 1e-3 * scale));
}

#[test]
fn fickian_shift_corrects_linear_fields_exactly_and_ignores_wall_values() {
    // fluid inside three wall layers, disordered; linear ρ and v in the fluid, nonsense at the
    // walls: the walls fill the support (no truncation next to them) but stay out of the
    // renormalised gradients, so the Taylor correction is δv = G δx, δρ = ∇ρ·δx to round-off
    let h = 1.3 * 0.1;
    let (cloud, kind) = walled_block(20, 3, 0.05, 11, h);
    let ops = cloud.ops::<WendlandC2>(h);
    let np = cloud.pos.len();
    let grad_rho = Vector::<f64, 2>::new(3.0, -40.0);
    let gm = Matrix::<f64, 2>::new(0.5, -1.0, 2.0, 0.25);
    let wall = |i: usize| kind[i] == ParticleKind::Boundary;
    let rho: Vec<f64> = (0..np)
        .map(|i| {
            if wall(i) {
                1234.0
            } else {
                1000.0 + grad_rho.dot(&cloud.pos[i])
            }
        })
        .collect();
    let vel: Vec<Vector<f64, 2>> = (0..np)
        .map(|i| {
            if wall(i) {
                Vector::<f64, 2>::new(-7.0, 9.0)
            } else {
                Vector::<f64, 2>::new(1.0, 0.5) + gm * cloud.pos[i]
            }
        })
        .collect();
    let mut out = vec![Shift::default(); np];
    ops.fickian_shift(
        &FickianShift::new(2.0, 1e-3),
        Uniform(0.01),
        &kind,
        &rho,
        &vel,
        &mut out,
    )
    .unwrap();
    let mut gamma = vec![0.0; np];
    ops.shepard(Uniform(0.01), &mut gamma).unwrap();
    let fluid_max =
        |f: &dyn Fn(usize) -> f64| (0..np).filter(|&i| !wall(i)).map(f).fold(0.0_f64, f64::max);
    let v_max = fluid_max(&|i| vel[i].norm());
    let rho_max = fluid_max(&|i| rho[i]);
    let mut moved = 0;
    for i in (0..np).filter(|&i| !wall(i)) {
        let s = out[i];
        // the walls complete the support of the first fluid rows (γ ≈ 1 everywhere in the
        // fluid at 5 % disorder): no fluid particle is left out
        assert!(
            gamma[i] >= TRUNCATED_SUPPORT,
            "particle {i}: γ = {}",
            gamma[i]
        );
        assert!(s.dx.norm() > 0.0, "fluid particle {i} not shifted");
        moved += 1;
        // L exact for linear fields: what remains is round-off of the ~20 differences
        // f_j − f_i, each ε|f| against |∇f| dx, amplified by cond(L) ≲ 10: relative to |∇f||δx|,
        // 20 · 10 · ε |f|_max / (|∇f| dx) (|v| ≲ 4 against |G| dx ≈ 0.23; ρ ≈ 10³ against
        // |∇ρ| dx ≈ 4)
        let bound = |f_max: f64, grad: f64| 200.0 * f64::EPSILON * f_max / (grad * 0.1);
        let (gn, rn) = (gm.norm(), grad_rho.norm());
        let (ev, er) = (
            (s.dv - gm * s.dx).norm() / (s.dx.norm() * gn),
            (s.drho - grad_rho.dot(&s.dx)).abs() / (s.dx.norm() * rn),
        );
        assert!(
            ev <= bound(v_max, gn),
            "particle {i}: δv = {:?}, G δx = {:?}",
            s.dv,
            gm * s.dx
        );
        assert!(er <= bound(rho_max, rn), "particle {i}: δρ error {er:e}");
    }
    assert!(moved > 100);
}

#[test]
fn shifting_reduces_disorder() {
    // periodic perturbed lattice: one shift step lowers the spread of the Shepard factor
    let dx = 0.1;
    let h = 1.3 * dx;
    let mut cloud = Cloud::<2>::lattice(20, dx, 0.2, 7, true, 2.0 * h);
    let np = cloud.pos.len();
    let spread = |ops: &Operators<WendlandC2, f64, 2, _>| {
        let mut g = vec![0.0; np];
        ops.shepard(Uniform(dx * dx), &mut g).unwrap();
        let mean = g.iter().sum::<f64>() / np as f64;
        (g.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / np as f64).sqrt()
    };
    let before = spread(&cloud.ops::<WendlandC2>(h));
    // |v| = 1 everywhere, A = 0.5, Δt = h: δx = −h²/2 ∇C (the constant coefficient of Lind et
    // al. 2012)
    let kind = vec![ParticleKind::Fluid; np];
    let vel = vec![Vector::<f64, 2>::new(0.6, 0.8); np];
    let mut out = vec![Shift::default(); np];
    cloud
        .ops::<WendlandC2>(h)
        .fickian_shift(
            &FickianShift::new(0.5, h),
            Uniform(dx * dx),
            &kind,
            &vec![1000.0; np],
            &vel,
            &mut out,
        )
        .unwrap();
    for i in 0..np {
        cloud.pos[i] = cloud.periodicity.wrap(&(cloud.pos[i] + out[i].dx));
        // a uniform velocity needs no correction
        assert!(out[i].dv.norm() < 1e-12);
    }
    cloud.rebuild();
    let after = spread(&cloud.ops::<WendlandC2>(h));
    assert!(after < 0.7 * before, "spread {before:e} -> {after:e}");
}

#[test]
fn every_neighbor_visitor_gives_the_same_results() {
    let dx = 0.1;
    let h = 1.3 * dx;
    let cloud = Cloud::<3>::lattice(8, dx, 0.2, 3, false, 2.0 * h);
    let np = cloud.pos.len();
    let mut cells = CellLinkedList::new(2.0 * h, Periodicity::none());
    cells.rebuild(&cloud.pos).unwrap();
    let mut brute = ListVisitor::new(BruteForce::new(2.0 * h, Periodicity::none()));
    brute.rebuild(&cloud.pos).unwrap();
    let kernel = ScaledKernel::<WendlandC2, f64, 3>::new(h);
    let a = cloud.ops::<WendlandC2>(h);
    let b = Operators::new(kernel, &cells, &cloud.pos);
    let c = Operators::new(kernel, &brute, &cloud.pos);
    let f: Vec<f64> = cloud.pos.iter().map(|x| x.x * x.y + x.z).collect();
    let (mut la, mut lb, mut lc) = (vec![0.0; np], vec![0.0; np], vec![0.0; np]);
    a.laplacian(Uniform(dx.powi(3)), &f, 0.01, &mut la).unwrap();
    b.laplacian(Uniform(dx.powi(3)), &f, 0.01, &mut lb).unwrap();
    c.laplacian(Uniform(dx.powi(3)), &f, 0.01, &mut lc).unwrap();
    for i in 0..np {
        // same pairs; the lists sum in ascending j, the cell list in cell order: equal to
        // round-off
        assert_eq!(la[i], lc[i], "{i}");
        assert!(
            (la[i] - lb[i]).abs() <= 1e-12 * (1.0 + la[i].abs()),
            "{i}: {} vs {}",
            la[i],
            lb[i]
        );
    }
}

#[test]
#[should_panic(expected = "rebuilt for 16 particles but 15 positions")]
fn a_visitor_rebuilt_for_other_positions_is_refused() {
    let cloud = Cloud::<2>::lattice(4, 0.1, 0.0, 0, false, 0.26);
    let _ = Operators::new(
        ScaledKernel::<WendlandC2, f64, 2>::new(0.13),
        &cloud.nbrs,
        &cloud.pos[..15],
    );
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
