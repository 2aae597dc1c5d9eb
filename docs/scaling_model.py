# Scaling model of docs/scaling.md: time per step of N particles on P nodes.
import math
def step_time(N, P, D, t_c, cores, w_dp, halo_cost, bytes_halo, coll, lat_a2a, lat_red, bw):
    n = N / P                                   # particles per node (one rank per node, threads inside)
    side = n ** (1.0 / D)                        # subdomain side in dp (cube)
    faces = 2 * D if P > 1 else 0
    # halo: faces x side^(D-1) x width (capped by the neighbours' size)
    halo = min(faces * side ** (D - 1) * w_dp, faces * n) if P > 1 else 0.0
    compute = (n + halo_cost * halo) * t_c / cores
    peers = min(3 ** D - 1, P - 1)               # neighbouring subdomains (faces, edges, corners)
    a2a = coll["a2a"] * (lat_a2a * peers)        # point-to-point: one message per neighbour each
    red = coll["red"] * (lat_red * math.ceil(math.log2(P)) if P > 1 else 0.0)
    data = halo * bytes_halo / bw
    return compute, a2a + red + data, halo / n

def table(N, D, t_c, cores, w_dp, bytes_halo, Ps, weak=False):
    rows = []
    base = None
    for P in Ps:
        NN = N * P if weak else N
        c, m, f = step_time(NN, P, D, t_c, cores, w_dp, 0.3, bytes_halo,
                            {"a2a": 3, "red": 8}, 1.5e-6, 2.0e-6, 12.5e9)
        t = c + m
        if base is None:
            base = t if weak else t * P
        eff = base / t if weak else base / (t * P)
        rows.append((P, NN, c, m, f, eff))
    return rows

for name, D, t_c, w, b in [("2D", 2, 0.37e-6, 3.5, 190.0), ("3D", 3, 2.1e-6, 4.3, 245.0)]:
    print(f"## {name} strong, N = 1e8, 64 cores per node")
    print("| nodes | particles | compute s/step | communication s/step | halo / owned | efficiency |")
    print("|---|---|---|---|---|---|")
    for P, NN, c, m, f, e in table(1e8, D, t_c, 64, w, b, [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024]):
        print(f"| {P} | {NN:.0e} | {c:.3g} | {m:.3g} | {f:.3f} | {e:.2f} |")
    print(f"## {name} weak, 1.5625e6 per node")
    print("| nodes | particles | compute s/step | communication s/step | halo / owned | efficiency |")
    print("|---|---|---|---|---|---|")
    for P, NN, c, m, f, e in table(1.5625e6, D, t_c, 64, w, b, [1, 2, 8, 64, 512, 4096], weak=True):
        print(f"| {P} | {NN:.2e} | {c:.3g} | {m:.3g} | {f:.3f} | {e:.2f} |")
