#!/usr/bin/env bash
# bench/bench_render_vtk.sh - a trex renderer against a VTK mapper: trex's
# CPU ray caster against vtkFixedPointVolumeRayCastMapper (the default), or
# trex's texture slicer against vtkOpenGLGPUVolumeRayCastMapper on the same
# GL (--renderer slicer --mapper gpu: llvmpipe here); same volume, view,
# transfer function, image size, sample distance and thread count; runs
# alternate (trex, VTK, trex, VTK, ...); ms per frame, the ratio, samples
# (or fragments) per second, and the error of both images against trex's
# float64 reference renderer and against each other; for the ray caster
# also the samples per second its gathers alone allow (bench/gatherprobe).
#
# See bench/README.md.  Needs: bash, awk, coreutils, python3 with VTK 9 and
# numpy, xvfb-run + xauth (Debian: python3-vtk9 python3-numpy xvfb xauth;
# installed when missing and run as root, unless --no-install).  Not run by
# the CI.
set -euo pipefail
ARGS=("$@")

usage() {
    cat <<'EOF'
usage: bench/bench_render_vtk.sh [--dir DIR] [--store STORE] [--dims N] [--steps T]
                                 [-t STEP] [--tf FILE] [--eye X,Y,Z] [--up X,Y,Z]
                                 [--size WxH] [--step D] [--opacity-unit U]
                                 [--threads N] [--pairs P] [--repeat R] [--warmup W]
                                 [--trex PATH] [--python PY] [--max-busy F]
                                 [--renderer NAME] [--mapper fixed|gpu]
                                 [--nifti FILE] [--colin27] [--lp-threads]
                                 [--no-install] [--no-wait] [--keep]

Renders one step of a store with `trex render` and with a VTK mapper
(bench/vtk_render.py, offscreen under xvfb-run), alternating P times; each
run renders a warm-up frame and then R timed frames and reports their
median.  Prints the machine, every run, the medians, the ratio VTK / trex,
samples per second, the error of both frames against `trex render
--reference` and between them, an alignment check, and the targets with
PASS / MISS.

  --dir DIR          parent of the work directory (default $TMPDIR or /tmp)
  --store STORE      render this store (8-bit: u8 codes; 12/16-bit: u16)
                     instead of generating one
  --dims N           N^3 voxels of the generated store (default 256)
  --steps T          time steps of the generated store (default 8)
  -t STEP            step to render (default: the last)
  --tf FILE          transfer function (default: <repo>/data/rt.tf)
  --eye X,Y,Z        eye (default 420,-330,300); looking at the volume's centre
  --up X,Y,Z         up (default 0,0,1)
  --size WxH         image size (default 512x512)
  --step D           sample distance, world units (default 0.5)
  --opacity-unit U   opacity unit distance (default 1)
  --threads N        threads for both renderers (default 2)
  --pairs P          trex/VTK pairs of runs (default 5)
  --repeat R         timed frames per run (default 5)
  --warmup W         untimed VTK frames before them (default 2; trex: 1)
  --trex PATH        the trex binary (default <repo>/build/trex)
  --python PY        python with vtk and numpy (default: $PYTHON, else the
                     first of /usr/bin/python3, python3 that has both)
  --max-busy F       before each pair, wait until the other processes use
                     less than this fraction of all CPUs (default 0.10)
  --renderer NAME    trex's renderer (default raycast; slicer: the GL slicer)
  --mapper M         VTK's: fixed (vtkFixedPointVolumeRayCastMapper, default)
                     or gpu (vtkOpenGLGPUVolumeRayCastMapper, on Xvfb's GL)
  --nifti FILE       render this NIfTI-1 volume (u8/i16/u16), converted to a
                     store with its codes kept, instead of generating one
  --colin27          the anchor of the slicer issue: --nifti MRIcron's ch2
                     (the Colin27 MRI, 181x217x181; Debian mricron-data),
                     --tf data/mri.tf, --eye 400,-250,200, --renderer slicer,
                     --mapper gpu (each may be overridden after it)
  --lp-threads       also time trex at --threads 1 and 2 under LP_NUM_THREADS
                     1 and 2 (llvmpipe's threads; information only)
  --no-install       do not install missing Debian packages (default: as
                     root with apt-get, install them)
  --no-wait          do not wait for an idle machine
  --keep             keep the work directory (store, raw, PNGs, logs)
  -h, --help         this text
EOF
}

die() { echo "bench_render_vtk: $*" >&2; exit 1; }

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
PARENT=""
STORE=""
DIMS=256
STEPS=8
TSTEP=""
TF="$REPO/data/rt.tf"
EYE="420,-330,300"
UP="0,0,1"
SIZE="512x512"
STEP=0.5
UNIT=1
THREADS=2
PAIRS=5
REPEAT=5
WARMUP=2
TREX="$REPO/build/trex"
PY="${PYTHON:-}"
MAXBUSY=0.10
WAIT=1
KEEP=0
RENDERER=raycast
MAPPER=fixed
NIFTI=""
LPM=0
INSTALL=1
COLIN=/usr/share/mricron/templates/ch2.nii.gz

while [ $# -gt 0 ]; do
    case "$1" in
        --dir|--store|--dims|--steps|-t|--tf|--eye|--up|--size|--step|--opacity-unit|--threads|\
        --pairs|--repeat|--warmup|--trex|--python|--max-busy|--renderer|--mapper|--nifti)
            [ $# -ge 2 ] || die "$1 needs a value" ;;
    esac
    case "$1" in
        --dir) PARENT=$2; shift 2 ;;
        --store) STORE=$2; shift 2 ;;
        --dims) DIMS=$2; shift 2 ;;
        --steps) STEPS=$2; shift 2 ;;
        -t) TSTEP=$2; shift 2 ;;
        --tf) TF=$2; shift 2 ;;
        --eye) EYE=$2; shift 2 ;;
        --up) UP=$2; shift 2 ;;
        --size) SIZE=$2; shift 2 ;;
        --step) STEP=$2; shift 2 ;;
        --opacity-unit) UNIT=$2; shift 2 ;;
        --threads) THREADS=$2; shift 2 ;;
        --pairs) PAIRS=$2; shift 2 ;;
        --repeat) REPEAT=$2; shift 2 ;;
        --warmup) WARMUP=$2; shift 2 ;;
        --trex) TREX=$2; shift 2 ;;
        --python) PY=$2; shift 2 ;;
        --max-busy) MAXBUSY=$2; shift 2 ;;
        --renderer) RENDERER=$2; shift 2 ;;
        --mapper) MAPPER=$2; shift 2 ;;
        --nifti) NIFTI=$2; shift 2 ;;
        --colin27) NIFTI=$COLIN; TF="$REPO/data/mri.tf"; EYE="400,-250,200"; UP="0,0,1"
                   RENDERER=slicer; MAPPER=gpu; shift ;;
        --lp-threads) LPM=1; shift ;;
        --no-install) INSTALL=0; shift ;;
        --no-wait) WAIT=0; shift ;;
        --keep) KEEP=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown argument: $1" ;;
    esac
