#!/usr/bin/env bash
# Every built-in scene with every scheme (docs/stability.md, "Every built-in scene with every
# scheme"): `sph run SCENE --set scheme=X` as a user types it, and, where the scene refuses the
# scheme, again with the keys the refusal names. One thread per run, two runs at a time, no
# frames; the 3D scenes at a coarser dp (the shipped ones take hours on 2 cores). Prints one
# line per run: name, extra settings, exit code, status, fluid particles, steps, wall time, error.
#
#   cargo build --release && bash docs/scene_scheme_matrix.sh OUT_DIR
set -uo pipefail
out=${1:-out/scene_scheme_matrix}
sph=${SPH:-"$(cd "$(dirname "$0")/.." && pwd)/target/release/sph"}
mkdir -p "$out"

run() { # TAG SCENE SCHEME [SETTINGS...]
    local tag=$1 scene=$2 scheme=$3
    shift 3
    local name=${scene}__${scheme}${tag} sets=(--set output.frame_interval=0 --set "scheme=$scheme")
    for s in "$@"; do sets+=(--set "$s"); done
    local start=$SECONDS
    "$sph" run "$scene" --quiet --threads 1 --out "$out/$name" "${sets[@]}" >"$out/$name.log" 2>&1
    local rc=$?
    python3 - "$name" "$rc" "$((SECONDS - start))" "$out" "$*" <<'PY'
import json, sys
name, rc, wall, out, extra = sys.argv[1:]
try:
    j = json.load(open(f"{out}/{name}/summary.json"))
    st, err, n, steps = j["status"], (j.get("error") or "")[:150], j["fluid_particles"], j["steps"]
except (OSError, ValueError, KeyError):
    st, n, steps = "refused", "", ""
    err = open(f"{out}/{name}.log").read().strip().replace("\n", " ")[-300:]
print(f"{name}\t{extra}\trc={rc}\t{st}\tn={n}\tsteps={steps}\twall={wall}s\t{err}", flush=True)
PY
}
export -f run
export sph out

riemann="time.integrator=symplectic physics.viscosity=none physics.diffusion=none"
{
    for scene in hydrostatic_2d lid_driven_cavity_2d dam_break_2d dam_break_lobovsky_2d \
        dam_break_cylinder_2d channel_inlet_outlet_2d dam_break_3d taylor_green_2d \
        poiseuille_2d couette_2d spheric_test2_3d dam_break_building_3d; do
        extra=""
        case $scene in
            spheric_test2_3d) extra="dp=0.05" ;;
            dam_break_building_3d) extra="dp=0.0255" ;;
        esac
        for scheme in wcsph delta-sph rsph rale-sph; do
            echo "- $scene $scheme${extra:+ $extra}"
        done
    done
    # the refused ones again, with the settings their messages name (the scenes' own
    # [per_scheme.X] tables cover the rest)
    for scene in hydrostatic_2d dam_break_2d dam_break_lobovsky_2d dam_break_cylinder_2d; do
        echo "_fix $scene rsph $riemann"
        echo "_fix $scene rale-sph $riemann"
    done
    echo "_fix spheric_test2_3d rsph dp=0.05 $riemann"
    echo "_fix spheric_test2_3d rale-sph dp=0.05 $riemann"
    echo "_fix channel_inlet_outlet_2d rsph physics.diffusion=none boundary=mdbc"
    echo "_fix channel_inlet_outlet_2d rale-sph physics.diffusion=none boundary=mdbc"
    echo "_fix dam_break_3d delta-sph physics.diffusion=fourtakas"
    echo "_fix dam_break_3d rsph time.integrator=symplectic physics.viscosity=none tank.layers=3"
    echo "_fix dam_break_3d rale-sph time.integrator=symplectic physics.viscosity=none tank.layers=3"
    echo "_fix poiseuille_2d delta-sph physics.diffusion=fourtakas"
    echo "_fix couette_2d delta-sph physics.diffusion=fourtakas"
} | xargs -P 2 -L 1 bash -c 'tag=$0; [ "$tag" = - ] && tag=""; run "$tag" "$@"'
