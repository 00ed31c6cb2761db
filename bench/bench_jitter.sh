#!/usr/bin/env bash
# bench/bench_jitter.sh - does sample jitter (--jitter) lower the error
# against the float64 reference?  `trex accuracy` of the same view with
# --no-jitter and --jitter, on every `trex gen` kind and on a real scan
# (the anatomical MRI nibabel ships, when it is installed), at the default
# sample distance (half a voxel) and at 2 voxels; prints the machine, each
# RMSE and the ratio jitter / none (below 1: jitter helps).  issue 14 asks
# for jitter on by default only if it lowers the error at the default step.
set -euo pipefail

usage() {
    cat <<'EOT'
usage: bench/bench_jitter.sh [--size N] [--px P]
  --size N   N^3 voxels for the gen kinds (default 96)
  --px P     P x P pixels (default 128)
EOT
}
die() { echo "bench_jitter: $*" >&2; exit 1; }
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
N=96 PX=128
while [ $# -gt 0 ]; do
    case "$1" in
        --size) N=$2; shift 2 ;;
        --px) PX=$2; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; exit 2 ;;
    esac
done
isint "$N" && isint "$PX" || die "--size and --px take positive integers"
TREX=$REPO/build/trex
[ -x "$TREX" ] || die "build trex first ($TREX)"
bench_workdir jitter
bench_machine
PY=/usr/bin/python3
# a sharp tent in the middle of the range: thin shells of opacity, where
# view-aligned sampling shows rings
cases=()
for kind in rt shell ramp box extreme; do
    "$TREX" gen "$kind" -o "$W/$kind" --dims "$N" --steps 1 > /dev/null
    cases+=("$kind|$W/$kind|")
    [ "$kind" = box ] || cases+=("$kind, tent 0.5,0.1|$W/$kind|--tf viridis --opacity tent:0.5,0.1")
done
MRI=$($PY -c 'import nibabel, os; print(os.path.join(os.path.dirname(nibabel.__file__), "tests", "data", "anatomical.nii"))' 2>/dev/null || true)
if [ -n "$MRI" ] && [ -f "$MRI" ]; then
    "$TREX" convert "$MRI" -o "$W/mri" > /dev/null
    cases+=("anatomical.nii (MRI)|$W/mri|" "anatomical.nii, tent 0.5,0.1|$W/mri|--tf viridis --opacity tent:0.5,0.1")
else
    echo "(no nibabel test data: the real scan is left out)"
fi
printf '%-32s %8s %12s %12s %8s\n' case step/vx "RMSE none" "RMSE jitter" ratio
for c in "${cases[@]}"; do
    IFS='|' read -r name store extra <<< "$c"
    # shellcheck disable=SC2086
    "$TREX" accuracy "$store" -t 0 --size "${PX}x$PX" --runs 1 --json --no-jitter $extra > "$W/a.json"
    # shellcheck disable=SC2086
    "$TREX" accuracy "$store" -t 0 --size "${PX}x$PX" --runs 1 --json --jitter $extra > "$W/b.json"
    $PY - "$name" "$W/a.json" "$W/b.json" <<'EOF'
import json, sys
name, a, b = sys.argv[1], json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
def pick(r, step):
    return [x for x in r["results"] if x["step_voxels"] == step and x["ert"] == 0.99
            and not x["preintegrate"] and x["bits"] == r["results"][0]["bits"]
            and x["renderer"] == "raycast"][0]["rmse"]
for step in (0.5, 2):
    n, j = pick(a, step), pick(b, step)
    print("%-32s %8g %12.4g %12.4g %8.3f" % (name, step, n, j, j / n if n > 0 else float("nan")))
EOF
done