done

isnum() { awk -v v="$1" 'BEGIN { exit !(v ~ /^[0-9]*\.?[0-9]+([eE][-+]?[0-9]+)?$/ && v + 0 > 0) }'; }
isint "$DIMS" || die "--dims must be a positive integer"
isint "$STEPS" || die "--steps must be a positive integer"
isint "$THREADS" || die "--threads must be a positive integer"
isint "$PAIRS" || die "--pairs must be a positive integer"
isint "$REPEAT" || die "--repeat must be a positive integer"
case "$WARMUP" in ''|*[!0-9]*) die "--warmup must be a non-negative integer" ;; esac
[ -z "$TSTEP" ] || case "$TSTEP" in *[!0-9]*) die "-t must be a step number" ;; esac
isnum "$STEP" || die "--step must be a positive number"
isnum "$UNIT" || die "--opacity-unit must be a positive number"
awk -v v="$MAXBUSY" 'BEGIN { exit !(v ~ /^[0-9.]+$/ && v > 0 && v <= 1) }' ||
    die "--max-busy must be in (0, 1]"
istriple "$EYE" || die "--eye: expected X,Y,Z"
istriple "$UP" || die "--up: expected X,Y,Z"
case "$SIZE" in *[0-9]x[0-9]*) ;; *) die "--size: expected WxH" ;; esac
[ -r "$TF" ] || die "no transfer function at $TF"
TF=$(cd "$(dirname "$TF")" && pwd)/$(basename "$TF")
[ -x "$TREX" ] || die "no trex binary at $TREX (build it, or pass --trex PATH)"
TREX=$(cd "$(dirname "$TREX")" && pwd)/$(basename "$TREX")
case "$RENDERER" in raycast|slicer) ;; *) die "--renderer: raycast or slicer" ;; esac
case "$MAPPER" in fixed|gpu) ;; *) die "--mapper: fixed or gpu" ;; esac
[ -z "$STORE" ] || [ -z "$NIFTI" ] || die "--store and --nifti: one or the other"
[ -z "$STORE" ] || [ -d "$STORE" ] || die "no store at $STORE"
[ -z "$STORE" ] || STORE=$(cd "$STORE" && pwd)
VTKPY="$REPO/bench/vtk_render.py"
[ -r "$VTKPY" ] || die "missing $VTKPY"

