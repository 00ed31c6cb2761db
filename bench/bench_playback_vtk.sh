#!/usr/bin/env bash
# bench/bench_playback_vtk.sh - playing a time series end to end: `trex play
# STORE -o DIR` against a plain VTK loop per step (vtkImageReader2 reads
# the step's raw file, vtkFixedPointVolumeRayCastMapper renders it,
# vtkPNGWriter writes the frame: bench/vtk_render.py loop), same steps,
# view, transfer function, image size, sample distance and thread count,
# page cache dropped before every run (cold, as a first look at a series
# is), start-up included (both timed from outside, command to exit);
# runs alternate (trex, VTK, trex, VTK, ...).  Prints every run, the
# medians, VTK / trex and the target (issue 16: >= 10).
#
# See bench/README.md.  Needs what bench_render_vtk.sh needs (python3 with
# VTK 9 and numpy, xvfb-run; installed when missing and run as root,
# unless --no-install), and root to drop the page cache (else the runs
# are warm, and it says so).  Not run by the CI.
set -euo pipefail
ARGS=("$@")

usage() {
    cat <<'EOF'
usage: bench/bench_playback_vtk.sh [--dir DIR] [--dims N] [--steps T] [--tf FILE]
                                   [--eye X,Y,Z] [--up X,Y,Z] [--size WxH] [--step D]
                                   [--threads N] [--pairs P] [--trex PATH] [--python PY]
                                   [--no-install] [--keep]

  --dims N        N^3 voxels of the generated rt store, 8-bit (default 512)
  --steps T       time steps (default 8)
  --tf FILE       transfer function (default <repo>/data/rt.tf)
  --eye X,Y,Z     eye (default 420,-330,300), looking at the volume's centre
  --up X,Y,Z      up (default 0,0,1)
  --size WxH      image size (default 512x512)
  --step D        sample distance, world units (default 0.5)
  --threads N     threads for both (default 2)
  --pairs P       trex/VTK pairs of runs (default 3)
  --trex PATH     the trex binary (default <repo>/build/trex)
  --python PY     python with vtk and numpy (default: $PYTHON, else the
                  first of /usr/bin/python3, python3 that has both)
EOF
}

REPO=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=common.sh
. "$REPO/bench/common.sh"
die() { echo "bench_playback_vtk: $*" >&2; exit 1; }
DIMS=512 STEPS=8 TF="$REPO/data/rt.tf" EYE=420,-330,300 UP=0,0,1 SIZE=512x512 STEP=0.5
THREADS=2 PAIRS=3 TREX="$REPO/build/trex" PY=${PYTHON:-} INSTALL=1 KEEP=0 PARENT=""
while [ $# -gt 0 ]; do
    case $1 in
        --dir) PARENT=$2; shift 2 ;;
        --dims) DIMS=$2; shift 2 ;;
        --steps) STEPS=$2; shift 2 ;;
        --tf) TF=$2; shift 2 ;;
        --eye) EYE=$2; shift 2 ;;
        --up) UP=$2; shift 2 ;;
        --size) SIZE=$2; shift 2 ;;
        --step) STEP=$2; shift 2 ;;
        --threads) THREADS=$2; shift 2 ;;
        --pairs) PAIRS=$2; shift 2 ;;
        --trex) TREX=$2; shift 2 ;;
        --python) PY=$2; shift 2 ;;
        --no-install) INSTALL=0; shift ;;
        --keep) KEEP=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown argument: $1" ;;
    esac
done
isint "$DIMS" && isint "$STEPS" && isint "$THREADS" && isint "$PAIRS" || die "bad number"
istriple "$EYE" && istriple "$UP" || die "--eye/--up: expected X,Y,Z"
case "$SIZE" in *[0-9]x[0-9]*) ;; *) die "--size: expected WxH" ;; esac
[ -r "$TF" ] || die "no transfer function at $TF"
TF=$(cd "$(dirname "$TF")" && pwd)/$(basename "$TF")
[ -x "$TREX" ] || die "no trex binary at $TREX"
VTKPY="$REPO/bench/vtk_render.py"
MISSING=()
PKGS=()
bench_need_vtk bench_playback_vtk # sets PY

bench_workdir trex-playback-vtk
cp -- "$TREX" "$W/trex"
TREX_SRC=$TREX
TREX="$W/trex"
# one X server for the whole run, started before any timing (its start is
# not VTK's cost); stopped on exit (bench_on_exit, from bench_cleanup)
XPID=""
for d in $(seq 99 140); do
    [ -e "/tmp/.X$d-lock" ] && continue
    Xvfb ":$d" -screen 0 1280x1024x24 -nolisten tcp > "$W/xvfb.log" 2>&1 &
    XPID=$!
    export DISPLAY=":$d"
    break
done
[ -n "$XPID" ] || die "no free X display for Xvfb"
bench_on_exit() { [ -z "$XPID" ] || kill "$XPID" 2> /dev/null || true; }
for _ in $(seq 50); do [ -e "/tmp/.X11-unix/X${DISPLAY#:}" ] && break; sleep 0.1; done
COLD=1
drop() { bench_drop_caches || COLD=0; }
now() { date +%s.%N; }

