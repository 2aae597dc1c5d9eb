// Permutation into cell order: dst[s] = src[order[s]] for STRIDE values per particle.
@group(0) @binding(0) var<storage, read> order: array<u32>;
@group(0) @binding(1) var<storage, read> src: array<ELEM>;
@group(0) @binding(2) var<storage, read_write> dst: array<ELEM>;
@group(0) @binding(3) var<storage, read> count: array<u32>;

@compute @workgroup_size(WG)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>) {
    let s = gid.x;
    if (s >= count[0]) {
        return;
    }
    let o = order[s];
    for (var k = 0u; k < STRIDE; k = k + 1u) {
        dst[s * STRIDE + k] = src[o * STRIDE + k];
    }
}