# ---- prerequisites: say everything that is missing at once ----------------
MISSING=()
PKGS=()
if [ "$NIFTI" = "$COLIN" ] && [ ! -r "$COLIN" ]; then
    MISSING+=("$COLIN (the Colin27 MRI)"); PKGS+=(mricron-data)
fi
bench_need_vtk bench_render_vtk # sets PY

# ---- work directory and cleanup -------------------------------------------
PARENT=${PARENT:-${TMPDIR:-/tmp}}
bench_workdir trex-vtk-bench

# The binary under test is copied first: a rebuild of build/ while the
# benchmark runs would otherwise change it between runs.
TREX_SRC=$TREX
cp -- "$TREX_SRC" "$W/trex"
TREX="$W/trex"

# ---- helpers ----------------------------------------------------------------
STATS_FMT=%.2f # stats: median min max, two decimals
# fraction of all CPUs busy over 2 s (nothing of ours runs meanwhile)
# wait (up to 15 min) until the others use less than MAXBUSY of the CPUs

# ---- machine ----------------------------------------------------------------
echo "== machine"
bench_machine
echo "trex        $TREX_SRC: $("$TREX" --version 2>&1 | head -n 1)$(git -C "$REPO" rev-parse --short HEAD 2>/dev/null | sed 's/^/, repository HEAD /' || true)"
echo "            built $(date -u -r "$TREX_SRC" '+%Y-%m-%d %H:%M:%S UTC'), sha256 $(sha256sum "$TREX" | cut -c1-16) (a copy of it is what runs)"
echo "python      $PY: $("$PY" -c 'import sys, numpy, vtkmodules.vtkCommonCore as c; print("Python %s, numpy %s, VTK %s" % (sys.version.split()[0], numpy.__version__, c.vtkVersion.GetVTKVersion()))')"
echo "display     xvfb-run -a (Xvfb $(dpkg-query -W -f '${Version}' xvfb 2>/dev/null || echo '?')), offscreen render window"
echo "load        $(cut -d" " -f1-3 /proc/loadavg) (1/5/15 min load average at start)"

# ---- data -------------------------------------------------------------------
echo
echo "== setup (not measured)"
if [ -n "$NIFTI" ]; then
    STORE="$W/nifti.trex"
    NI=$("$PY" "$VTKPY" nifti2raw "$NIFTI" "$W/nifti.raw") || die "cannot read $NIFTI"
    read -r _ NDIMS _ NSP _ NTYPE <<< "$NI"
    case "$NTYPE" in u8) NR=0:255 ;; *) NR="" ;; esac
    "$TREX" convert "$W/nifti.raw" --dims "$NDIMS" --type "$NTYPE" --spacing "$NSP" \
        ${NR:+--range "$NR"} -o "$STORE" > "$W/convert.log" 2>&1 ||
        { cat "$W/convert.log" >&2; die "trex convert failed"; }
    rm -f "$W/nifti.raw"
    echo "store       $NIFTI: $NI, converted with its codes kept (trex convert${NR:+ --range $NR})"
