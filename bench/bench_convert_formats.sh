#!/usr/bin/env bash
# bench/bench_convert_formats.sh - `trex convert` of the same series from
# raw files and from one NetCDF-4 file (libnetcdf's default chunking),
# alternating, and the ratio NetCDF / raw speed (issue 13: >= 0.8).
# Prints the machine, each way's median MB/s over the pairs (from convert's
# own summary line), and the median of the pairs' ratios.  The inputs are
# in the page cache for both (the bench measures the reading and
# converting, not the disk); see bench/README.md.
set -euo pipefail

usage() {
    cat <<'EOT'
usage: bench/bench_convert_formats.sh [--size N] [--steps T] [--type u8|i16|f32] [--pairs P]
                                     [--deflate L]
  --size N     N^3 voxels per step (default 512)
  --steps T    time steps (default 8)
  --type T     voxel type (default f32)
  --pairs P    alternating raw/NetCDF pairs (default 3)
  --deflate L  the NetCDF-4 file deflated at level L (default: not compressed)
EOT
}
die() { echo "bench_convert_formats: $*" >&2; exit 1; }
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
N=512 T=8 TYPE=f32 P=3 Z=
while [ $# -gt 0 ]; do
    case "$1" in
        --size) N=$2; shift 2 ;;
        --steps) T=$2; shift 2 ;;
        --type) TYPE=$2; shift 2 ;;
        --pairs) P=$2; shift 2 ;;
        --deflate) Z=$2; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; exit 2 ;;
    esac
done
[ -z "$Z" ] || isint "$Z" || die "--deflate takes a level, 1..9"
isint "$N" && isint "$T" && isint "$P" || die "--size, --steps and --pairs take positive integers"
TREX=$REPO/build/trex RAWTONC=$REPO/build/rawtonc
[ -x "$TREX" ] && [ -x "$RAWTONC" ] || die "build first: cmake --build build (trex and rawtonc)"
bench_workdir convfmt
bench_machine
echo "series: ${N}^3 x $T steps, $TYPE${Z:+; NetCDF-4 deflated at level $Z}"
# the steps: a smooth field plus noise, written by numpy
/usr/bin/python3 - "$W" "$N" "$T" "$TYPE" <<'PY'
import sys, numpy as np
w, n, t, ty = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
dt = {"u8": np.uint8, "i16": np.int16, "f32": np.float32}[ty]
rng = np.random.default_rng(1)
x = np.linspace(0, 6, n, dtype=np.float32)
for s in range(t):
    with open(f"{w}/step{s}.raw", "wb") as f:
        for z in range(n):
            p = np.sin(x[None, :] + 0.3 * s) * np.cos(x[:, None] * 0.7 + z * 0.01)
            p = p + 0.05 * rng.standard_normal((n, n), dtype=np.float32)
            if dt == np.uint8:
                p = (p * 100 + 128).clip(0, 255)
            elif dt == np.int16:
                p = p * 1000
            f.write(p.astype(dt).tobytes())
PY
steps=()
for ((s = 0; s < T; s++)); do steps+=("$W/step$s.raw"); done
"$RAWTONC" -d "$N,$N,$N" -t "$TYPE" ${Z:+-z "$Z"} -o "$W/series.nc" "${steps[@]}"
ls -l "$W/series.nc" | awk '{ printf "NetCDF-4 file: %.1f MB\n", $5 / 1e6 }'
cat "${steps[@]}" "$W/series.nc" > /dev/null # both in the page cache
speed() { # the MB/s of convert's summary line
    sed -n 's/.*read [0-9.]* MB of input (\([0-9.]*\) MB\/s).*/\1/p' "$1"
}
: > "$W/raw.mbs"
: > "$W/nc.mbs"
: > "$W/ratio"
for ((i = 1; i <= P; i++)); do
    "$TREX" convert "${steps[@]}" --dims "$N,$N,$N" --type "$TYPE" -o "$W/r.trex" --force > "$W/r.log"
    "$TREX" convert "$W/series.nc" -o "$W/n.trex" --force > "$W/n.log"
    r=$(speed "$W/r.log") n=$(speed "$W/n.log")
    echo "$r" >> "$W/raw.mbs"
    echo "$n" >> "$W/nc.mbs"
    calc "%.4f\n" "$n / $r" >> "$W/ratio"
    echo "pair $i: raw $r MB/s, NetCDF-4 $n MB/s"
    rm -rf "$W/r.trex" "$W/n.trex"
done
echo "median: raw $(median < "$W/raw.mbs") MB/s, NetCDF-4 $(median < "$W/nc.mbs") MB/s;" \
     "NetCDF / raw $(median < "$W/ratio") (median of $P pairs; target >= 0.8)"
