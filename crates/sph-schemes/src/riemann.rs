//! One-dimensional Riemann problems between particle pairs (lecture, "R-SPH variant" and
//! "R-ALE-SPH variants").
//!
//! # Orientation
//!
//! Every pair problem in this crate is posed on the axis
//!
//! n_ij = (x_j − x_i)/|x_j − x_i| = −x_ij/|x_ij|,
//!
//! which points **from i to j** (the opposite of x_ij). Along it particle i lies on the left and
//! particle j on the right, so the left state is i's and the right state is j's:
//!
//! u_L = v_i·n_ij, u_R = v_j·n_ij, p_L = p_i, p_R = p_j, ρ_L = ρ_i, ρ_R = ρ_j.
//!
//! With this orientation u_L − u_R = −v_ij·x_ij/|x_ij| > 0 means the particles approach each
//! other (compression), and u_L − u_R < 0 means they separate. This is the convention of Zhang,
//! Hu & Adams (2017), whose e_ij = −r_ij/r_ij with r_ij = r_i − r_j. Exchanging i and j flips the
//! axis, negates and swaps the normal velocities and swaps the pressures, so u_L − u_R, p* and
//! the vector u* n_ij are unchanged: a solver whose p* is symmetric in this sense makes the R-SPH
//! pair forces antisymmetric (Newton's third law).

use sph_core::{Real, Vector};

/// One side of a pair Riemann problem, projected on the pair axis n_ij (see the
/// [module docs](self) for the orientation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiemannState<T: Real> {
    /// Density ρ.
    pub rho: T,
    /// Velocity component along the pair axis, u = v·n_ij.
    pub u: T,
    /// Pressure p.
    pub p: T,
    /// Speed of sound c.
    pub c: T,
}

/// The interface (star) state of a pair Riemann problem: normal velocity u* (along n_ij) and
/// pressure p*.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InterfaceState<T: Real> {
    /// Interface velocity along n_ij, u*.
    pub u: T,
    /// Interface pressure p*.
    pub p: T,
}

/// An approximate Riemann solver for the interface state (u*, p*) between a left and a right
/// state on the pair axis.
///
/// Implementations must be *mirror symmetric*: solving (L, R) = (j', i') with all normal
/// velocities negated must give the same p* and the negated u*. Then the R-SPH pair forces are
/// antisymmetric and momentum is conserved.
pub trait RiemannSolver<T: Real>: Copy + Send + Sync + std::fmt::Debug {
    /// Short name of the solver (`linearised`, `low-dissipation`, `hllc`).
    fn name(&self) -> &'static str;
    /// The interface state between `left` (particle i) and `right` (particle j).
    fn solve(&self, left: &RiemannState<T>, right: &RiemannState<T>) -> InterfaceState<T>;

    /// The R-ALE-SPH numerical flux g = G_E(Φ_L, Φ_R)·n through a face of normal `n` (from
    /// L = i to R = j) moving with normal speed λ0 (lecture, "R-ALE-SPH variants":
    /// G_E = F_E(Φ_E(λ0)) − v0 ⊗ Φ_E(λ0)).
    ///
    /// The default samples the star region of [`solve`](Self::solve)'s (u*, p*) upwind of the
    /// face: side K = L if u* ≥ λ0, else R, with the acoustic star density
    /// ρ*_K = ρ_K + (p* − p_K)/c_K² and velocity v*_K = v_K + (u* − u_K) n, and returns
    /// mass ρ*_K (u* − λ0) and momentum ρ*_K v*_K (u* − λ0) + p* n. It is consistent (equal
    /// states give F_E·n − λ0 Φ), conservative for a mirror-symmetric solver
    /// (g(R, L; −n, −λ0) = −g(L, R; n, λ0)) and continuous in λ0 (both sides give p* n at
    /// λ0 = u*). At the low Mach numbers of weakly compressible flow λ0 lies between the
    /// acoustic waves, so this is the complete sampled solution. [`Hllc`] overrides it with the
    /// full HLLC flux, acoustic waves included ([`hllc_ale_flux`]).
    #[inline(always)]
    fn ale_flux<const D: usize>(
        &self,
        left: &EulerState<T, D>,
        right: &EulerState<T, D>,
        n: &Vector<T, D>,
        lambda0: T,
    ) -> EulerVector<T, D> {
        let (l, r) = (left.project(n), right.project(n));
        let star = self.solve(&l, &r);
        let (side, k) = if star.u >= lambda0 {
            (left, l)
        } else {
            (right, r)
        };
        let rho = k.rho + (star.p - k.p) / (k.c * k.c);
        let vel = side.vel + n * (star.u - k.u);
        let rate = rho * (star.u - lambda0);
        EulerVector {
            mass: rate,
            momentum: vel * rate + n * star.p,
        }
    }
}