elif [ -z "$STORE" ]; then
    STORE="$W/rt.trex"
    t0=$(date +%s.%N)
    "$TREX" gen rt -o "$STORE" --dims "$DIMS" --steps "$STEPS" --bits 8 > "$W/gen.log" 2>&1 ||
        { cat "$W/gen.log" >&2; die "trex gen rt failed"; }
    echo "store       trex gen rt --dims $DIMS --steps $STEPS --bits 8 ($(calc '%.1f' "$(date +%s.%N) - $t0") s)"
else
    echo "store       $STORE (given)"
fi
"$TREX" info "$STORE" --json > "$W/info.json" || die "trex info failed on $STORE"
BITS=$(jeval "$W/info.json" 'd["bits"]')
NSTEPS=$(jeval "$W/info.json" 'd["steps"]')
DIMS3=$(jeval "$W/info.json" '",".join(str(v) for v in d["dims"])')
SPACING=$(jeval "$W/info.json" '",".join(repr(float(v)) for v in d["spacing"])')
ORIGIN=$(jeval "$W/info.json" '",".join(repr(float(v)) for v in d["origin"])')
MAPKIND=$(jeval "$W/info.json" 'd["map"]["kind"]')
MAP=$(jeval "$W/info.json" 'repr(float(d["map"]["min"])) + "," + repr(float(d["map"]["max"]))')
CENTRE=$(jeval "$W/info.json" '",".join(repr(o + (n - 1) * s / 2) for o, n, s in zip(d["origin"], d["dims"], d["spacing"]))')
[ "$MAPKIND" = linear ] ||
    die "the store's value map is $MAPKIND; VTK would interpolate codes, not values: only linear maps compare"
[ -n "$TSTEP" ] || TSTEP=$((NSTEPS - 1))
[ "$TSTEP" -lt "$NSTEPS" ] || die "-t $TSTEP: the store has steps 0..$((NSTEPS - 1))"
QMAX=$(( (1 << BITS) - 1 ))
if [ "$BITS" = 8 ]; then RTYPE=u8; else RTYPE=u16; fi
"$TREX" export "$STORE" -t "$TSTEP" --type "$RTYPE" -o "$W/step.raw" > "$W/export.log" 2>&1 ||
    { cat "$W/export.log" >&2; die "trex export failed"; }
echo "volume      dims $DIMS3, spacing $SPACING, origin $ORIGIN, $BITS-bit codes 0..$QMAX," \
     "value = $(echo "$MAP" | cut -d, -f1) + code / $QMAX * ($(echo "$MAP" | cut -d, -f2) - $(echo "$MAP" | cut -d, -f1)); step $TSTEP exported as raw $RTYPE"
echo "view        eye $EYE, at $CENTRE (the volume's centre, trex's default), up $UP," \
     "vertical view angle 30, $SIZE"
echo "sampling    sample distance $STEP, opacity unit $UNIT, trilinear, unshaded, post-classified," \
     "$THREADS threads each; transfer function $TF (VTK gets its points at code = (x - lo) / (hi - lo) * $QMAX)"
echo "renderers   trex --renderer $RENDERER, VTK --mapper $MAPPER ($([ "$MAPPER" = gpu ] &&
     echo vtkOpenGLGPUVolumeRayCastMapper || echo vtkFixedPointVolumeRayCastMapper)); LP_NUM_THREADS" \
     "${LP_NUM_THREADS:-unset (llvmpipe: one thread per CPU)}"

TREX_REF=(render "$STORE" -t "$TSTEP" --tf "$TF" --eye "$EYE" --up "$UP" --size "$SIZE"
          --step "$STEP" --opacity-unit "$UNIT" --threads "$THREADS")
TREX_VIEW=("${TREX_REF[@]}" --renderer "$RENDERER")
VTK_ARGS=(render "$W/step.raw" --type "$RTYPE" --dims "$DIMS3" --spacing "$SPACING"
          --origin "$ORIGIN" --map "$MAP" --qmax "$QMAX" --tf "$TF" --eye "$EYE"
          --at "$CENTRE" --up "$UP" --fov 30 --size "$SIZE" --step "$STEP"
          --opacity-unit "$UNIT" --threads "$THREADS" --mapper "$MAPPER")
XVFB=(xvfb-run -a -s "-screen 0 1280x1024x24 -nolisten tcp")