echo "== machine"
bench_machine
bench_disk "$W"
echo "trex        $TREX_SRC: $("$TREX" --version 2>&1 | head -n 1)$(git -C "$REPO" rev-parse --short HEAD 2>/dev/null | sed 's/^/, repository HEAD /' || true)"
echo "python      $PY: $("$PY" -c 'import sys, vtkmodules.vtkCommonCore as c; print("Python %s, VTK %s" % (sys.version.split()[0], c.vtkVersion.GetVTKVersion()))')"

echo
echo "== setup (not measured)"
"$TREX" gen rt -o "$W/rt.trex" --dims "$DIMS" --steps "$STEPS" --bits 8 > /dev/null
"$TREX" info "$W/rt.trex" --json > "$W/info.json"
MAP=$(jeval "$W/info.json" 'repr(float(d["map"]["min"])) + "," + repr(float(d["map"]["max"]))')
CENTRE=$(jeval "$W/info.json" '",".join(repr(o + (n - 1) * s / 2) for o, n, s in zip(d["origin"], d["dims"], d["spacing"]))')
RAWS=()
for ((s = 0; s < STEPS; s++)); do
    "$TREX" export "$W/rt.trex" -t "$s" --type u8 -o "$W/step$s.raw" > /dev/null
    RAWS+=("$W/step$s.raw")
done
echo "store       trex gen rt --dims $DIMS --steps $STEPS --bits 8; each step also exported raw (u8) for VTK"
echo "view        eye $EYE, at $CENTRE, up $UP, vertical view angle 30, $SIZE; sample distance $STEP," \
     "opacity unit 1, $THREADS threads each; $TF"
TREX_ARGS=(play "$W/rt.trex" --tf "$TF" --eye "$EYE" --up "$UP" --size "$SIZE" --step "$STEP"
           --threads "$THREADS" -q)
VTK_ARGS=(loop "${RAWS[@]}" --type u8 --dims "$DIMS,$DIMS,$DIMS" --map "$MAP" --tf "$TF"
          --eye "$EYE" --at "$CENTRE" --up "$UP" --fov 30 --size "$SIZE" --step "$STEP"
          --threads "$THREADS")

echo
echo "== runs (seconds from the command to its exit, $STEPS frames written as PNG each)"
: > "$W/trex.s"
: > "$W/vtk.s"
for ((r = 1; r <= PAIRS; r++)); do
    rm -rf -- "$W/trex.out"
    drop
    t0=$(now)
    "$TREX" "${TREX_ARGS[@]}" -o "$W/trex.out" > "$W/trex.log" 2>&1 || { cat "$W/trex.log" >&2; die "trex play failed"; }
    t1=$(now)
    [ "$(find "$W/trex.out" -name 'frame_*.png' | wc -l)" = "$STEPS" ] || die "trex play wrote the wrong number of frames"
    awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f\n", b - a }' >> "$W/trex.s"
    rm -rf -- "$W/vtk.out"
    drop
    t0=$(now)
    "$PY" "$VTKPY" "${VTK_ARGS[@]}" --outdir "$W/vtk.out" > "$W/vtk.log" 2>&1 ||
        { cat "$W/vtk.log" >&2; die "the VTK loop failed"; }
    t1=$(now)
    [ "$(find "$W/vtk.out" -name 'frame_*.png' | wc -l)" = "$STEPS" ] || die "the VTK loop wrote the wrong number of frames"
    awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f\n", b - a }' >> "$W/vtk.s"
    printf 'pair %d  trex play -o DIR %8.3f s   VTK loop %8.3f s   VTK / trex %.2f\n' "$r" \
        "$(tail -n 1 "$W/trex.s")" "$(tail -n 1 "$W/vtk.s")" \
        "$(calc '%.4f' "$(tail -n 1 "$W/vtk.s") / $(tail -n 1 "$W/trex.s")")"
done
[ "$COLD" = 1 ] || echo "note        not root: the page cache was not dropped, the runs are warm"

LAST=$(printf 'frame_%06d.png' $((STEPS - 1)))
echo "same image  the last frames, VTK's against trex's: $("$PY" "$VTKPY" compare "$W/trex.out/$LAST" \
    "vtk=$W/vtk.out/$LAST" | tail -n 1 | sed -e 's/^ *//' -e 's/vs reference/vs trex/')"

echo
echo "== summary (medians over $PAIRS pairs)"
T=$(med "$W/trex.s")
V=$(med "$W/vtk.s")
echo "trex        $(calc '%.3f' "$T") s for $STEPS frames ($(calc '%.2f' "$STEPS / $T") frames/s, start-up included)"
echo "VTK loop    $(calc '%.3f' "$V") s for $STEPS frames ($(calc '%.2f' "$STEPS / $V") frames/s, start-up included, on an X server started before the runs)"
R=$(calc '%.3f' "$V / $T")
echo "ratio       VTK / trex = $R"
echo "target: trex plays >= 10x a VTK loop per step, cold, start-up included ($R): $(awk -v r="$R" 'BEGIN { print (r >= 10) ? "PASS" : "MISS" }')"