/// The centred interface state u* = (u_L + u_R)/2, p* = (p_L + p_R)/2: no numerical
/// dissipation at all. With it R-SPH is WCSPH with the q = 1 pressure form and R-ALE-SPH with
/// Lagrangian transport conserves energy exactly in the semi-discrete sense, which the property
/// tests use; a simulation needs one of the dissipative solvers (or a viscosity).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CentredRiemann;

impl<T: Real> RiemannSolver<T> for CentredRiemann {
    fn name(&self) -> &'static str {
        "centred"
    }
    #[inline(always)]
    fn solve(&self, l: &RiemannState<T>, r: &RiemannState<T>) -> InterfaceState<T> {
        let half = T::lit(0.5);
        InterfaceState {
            u: half * (l.u + r.u),
            p: half * (l.p + r.p),
        }
    }
}

/// A Riemann solver chosen at run time (scene key `physics.riemann`). The scene driver
/// compiles each scheme once with this type instead of once per solver; the match is one
/// predictable branch per pair, not a trait-object call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyRiemann<T: Real> {
    /// [`LinearisedRiemann`].
    Linearised,
    /// [`LowDissipationRiemann`].
    LowDissipation(LowDissipationRiemann<T>),
    /// [`Hllc`].
    Hllc,
    /// [`CentredRiemann`].
    Centred,
}

impl<T: Real> RiemannSolver<T> for AnyRiemann<T> {
    fn name(&self) -> &'static str {
        match self {
            Self::Linearised => RiemannSolver::<T>::name(&LinearisedRiemann),
            Self::LowDissipation(s) => s.name(),
            Self::Hllc => RiemannSolver::<T>::name(&Hllc),
            Self::Centred => RiemannSolver::<T>::name(&CentredRiemann),
        }
    }
    #[inline(always)]
    fn solve(&self, l: &RiemannState<T>, r: &RiemannState<T>) -> InterfaceState<T> {
        match self {
            Self::Linearised => LinearisedRiemann.solve(l, r),
            Self::LowDissipation(s) => s.solve(l, r),
            Self::Hllc => Hllc.solve(l, r),
            Self::Centred => CentredRiemann.solve(l, r),
        }
    }
    #[inline(always)]
    fn ale_flux<const D: usize>(
        &self,
        left: &EulerState<T, D>,
        right: &EulerState<T, D>,
        n: &Vector<T, D>,
        lambda0: T,
    ) -> EulerVector<T, D> {
        match self {
            Self::Linearised => LinearisedRiemann.ale_flux(left, right, n, lambda0),
            Self::LowDissipation(s) => s.ale_flux(left, right, n, lambda0),
            Self::Hllc => Hllc.ale_flux(left, right, n, lambda0),
            Self::Centred => CentredRiemann.ale_flux(left, right, n, lambda0),
        }
    }
}

/// Arithmetic means ρ̄ = (ρ_L + ρ_R)/2 and c̄ = (c_L + c_R)/2.
#[inline(always)]
fn means<T: Real>(l: &RiemannState<T>, r: &RiemannState<T>) -> (T, T) {
    let half = T::lit(0.5);
    (half * (l.rho + r.rho), half * (l.c + r.c))
}