t0=$(date +%s.%N)
"$TREX" "${TREX_REF[@]}" --reference -o "$W/ref.png" > "$W/ref.log" 2>&1 ||
    { cat "$W/ref.log" >&2; die "trex render --reference failed"; }
echo "reference   trex render --reference (float64, unbricked, step / 4, no early termination)" \
     "in $(calc '%.1f' "$(date +%s.%N) - $t0") s"

# ---- runs ---------------------------------------------------------------------
run_trex() { # $1 = run number
    "$TREX" "${TREX_VIEW[@]}" --repeat "$REPEAT" -o "$W/trex.png" > "$W/trex.$1.log" 2>&1 ||
        { cat "$W/trex.$1.log" >&2; die "trex render failed"; }
    ! grep -q "instead" "$W/trex.$1.log" ||
        { cat "$W/trex.$1.log" >&2; die "trex could not draw with $RENDERER (above)"; }
    awk '/^repeat / { for (i = 1; i <= NF; i++) {
            if ($i == "median") med = $(i + 1); if ($i == "min") mn = $(i + 1)
            if ($i == "max") mx = $(i + 1); if ($i == "samples/s") sps = $(i - 2) } }
         / M samples; / { for (i = 1; i <= NF; i++) if ($i == "samples;") ns = $(i - 2) }
         END { gsub(",", "", mn); gsub(",", "", mx); print med, mn, mx, sps, ns }' "$W/trex.$1.log"
}
run_vtk() { # $1 = run number
    "${XVFB[@]}" "$PY" "$VTKPY" "${VTK_ARGS[@]}" --warmup "$WARMUP" --repeat "$REPEAT" \
        -o "$W/vtk.png" --json "$W/vtk.$1.json" > "$W/vtk.$1.log" 2>&1 ||
        { cat "$W/vtk.$1.log" >&2; die "VTK render failed (log above)"; }
    jeval "$W/vtk.$1.json" '"%.2f %.2f %.2f %.2f %.2f %d %.0f" % (d["wall_median_ms"], min(d["wall_ms"]), max(d["wall_ms"]), d["draw_median_ms"], d["cpu_over_wall"], d["threads"], d["nominal_samples"])'
}

echo
echo "== runs (each: 1 untimed frame for trex, $WARMUP for VTK, then $REPEAT timed frames; ms per frame)"
echo "   busy = fraction of the CPUs used by other processes in the 2 s before the pair"
: > "$W/trex.ms"; : > "$W/vtk.ms"; : > "$W/vtk.draw"; : > "$W/trex.msps"
for p in $(seq 1 "$PAIRS"); do
    b=$(wait_idle)
    res=$(run_trex "$p")
    read -r tmed tmin tmax tsps tns <<< "$res"
    res=$(run_vtk "$p")
    read -r vmed vmin vmax vdraw vcpu vthr _ <<< "$res"
    echo "$tmed" >> "$W/trex.ms"; echo "$tsps" >> "$W/trex.msps"
    echo "$vmed" >> "$W/vtk.ms"; echo "$vdraw" >> "$W/vtk.draw"
    printf 'pair %d  busy %s  trex  median %8.2f  (min %.2f, max %.2f)  %s M samples/s, %s M samples\n' \
        "$p" "$b" "$tmed" "$tmin" "$tmax" "$tsps" "$tns"
    printf '              VTK   median %8.2f  (min %.2f, max %.2f)  mapper TimeToDraw %.2f, %d threads, CPU/wall %.2f\n' \
        "$vmed" "$vmin" "$vmax" "$vdraw" "$vthr" "$vcpu"
done
echo "load        $(cut -d" " -f1-3 /proc/loadavg) (at the end)"

# ---- accuracy -------------------------------------------------------------------
echo
echo "== accuracy against the float64 reference (8-bit PNGs over black, RGB in [0, 1]; last frame of the last runs)"
"$PY" "$VTKPY" compare "$W/ref.png" "trex=$W/trex.png" "vtk=$W/vtk.png" --json "$W/err.json" |
    sed 's/^/  /'
