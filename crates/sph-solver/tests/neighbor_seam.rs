//! The solver's neighbour seam: any `NeighborSearch` behind `ListVisitor` drives the same solver
//! as the cell list, and gives the same trajectory (the pair sums differ only in summation
//! order, so positions agree to round-off growth over the run).

use sph_boundary::Dbc;
use sph_core::ParticleKind;
use sph_kernels::WendlandC2;
use sph_neighbors::{BruteForce, ListVisitor, NeighborVisitor, Octree};
use sph_schemes::{ArtificialViscosity, NoDiffusion, Tait, Wcsph, Q2};
use sph_solver::{build_particles, Scene, Simulation, Solver, SolverParams};

/// WCSPH with artificial viscosity (also the scheme of `distributed`'s hand-built solvers).
pub(crate) type Scheme = Wcsph<f64, 2, Tait<f64>, Q2, ArtificialViscosity<f64>, NoDiffusion>;

/// Dam-break parameters with a fixed Δt = 1e-4 s.
pub(crate) fn params(scene: &Scene) -> SolverParams<f64, 2> {
    SolverParams {
        gravity: sph_core::Vector::<f64, 2>::new(0.0, -9.81),
        gravity_ramp: None,
        cfl: scene.time.cfl,
        integrator: sph_solver::Integrator::Verlet,
        verlet_interval: 40,
        dt_fixed: Some(1e-4),
        density: sph_solver::DensityMode::Continuity,
        periodicity: sph_neighbors::Periodicity::none(),
        resort_interval: 1,
        surface_shepard: 0.0,
        wall_velocity: sph_solver::WallVelocity::Prescribed,
        shifting: 0.0,
        shifting_surface: Default::default(),
        kernel_correction: sph_solver::KernelCorrection::None,
        background_pressure: None,
        pressure_offset: sph_solver::PressureOffset::None,
    }
}

pub(crate) fn scheme(scene: &Scene) -> Scheme {
    Wcsph::new(
        Tait::new(1000.0, scene.c0(), 7, 0.0),
        ArtificialViscosity::new(0.02, 0.0, 0.01),
        NoDiffusion,
        scene.h(),
    )
}

/// Positions by original id after `steps` steps.
fn run<N: NeighborVisitor<f64, 2>>(scene: &Scene, n: N, steps: usize) -> Vec<[f64; 2]> {
    let p = build_particles::<2>(scene).unwrap();
    let mut s = Solver::<f64, 2, WendlandC2, Scheme, N>::with_neighbors(
        p,
        params(scene),
        scheme(scene),
        Dbc,
        n,
    )
    .unwrap();
    for _ in 0..steps {
        s.step().unwrap();
    }
    let h = s.host().unwrap();
    let mut out = vec![[0.0; 2]; h.ids.len()];
    for (k, &id) in h.ids.iter().enumerate() {
        out[id as usize] = [h.particles.pos[k][0], h.particles.pos[k][1]];
    }
    assert!(h.particles.kind.contains(&ParticleKind::Boundary));
    out
}

#[test]
fn octree_and_brute_force_drive_the_solver_like_the_cell_list() {
    let scene = Scene::load("dam_break_2d", &["dp=0.05".into()]).unwrap();
    let steps = 300; // 0.03 s: the column has started to collapse
    let radius = 2.0 * scene.h(); // Wendland C2 support κh
    let reference = run(
        &scene,
        sph_neighbors::CellLinkedList::new(radius, sph_neighbors::Periodicity::none()),
        steps,
    );
    let none = sph_neighbors::Periodicity::none();
    let octree = ListVisitor::new(Octree::new(radius, none));
    let brute = ListVisitor::new(BruteForce::new(radius, none));
    assert_eq!(octree.name(), "octree");
    for (name, x) in [
        ("octree", run(&scene, octree, steps)),
        ("brute-force", run(&scene, brute, steps)),
    ] {
        let moved = reference
            .iter()
            .zip(&x)
            .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
            .fold(0.0, f64::max);
        // Same neighbour sets, same pair terms: only the order of the floating-point sums
        // differs (relative 1e-16 per operation), amplified over 300 steps; 1e-9 m is 2e-8 dp.
        assert!(moved < 1e-9, "{name}: trajectories differ by {moved} m");
    }
}