/// Linearised (acoustic, primitive-variable) Riemann solver, Toro (2009) §9.3:
///
/// u* = (u_L + u_R)/2 + (p_L − p_R)/(2 ρ̄ c̄),
/// p* = (p_L + p_R)/2 + ρ̄ c̄ (u_L − u_R)/2,
///
/// with ρ̄ = (ρ_L + ρ_R)/2 and c̄ = (c_L + c_R)/2. Approaching particles (u_L > u_R) get
/// p* above the mean pressure, and the higher-pressure side pushes the interface towards the
/// other (p_L > p_R ⇒ u* > ū, i.e. towards j). The term ρ̄c̄(u_L − u_R)/2 is the dissipation that
/// replaces artificial viscosity (Monaghan 1997, J. Comput. Phys. 136:298).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearisedRiemann;

impl<T: Real> RiemannSolver<T> for LinearisedRiemann {
    fn name(&self) -> &'static str {
        "linearised"
    }
    #[inline(always)]
    fn solve(&self, l: &RiemannState<T>, r: &RiemannState<T>) -> InterfaceState<T> {
        let half = T::lit(0.5);
        let (rho, c) = means(l, r);
        let z = rho * c;
        InterfaceState {
            u: half * (l.u + r.u) + half * (l.p - r.p) / z,
            p: half * (l.p + r.p) + half * z * (l.u - r.u),
        }
    }
}

/// The low-dissipation Riemann solver of Zhang, Hu & Adams (2017), "A weakly compressible SPH
/// method based on a low-dissipation Riemann solver", J. Comput. Phys. 335:605–620, eq. (11):
///
/// p* = (p_L + p_R)/2 + β ρ̄ (u_L − u_R)/2,  β = min(η max(u_L − u_R, 0), c̄),  η = 3,
/// u* = (u_L + u_R)/2 + (p_L − p_R)/(2 ρ̄ c̄)   (unlimited, as in the linearised solver).
///
/// β has the dimension of a velocity; writing it as c̄ β′ gives the equivalent form
/// p* = p̄ + β′ ρ̄ c̄ (u_L − u_R)/2 with β′ = min(η max(u_L − u_R, 0)/c̄, 1). The limiter removes
/// the dissipation entirely for separating particles (p* = p̄) and keeps the full acoustic
/// dissipation only for strong compression (u_L − u_R ≥ c̄/η). The velocity u*, which enters
/// the continuity equation, keeps its pressure term (it acts like density diffusion). Zhang et
/// al. use the reference sound speed c0 for c̄; here c̄ is the mean of the particles' sound
/// speeds, which is c0 for the linear equation of state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowDissipationRiemann<T: Real> {
    /// The limiter coefficient η (3 in Zhang, Hu & Adams 2017).
    pub eta: T,
}

impl<T: Real> LowDissipationRiemann<T> {
    /// The limiter with coefficient η.
    pub fn new(eta: T) -> Self {
        Self { eta }
    }
}

impl<T: Real> Default for LowDissipationRiemann<T> {
    /// η = 3, the value of Zhang, Hu & Adams (2017).
    fn default() -> Self {
        Self::new(T::lit(3.0))
    }
}

impl<T: Real> RiemannSolver<T> for LowDissipationRiemann<T> {
    fn name(&self) -> &'static str {
        "low-dissipation"
    }
    #[inline(always)]
    fn solve(&self, l: &RiemannState<T>, r: &RiemannState<T>) -> InterfaceState<T> {
        let half = T::lit(0.5);
        let (rho, c) = means(l, r);
        let du = l.u - r.u;
        let beta = (self.eta * du.max(T::zero())).min(c);
        InterfaceState {
            u: half * (l.u + r.u) + half * (l.p - r.p) / (rho * c),
            p: half * (l.p + r.p) + half * beta * rho * du,
        }
    }
}

/// Davis' wave-speed estimates S_L = min(u_L − c_L, u_R − c_R), S_R = max(u_L + c_L, u_R + c_R)
/// (Toro 2009, eq. 10.48), used by the HLLC solvers.
#[inline(always)]
pub fn davis_wave_speeds<T: Real>(l: &RiemannState<T>, r: &RiemannState<T>) -> (T, T) {
    ((l.u - l.c).min(r.u - r.c), (l.u + l.c).max(r.u + r.c))
}