"$PY" "$VTKPY" compare "$W/trex.png" "vtk=$W/vtk.png" --json "$W/pair.json" |
    sed 's/vs reference/vs trex     /; s/^/  /'
PMAD=$(jeval "$W/pair.json" '"%.5f" % d[0]["mad"]')
PMAD255=$(jeval "$W/pair.json" '"%.2f" % (d[0]["mad"] * 255)')
TRMSE=$(jeval "$W/err.json" '"%.5f" % d[0]["rmse"]')
VRMSE=$(jeval "$W/err.json" '"%.5f" % d[1]["rmse"]')
TMAX=$(jeval "$W/err.json" '"%.4f" % d[0]["max"]')
VMAX=$(jeval "$W/err.json" '"%.4f" % d[1]["max"]')
ALIGNED=$(jeval "$W/err.json" '"yes" if d[0]["aligned"] and d[1]["aligned"] else "NO"')

# ---- summary -----------------------------------------------------------------------
read -r TMED TLO THI < <(stats "$W/trex.ms")
read -r VMED VLO VHI < <(stats "$W/vtk.ms")
read -r VDMED _ _ < <(stats "$W/vtk.draw")
read -r TSPS _ _ < <(stats "$W/trex.msps")
NOM=$(jeval "$W/vtk.1.json" '"%.0f" % d["nominal_samples"]')
RATIO=$(calc '%.2f' "$VMED / $TMED")
RATIO_D=$(calc '%.2f' "$VDMED / $TMED")
echo
echo "== summary (medians over $PAIRS runs of the per-run medians; min .. max of those)"
printf 'trex        %8.2f ms per frame  (%.2f .. %.2f)\n' "$TMED" "$TLO" "$THI"
printf 'VTK         %8.2f ms per frame  (%.2f .. %.2f), Render() wall clock; mapper TimeToDraw %.2f\n' \
    "$VMED" "$VLO" "$VHI" "$VDMED"
echo "ratio       VTK / trex = $RATIO (wall clock), $RATIO_D (VTK's TimeToDraw)"
echo "samples/s   trex $TSPS M samples/s (samples it took, as trex render counts them)"
echo "            nominal: $(calc '%.1f' "$NOM / 1e6") M samples per frame = path length inside the volume / step over all rays" \
     "(no skipping, no early termination; the same for both):"
echo "            trex $(calc '%.1f' "$NOM / ($TMED / 1e3) / 1e6") M/s, VTK $(calc '%.1f' "$NOM / ($VMED / 1e3) / 1e6") M/s on that basis"
# the limit the AVX-512 loop's gathers set on this machine (bench/gatherprobe.c)
GPROBE="$(dirname "$TREX")/gatherprobe"
[ -x "$GPROBE" ] || GPROBE="$REPO/build/gatherprobe"
if [ "$RENDERER" = raycast ] && [ -x "$GPROBE" ] && "$GPROBE" --runs 5 --ms 100 > "$W/gather.txt" 2> /dev/null; then
    GL1=$(sed -n 's/^32 KiB  limit.*, \([0-9.]*\) M from the mix.*/\1/p' "$W/gather.txt")
    GL2=$(sed -n 's/^2.2 MB  limit.*, \([0-9.]*\) M from the mix.*/\1/p' "$W/gather.txt")
    echo "gathers     the loop's 4 voxel + 2 table gathers per 16 samples (and the macro-cell lookups), timed alone (bench/gatherprobe), allow per core $GL1 M samples/s (all in L1) .. $GL2 M (at random places of a 2.2 MB brick);" \
         "x $THREADS threads: $(calc '%.0f' "$GL1 * $THREADS") .. $(calc '%.0f' "$GL2 * $THREADS") M/s; trex takes $TSPS M/s," \
         "$(calc '%.0f' "100 * $TSPS / ($GL1 * $THREADS)") .. $(calc '%.0f' "100 * $TSPS / ($GL2 * $THREADS)") % of that limit (the loop's other instructions come on top)"
    sed 's/^/            /' "$W/gather.txt"
fi
echo "error       RMSE trex $TRMSE, VTK $VRMSE; max abs trex $TMAX, VTK $VMAX; images aligned: $ALIGNED"
echo "same image  mean abs difference trex vs VTK $PMAD ($PMAD255/255 per channel)"
if [ "$RENDERER" = slicer ]; then
    echo "fragments   trex $TSPS M fragments/s (slice fragments GL drew, counted by an occlusion query)"
