// CSR neighbour search over the sorted grid. count: candidates per particle (|d|² ≤ r²_hi);
// write: the candidates in cell-visit order, flagged with BORDER_BIT when |d|² > r²_lo (the
// host decides those with the exact CPU predicate and sorts each row).
@group(0) @binding(0) var<storage, read> pos: array<real>;
@group(0) @binding(1) var<storage, read> gridf: array<real>;
@group(0) @binding(2) var<storage, read> gridu: array<u32>;
@group(0) @binding(3) var<storage, read> start: array<u32>;
@group(0) @binding(4) var<storage, read> order: array<u32>;
@group(0) @binding(5) var<storage, read_write> offsets: array<u32>;
@group(0) @binding(6) var<storage, read_write> indices: array<u32>;

@compute @workgroup_size(WG)
fn count(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    let n = gridu[4];
    if (i >= n) {
        if (i == n) {
            offsets[n] = 0u;
        }
        return;
    }
    let xi = ld_pos(i);
    let c = cell_of(xi);
    let r2_hi = gridf[7];
    var k = 0u;
    for (var t = 0u; t < NCOMB; t = t + 1u) {
        let nc = neighbor_cell(c, t);
        if (nc < 0) {
            continue;
        }
        for (var s = start[nc]; s < start[nc + 1]; s = s + 1u) {
            let j = order[s];
            if (j != i && norm2(min_image(xi - ld_pos(j))) <= r2_hi) {
                k = k + 1u;
            }
        }
    }
    offsets[i] = k;
}

@compute @workgroup_size(WG)
fn write(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= gridu[4]) {
        return;
    }
    let xi = ld_pos(i);
    let c = cell_of(xi);
    let r2_lo = gridf[6];
    let r2_hi = gridf[7];
    let lo = offsets[i];
    let hi = offsets[i + 1u];
    var k = lo;
    for (var t = 0u; t < NCOMB; t = t + 1u) {
        let nc = neighbor_cell(c, t);
        if (nc < 0) {
            continue;
        }
        for (var s = start[nc]; s < start[nc + 1]; s = s + 1u) {
            let j = order[s];
            let r2 = norm2(min_image(xi - ld_pos(j)));
            if (j != i && r2 <= r2_hi && k < hi) {
                indices[k] = j | select(0u, BORDER_BIT, r2 > r2_lo);
                k = k + 1u;
            }
        }
    }
    // The two passes may round a candidate at r²_hi differently (fused or not); such a pair is
    // a margin beyond R², never a neighbour. Pad a short row with i itself, which the host drops.
    for (var e = k; e < hi; e = e + 1u) {
        indices[e] = i | BORDER_BIT;
    }
}
