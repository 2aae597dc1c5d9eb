// Pair physics in gather form: each particle i walks the 3^D cells around it and sums its own
// rates, so no two invocations write the same memory (no atomics). Particles are in cell order,
// so cell c holds particles start[c] .. start[c + 1].
//
// eos: p = B[(ρ/ρ0)^γ − 1] + p0, c = c0 (ρ/ρ0)^((γ−1)/2) (Tait; γ = 1 is the linear law).
// forces, for each neighbour j with |x_ij|² ≤ R², F = F(|x_ij|) (∇_iW = −x_ij F):
//   Dρ_i/Dt += −m_j F (v_ij·x_ij)                         (continuity; fluid–fluid, fluid–wall, wall–fluid)
//   a_i     += m_j P_ij F x_ij                             (fluid i; P_ij of the q-form)
//   a_i     += m_j Π_ij F x_ij, Π_ij = −α c̄ μ_ij + β μ_ij² over ρ̄ when v_ij·x_ij < 0,
//              μ_ij = h v_ij·x_ij / (r² + ε h²)           (artificial viscosity)
//   a_i     += m_j ν (ρ_i + ρ_j)/(ρ_i ρ_j) (−F r²/(r² + ε h²)) v_ij   (laminar viscosity)
//   Dρ_i/Dt += 2 δ h c0 ψ_ij F m_j/ρ_j, ψ_ij = (ρ_j − ρ_i) − K z_ij  (δ-SPH, fluid pairs)
// then gravity for fluid particles; walls have no acceleration. Each workgroup writes its
// largest |a| (fluid), c and |μ_ij| to `partials` for the time step.
@group(0) @binding(0) var<storage, read> pos: array<real>;
@group(0) @binding(1) var<storage, read> vel: array<real>;
@group(0) @binding(2) var<storage, read> rho: array<real>;
@group(0) @binding(3) var<storage, read_write> press: array<real>;
@group(0) @binding(4) var<storage, read_write> sound: array<real>;
@group(0) @binding(5) var<storage, read> mass: array<real>;
@group(0) @binding(6) var<storage, read> kind: array<u32>;
@group(0) @binding(7) var<storage, read> gridf: array<real>;
@group(0) @binding(8) var<storage, read> gridu: array<u32>;
@group(0) @binding(9) var<storage, read> start: array<u32>;
@group(0) @binding(10) var<storage, read> ctrl: array<real>;
@group(0) @binding(11) var<storage, read_write> acc: array<real>;
@group(0) @binding(12) var<storage, read_write> drho: array<real>;
@group(0) @binding(13) var<storage, read_write> partials: array<real>;

var<workgroup> red: array<vec3<real>, WG>;

fn powi(x: real, n: i32) -> real {
    var r = real(1.0);
    for (var k = 0; k < n; k = k + 1) {
        r = r * x;
    }
    return r;
}

@compute @workgroup_size(WG)
fn eos(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= gridu[4]) {
        return;
    }
    let x = rho[i] * INV_RHO0;
    press[i] = EOS_B * (powi(x, GAMMA) - real(1.0)) + P0;
    sound[i] = C0 * sqrt(powi(x, GAMMA - 1));
}

@compute @workgroup_size(WG)
fn forces(@builtin(global_invocation_id) gid: vec3<u32>,
          @builtin(local_invocation_index) li: u32,
          @builtin(workgroup_id) wid: vec3<u32>) {
    let i = gid.x;
    var local = vec3<real>(real(0.0), real(0.0), real(0.0));
    if (i < gridu[4]) {
        let xi = ld_pos(i);
        let vi = ld_vel(i);
        let rhoi = rho[i];
        let pi = press[i];
        let ci = sound[i];
        let fluid_i = kind[i] == KIND_FLUID;
        var a = vecd(real(0.0));
        var d = real(0.0);
        var mu = real(0.0);
        let c = cell_of(xi);
        for (var t = 0u; t < NCOMB; t = t + 1u) {
            let nc = neighbor_cell(c, t);
            if (nc < 0) {
                continue;
            }
            for (var j = start[nc]; j < start[nc + 1]; j = j + 1u) {
                if (j == i) {
                    continue;
                }
                let fluid_j = kind[j] == KIND_FLUID;
                if (!fluid_i && !fluid_j) {
                    continue;
                }
                let x_ij = min_image(xi - ld_pos(j));
                let r2 = norm2(x_ij);
                if (r2 > R2) {
                    continue;
                }
                let f = kernel_f(sqrt(r2));
                let v_ij = vi - ld_vel(j);
                let vx = dotd(v_ij, x_ij);
                let mj = mass[j];
                let rhoj = rho[j];
                d = d - mj * f * vx;
                let mu_ij = H * vx / (r2 + EPS_H2);
                if (VISC == 1u) {
                    mu = max(mu, abs(mu_ij));
                }
                if (!fluid_i) {
                    continue;
                }
                if (DIFFUSION != 0u && fluid_j) {
                    let psi = (rhoj - rhoi) - DIFF_K * dotd(x_ij, UP);
                    d = d + DIFF_COEF * psi * f * mj / rhoj;
                }
                if (DENSITY_ONLY) {
                    continue;
                }
                let pj = press[j];
                var p_ij: real;
                if (PRESSURE_Q == 1u) {
                    p_ij = (pi + pj) / (rhoi * rhoj);
                } else {
                    p_ij = pi / (rhoi * rhoi) + pj / (rhoj * rhoj);
                }
                a = a + x_ij * (mj * p_ij * f);
                if (VISC == 1u && vx < real(0.0)) {
                    let c_bar = real(0.5) * (ci + sound[j]);
                    let rho_bar = real(0.5) * (rhoi + rhoj);
                    let pi_ij = (-ALPHA * c_bar * mu_ij + BETA * mu_ij * mu_ij) / rho_bar;
                    a = a + x_ij * (pi_ij * f) * mj;
                }
                if (VISC == 2u) {
                    let coef = NU * (rhoi + rhoj) / (rhoi * rhoj);
                    let x_grad = -f * r2 / (r2 + EPS_H2);
                    a = a + v_ij * (coef * x_grad) * mj;
                }
            }
        }
        drho[i] = d;
        if (!DENSITY_ONLY) {
            if (fluid_i) {
                var g = vecd(real(0.0));
                for (var k = 0u; k < DIM; k = k + 1u) {
                    g[k] = ctrl[k];
                }
                a = a + g;
                local.x = sqrt(norm2(a));
            } else {
                a = vecd(real(0.0));
            }
            st_acc(i, a);
            local.y = ci;
            local.z = mu;
        }
    }
    red[li] = local;
    workgroupBarrier();
    for (var off = WG / 2u; off > 0u; off = off / 2u) {
        if (li < off) {
            red[li] = max(red[li], red[li + off]);
        }
        workgroupBarrier();
    }
    if (li == 0u && !DENSITY_ONLY) {
        partials[3u * wid.x] = red[0].x;
        partials[3u * wid.x + 1u] = red[0].y;
        partials[3u * wid.x + 2u] = red[0].z;
    }
}
