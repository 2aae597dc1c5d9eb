// Time step and integrators.
// reduce (one workgroup): maxima of the force pass's partials, then
//   Δt = CFL · min(sqrt(h / max|a|), h / (max c + max|μ_ij|), Δt_visc)   (or the fixed Δt).
// verlet: x += v Δt + ½ a Δt²; v = v + a Δt (Euler step) or v^{n−1} + 2 a Δt; same for ρ;
//   walls only ρ, clamped at ρ0 from below (DBC).
// kick_drift / rho_update / kick: kick–drift–kick with ρ drifted by the half-step velocity.
// Every integrator step ends with the state check: non-finite x, v or ρ outside [ρ0/2, 2ρ0]
// records the smallest offending particle id in flags[0].
@group(0) @binding(0) var<storage, read_write> pos: array<real>;
@group(0) @binding(1) var<storage, read_write> vel: array<real>;
@group(0) @binding(2) var<storage, read_write> rho: array<real>;
@group(0) @binding(3) var<storage, read_write> vel_prev: array<real>;
@group(0) @binding(4) var<storage, read_write> rho_prev: array<real>;
@group(0) @binding(5) var<storage, read> acc: array<real>;
@group(0) @binding(6) var<storage, read> drho: array<real>;
@group(0) @binding(7) var<storage, read> kind: array<u32>;
@group(0) @binding(8) var<storage, read> ids: array<u32>;
@group(0) @binding(9) var<storage, read> partials: array<real>;
@group(0) @binding(10) var<storage, read_write> res: array<real>;
@group(0) @binding(11) var<storage, read> cur: array<real>;
@group(0) @binding(12) var<storage, read_write> flags: array<atomic<u32>>;

var<workgroup> red: array<vec3<real>, WG>;

@compute @workgroup_size(WG)
fn reduce(@builtin(local_invocation_index) li: u32) {
    let np = atomicLoad(&flags[3]);
    var m = vec3<real>(real(0.0), real(0.0), real(0.0));
    for (var k = li; k < np; k = k + WG) {
        m = max(m, vec3<real>(partials[3u * k], partials[3u * k + 1u], partials[3u * k + 2u]));
    }
    red[li] = m;
    workgroupBarrier();
    for (var off = WG / 2u; off > 0u; off = off / 2u) {
        if (li < off) {
            red[li] = max(red[li], red[li + off]);
        }
        workgroupBarrier();
    }
    if (li == 0u) {
        let r = red[0];
        var dt = H / (r.y + r.z);
        if (r.x > real(0.0)) {
            dt = min(dt, sqrt(H / r.x));
        }
        if (HAS_DT_LIMIT) {
            dt = min(dt, DT_LIMIT);
        }
        dt = CFL * dt;
        if (DT_FIXED > real(0.0)) {
            dt = DT_FIXED;
        }
        res[0] = dt;
        res[1] = r.x;
        res[2] = r.y;
        res[3] = r.z;
    }
}

fn check(i: u32) {
    let x = ld_pos(i);
    let v = ld_vel(i);
    var ok = rho[i] >= real(0.5) * RHO0 && rho[i] <= real(2.0) * RHO0;
    for (var k = 0u; k < DIM; k = k + 1u) {
        ok = ok && finite(x[k]) && finite(v[k]);
    }
    if (!ok) {
        atomicMin(&flags[0], ids[i]);
    }
}

@compute @workgroup_size(WG)
fn verlet(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= atomicLoad(&flags[2])) {
        return;
    }
    let dt = cur[0];
    let euler = atomicLoad(&flags[1]) != 0u;
    let a = ld_acc(i);
    let d = drho[i];
    let v_old = ld_vel(i);
    let rho_old = rho[i];
    var r: real;
    if (euler) {
        r = rho_old + d * dt;
    } else {
        r = rho_prev[i] + d * (dt + dt);
    }
    if (kind[i] == KIND_FLUID) {
        st_pos(i, ld_pos(i) + v_old * dt + a * (real(0.5) * dt * dt));
        if (euler) {
            st_vel(i, v_old + a * dt);
        } else {
            st_vel(i, ld_vel_prev(i) + a * (dt + dt));
        }
        rho[i] = r;
    } else {
        rho[i] = max(r, RHO0);
    }
    st_vel_prev(i, v_old);
    rho_prev[i] = rho_old;
    check(i);
}

@compute @workgroup_size(WG)
fn kick_drift(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= atomicLoad(&flags[2]) || kind[i] != KIND_FLUID) {
        return;
    }
    let dt = cur[0];
    let v = ld_vel(i) + ld_acc(i) * (real(0.5) * dt);
    st_vel(i, v);
    st_pos(i, ld_pos(i) + v * dt);
}

@compute @workgroup_size(WG)
fn rho_update(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= atomicLoad(&flags[2])) {
        return;
    }
    let r = rho[i] + drho[i] * cur[0];
    if (kind[i] == KIND_FLUID) {
        rho[i] = r;
    } else {
        rho[i] = max(r, RHO0);
    }
}

@compute @workgroup_size(WG)
fn kick(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= atomicLoad(&flags[2])) {
        return;
    }
    if (kind[i] == KIND_FLUID) {
        st_vel(i, ld_vel(i) + ld_acc(i) * (real(0.5) * cur[0]));
    }
    check(i);
}
