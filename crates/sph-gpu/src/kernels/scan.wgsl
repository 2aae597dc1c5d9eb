// Exclusive prefix sum of u32, one level: each workgroup scans WG entries in shared memory
// (Hillis–Steele) and writes its total to `sums`; `add_sums` adds the scanned totals back.
@group(0) @binding(0) var<storage, read_write> data: array<u32>;
@group(0) @binding(1) var<storage, read_write> sums: array<u32>;
@group(0) @binding(2) var<storage, read> len: array<u32>;

var<workgroup> tmp: array<u32, WG>;

@compute @workgroup_size(WG)
fn scan_block(@builtin(global_invocation_id) gid: vec3<u32>,
              @builtin(local_invocation_index) li: u32,
              @builtin(workgroup_id) wid: vec3<u32>) {
    let n = len[0];
    let i = gid.x;
    var v = 0u;
    if (i < n) {
        v = data[i];
    }
    tmp[li] = v;
    workgroupBarrier();
    for (var off = 1u; off < WG; off = off * 2u) {
        var a = 0u;
        if (li >= off) {
            a = tmp[li - off];
        }
        workgroupBarrier();
        tmp[li] = tmp[li] + a;
        workgroupBarrier();
    }
    if (i < n) {
        data[i] = tmp[li] - v;
    }
    if (li == WG - 1u) {
        sums[wid.x] = tmp[li];
    }
}

@compute @workgroup_size(WG)
fn add_sums(@builtin(global_invocation_id) gid: vec3<u32>,
            @builtin(workgroup_id) wid: vec3<u32>) {
    let n = len[0];
    let i = gid.x;
    if (i < n) {
        data[i] = data[i] + sums[wid.x];
    }
}