/// Contact speed S* and star pressure p* of the HLLC solver with wave speeds (S_L, S_R),
/// Toro (2009) eqs. (10.37) and (10.42):
///
/// S* = [p_R − p_L + ρ_L u_L (S_L − u_L) − ρ_R u_R (S_R − u_R)] / [ρ_L (S_L − u_L) − ρ_R (S_R − u_R)],
/// p* = ½ [p_L + p_R + ρ_L (S_L − u_L)(S* − u_L) + ρ_R (S_R − u_R)(S* − u_R)].
#[inline(always)]
fn hllc_star<T: Real>(l: &RiemannState<T>, r: &RiemannState<T>, s_l: T, s_r: T) -> (T, T) {
    let ml = l.rho * (s_l - l.u);
    let mr = r.rho * (s_r - r.u);
    let s_star = (r.p - l.p + ml * l.u - mr * r.u) / (ml - mr);
    let p_star = T::lit(0.5) * (l.p + r.p + ml * (s_star - l.u) + mr * (s_star - r.u));
    (s_star, p_star)
}

/// The HLLC solver of Toro, Spruce & Speares (1994) with Davis wave speeds, used as an interface
/// solver: u* = S* (the contact speed) and p* the star pressure (see [`davis_wave_speeds`] and
/// Toro 2009 §10.4). For equal states u* = u and p* = p; for weak waves it agrees with
/// [`LinearisedRiemann`] to first order in the jumps. For the full R-ALE flux use
/// [`hllc_ale_flux`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Hllc;

impl<T: Real> RiemannSolver<T> for Hllc {
    fn name(&self) -> &'static str {
        "hllc"
    }
    #[inline(always)]
    fn solve(&self, l: &RiemannState<T>, r: &RiemannState<T>) -> InterfaceState<T> {
        let (s_l, s_r) = davis_wave_speeds(l, r);
        let (u, p) = hllc_star(l, r, s_l, s_r);
        InterfaceState { u, p }
    }
    #[inline(always)]
    fn ale_flux<const D: usize>(
        &self,
        left: &EulerState<T, D>,
        right: &EulerState<T, D>,
        n: &Vector<T, D>,
        lambda0: T,
    ) -> EulerVector<T, D> {
        hllc_ale_flux(left, right, n, lambda0)
    }
}

/// A vector of the barotropic Euler system's conserved space, Φ = (ρ, ρv), or a flux of it
/// through a surface (mass flux, momentum flux).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerVector<T: Real, const D: usize> {
    /// The mass component (ρ, or a mass flux).
    pub mass: T,
    /// The momentum components (ρv, or a momentum flux).
    pub momentum: Vector<T, D>,
}

impl<T: Real, const D: usize> EulerVector<T, D> {
    /// a·self + b·other, componentwise.
    #[inline(always)]
    pub fn combine(&self, a: T, other: &Self, b: T) -> Self {
        Self {
            mass: a * self.mass + b * other.mass,
            momentum: self.momentum * a + other.momentum * b,
        }
    }
}

/// A full (not projected) primitive state of the barotropic Euler equations, for the R-ALE flux.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerState<T: Real, const D: usize> {
    /// Density ρ.
    pub rho: T,
    /// Velocity v.
    pub vel: Vector<T, D>,
    /// Pressure p.
    pub p: T,
    /// Speed of sound c.
    pub c: T,
}

impl<T: Real, const D: usize> EulerState<T, D> {
    /// The conserved vector Φ = (ρ, ρv).
    #[inline(always)]
    pub fn conserved(&self) -> EulerVector<T, D> {
        EulerVector {
            mass: self.rho,
            momentum: self.vel * self.rho,
        }
    }

    /// The state projected on the axis `n`.
    #[inline(always)]
    pub fn project(&self, n: &Vector<T, D>) -> RiemannState<T> {
        RiemannState {
            rho: self.rho,
            u: self.vel.dot(n),
            p: self.p,
            c: self.c,
        }
    }
}

