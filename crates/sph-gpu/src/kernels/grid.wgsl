// Counting sort of particles into grid cells (the lecture's linked-list grid, GPU form):
// cell_index: cell of each particle and its rank within the cell (atomic counter);
// (scan of the counts gives the cell start table `start`, with start[ncells] = N);
// scatter: order[start[cell] + rank] = particle;
// sort_cells: each cell's slice of `order` ascending, so the order never depends on atomics.
@group(0) @binding(0) var<storage, read> pos: array<real>;
@group(0) @binding(1) var<storage, read> gridf: array<real>;
@group(0) @binding(2) var<storage, read> gridu: array<u32>;
@group(0) @binding(3) var<storage, read_write> cell: array<u32>;
@group(0) @binding(4) var<storage, read_write> rank: array<u32>;
@group(0) @binding(5) var<storage, read_write> counts: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> order: array<u32>;

@compute @workgroup_size(WG)
fn cell_index(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= gridu[4]) {
        return;
    }
    let c = u32(cell_lin(cell_of(ld_pos(i))));
    cell[i] = c;
    rank[i] = atomicAdd(&counts[c], 1u);
}

@compute @workgroup_size(WG)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= gridu[4]) {
        return;
    }
    let c = cell[i];
    order[atomicLoad(&counts[c]) + rank[i]] = i;
}

@compute @workgroup_size(WG)
fn sort_cells(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    if (c >= gridu[3]) {
        return;
    }
    let lo = atomicLoad(&counts[c]);
    let hi = atomicLoad(&counts[c + 1u]);
    for (var a = lo + 1u; a < hi; a = a + 1u) {
        let v = order[a];
        var b = a;
        while (b > lo && order[b - 1u] > v) {
            order[b] = order[b - 1u];
            b = b - 1u;
        }
        order[b] = v;
    }
}