fi

# ---- at equal error: information only -------------------------------------------
# The target compares both at the same sample distance.  Here trex takes
# larger steps, as long as its error against the reference stays at or
# below VTK's, to show what the same image quality costs (one run of
# --repeat R frames per step; not part of any target).
echo
echo "== at equal error (information only: the target is at the same sample distance)"
EQ=""
for f in 1.5 2 3 4; do
    st=$(calc '%.6g' "$STEP * $f")
    "$TREX" "${TREX_VIEW[@]}" --step "$st" --repeat "$REPEAT" -o "$W/trex_eq.png" > "$W/trex_eq.log" 2>&1 ||
        { cat "$W/trex_eq.log" >&2; die "trex render --step $st failed"; }
    ms=$(awk '/^repeat / { for (i = 1; i <= NF; i++) if ($i == "median") print $(i + 1) }' "$W/trex_eq.log")
    "$PY" "$VTKPY" compare "$W/ref.png" "trex=$W/trex_eq.png" --json "$W/err_eq.json" > /dev/null
    e=$(jeval "$W/err_eq.json" '"%.5f" % d[0]["rmse"]')
    ok=$(awk -v a="$e" -v b="$VRMSE" 'BEGIN { print (a <= b) ? "at or below" : "above" }')
    printf 'step %-7s trex %8.2f ms per frame, RMSE %s: %s VTK'"'"'s %s\n' "$st" "$ms" "$e" "$ok" "$VRMSE"
    if [ "$ok" = "at or below" ]; then EQ="$st $ms $e"; fi
done
if [ -n "$EQ" ]; then
    read -r EQS EQMS EQE <<< "$EQ"
    echo "equal error trex at step $EQS (RMSE $EQE <= VTK's $VRMSE at step $STEP): VTK / trex = $(calc '%.2f' "$VMED / $EQMS")"
else
    echo "equal error no larger step keeps trex's RMSE at or below VTK's"
fi
# ---- llvmpipe's threads against trex's: information only ----------------------
if [ "$LPM" = 1 ]; then
    echo
    echo "== trex render threads x LP_NUM_THREADS (llvmpipe's; one run of $REPEAT frames each)"
    for lp in 1 2; do
        for th in 1 2; do
            LP_NUM_THREADS=$lp "$TREX" "${TREX_VIEW[@]}" --threads "$th" --repeat "$REPEAT" \
                -o "$W/lp.png" > "$W/lp.log" 2>&1 || { cat "$W/lp.log" >&2; die "trex render failed"; }
            awk -v lp="$lp" -v th="$th" '/^repeat / { for (i = 1; i <= NF; i++) {
                    if ($i == "median") med = $(i + 1); if ($i == "samples/s") sps = $(i - 2) } }
                 END { printf "LP_NUM_THREADS %s  --threads %s  median %8.2f ms  %s M samples/s\n", lp, th, med, sps }' \
                "$W/lp.log"
        done
    done
fi
echo
if [ "$RENDERER" = slicer ] && [ "$MAPPER" = gpu ]; then
    T1=$(awk -v r="$RATIO" -v m="$PMAD255" 'BEGIN { if (r >= 1.5 && m <= 3) print "PASS"; else print "MISS" }')
    echo "target: the slicer >= 1.5x faster than VTK's GPU mapper on the same GL, same picture" \
         "(VTK/trex $RATIO, mean abs difference $PMAD255/255 <= 3/255): $T1"
else
    T1=$(awk -v r="$RATIO" -v a="$TRMSE" -v b="$VRMSE" 'BEGIN { if (r >= 3 && a <= b) print "PASS"; else print "MISS" }')
    T2=$(awk -v s="$TSPS" 'BEGIN { if (s >= 150) print "PASS"; else print "MISS" }')
    echo "target: trex >= 3x faster than VTK fixed-point at equal or lower error" \
         "(VTK/trex $RATIO, RMSE $TRMSE vs $VRMSE): $T1"
    echo "target: trex >= 150 M samples/s ($TSPS): $T2"
fi