/// The Euler flux through a surface of unit normal `n`, F_E(Φ)·n = (ρ v·n, ρ v (v·n) + p n)
/// (lecture, "R-ALE-SPH variants": the columns 𝐆_E^α with v0 = 0).
#[inline(always)]
pub fn euler_flux<T: Real, const D: usize>(
    s: &EulerState<T, D>,
    n: &Vector<T, D>,
) -> EulerVector<T, D> {
    let un = s.vel.dot(n);
    EulerVector {
        mass: s.rho * un,
        momentum: s.vel * (s.rho * un) + n * s.p,
    }
}

/// The moving-interface HLLC flux of the R-ALE-SPH scheme (lecture, "R-ALE-SPH variants"):
///
/// G_E(Φ_i, Φ_j)·n = F_E(Φ_E(λ0))·n − λ0 Φ_E(λ0),  λ0 = v0(x̄_ij)·n,
///
/// where Φ_E(λ0) is the HLLC solution of the Riemann problem (L = i, R = j, axis `n` from i to
/// j) sampled on the ray x/t = λ0, and its flux is the HLLC flux (Toro 2009 §10.4; for moving
/// faces e.g. Luo, Baum & Löhner 2004, J. Comput. Phys. 194:304):
///
/// - λ0 ≤ S_L: F_L − λ0 Φ_L;
/// - S_L < λ0 ≤ S*: F*_L − λ0 Φ*_L;
/// - S* < λ0 < S_R: F*_R − λ0 Φ*_R;
/// - S_R ≤ λ0: F_R − λ0 Φ_R,
///
/// with F_K = F_E(Φ_K)·n, the star states Φ*_K = ρ_K (S_K − u_K)/(S_K − S*) (1, v_K + (S* − u_K) n)
/// (normal velocity S*, tangential velocity of side K) and the Rankine–Hugoniot star fluxes
/// F*_K = F_K + S_K (Φ*_K − Φ_K). Wave speeds are Davis' ([`davis_wave_speeds`]), S* as in
/// [`Hllc`]. Only the normal flux is returned because it is contracted with ∇_iW_ij ∥ n.
///
/// Properties: consistency G(Φ, Φ) = F_E(Φ)·n − λ0 Φ; conservation
/// G(Φ_j, Φ_i; −n, −λ0) = −G(Φ_i, Φ_j; n, λ0), so Σ_i Σ_j ω_i ω_j G_ij·∇_iW_ij = 0; the flux is
/// continuous in λ0 (the two star fluxes agree at λ0 = S*).
pub fn hllc_ale_flux<T: Real, const D: usize>(
    left: &EulerState<T, D>,
    right: &EulerState<T, D>,
    n: &Vector<T, D>,
    lambda0: T,
) -> EulerVector<T, D> {
    let (l, r) = (left.project(n), right.project(n));
    let (s_l, s_r) = davis_wave_speeds(&l, &r);
    let moving =
        |s: &EulerState<T, D>| euler_flux(s, n).combine(T::one(), &s.conserved(), -lambda0);
    if lambda0 <= s_l {
        return moving(left);
    }
    if lambda0 >= s_r {
        return moving(right);
    }
    let (s_star, _) = hllc_star(&l, &r, s_l, s_r);
    let (side, s_k, u_k) = if lambda0 <= s_star {
        (left, s_l, l.u)
    } else {
        (right, s_r, r.u)
    };
    let rho_star = side.rho * (s_k - u_k) / (s_k - s_star);
    let phi = side.conserved();
    let phi_star = EulerVector {
        mass: rho_star,
        momentum: (side.vel + n * (s_star - u_k)) * rho_star,
    };
    // F*_K − λ0 Φ*_K = F_K + S_K (Φ*_K − Φ_K) − λ0 Φ*_K
    euler_flux(side, n)
        .combine(T::one(), &phi_star, s_k - lambda0)
        .combine(T::one(), &phi, -s_k)
}
