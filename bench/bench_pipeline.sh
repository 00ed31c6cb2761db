#!/usr/bin/env bash
# bench/bench_pipeline.sh - stage overlap of `trex play`: each stage alone
# (the read stage with `play --read-only`, render and composite with `trex
# render --repeat` from memory), then the full pipeline on the same frames,
# alternating; prints the overlap efficiency = achieved frame rate / (1000 /
# the slowest standalone stage's ms per frame).  With --scale: the issue's
# scale check (a 1024^3 x 8-step 8-bit series plays to the end within the
# ring's memory bound).
#
# See bench/README.md.  Needs: bash, awk, coreutils, python3 (bench/benchlib.py, to read
# trex's JSON); --scale also needs GNU time (/usr/bin/time).  Not run by the CI.
set -euo pipefail

usage() {
    cat <<'EOF'
usage: bench/bench_pipeline.sh [--dir DIR] [--store STORE] [--dims N] [--steps T]
                               [--tf FILE] [--eye X,Y,Z] [--up X,Y,Z] [--size WxH]
                               [--threads N] [--ring K] [--loop L] [--pairs P]
                               [--repeat R] [--png] [--scale] [--trex PATH]
                               [--max-busy F] [--no-wait] [--keep]

Measures each stage of `trex play` alone and then the whole pipeline on the
same frames, alternating P rounds of

  a. read alone:  trex play STORE VIEW --read-only --report R.json -q
                  (bricks read and checked as for playback, nothing rendered)
  b. render and composite alone, from memory, for every step of the series:
                  trex render STORE -t STEP VIEW -o X.png --repeat R
  c. the full pipeline, no output files:
                  trex play STORE VIEW --report R.json -q
  (d. with --png: the full pipeline writing PNG frames, play -o DIR)

and prints the medians over the rounds, the slowest standalone stage, the
ideal frame rate (1000 / its ms per frame), the achieved one, the overlap
efficiency achieved / ideal, play's own bottleneck verdict, and

    target: overlap efficiency >= 0.9

VIEW is --tf --eye --up --size --threads (and --ring, --loop for play).

  --dir DIR          parent of the work directory (default: $TMPDIR or /tmp
                     if on the repository's file system, else <repo>/bench-out)
  --store STORE      use this store instead of generating one
  --dims N           N^3 voxels of the generated store (default 512)
  --steps T          time steps of the generated store (default 8)
  --tf FILE          transfer function (default <repo>/data/rt.tf)
  --eye X,Y,Z        eye (default 420,-330,300), looking at the volume's centre
  --up X,Y,Z         up (default 0,0,1)
  --size WxH         image size (default 512x512)
  --threads N        render threads, and compositors (default: nproc)
  --ring K           play's reader ring, K+1 steps (default 2)
  --loop L           play the series L times per play run (default 1)
  --pairs P          rounds of a, b, c (default 5)
  --repeat R         timed frames per step of `trex render` (default 3)
  --png              also run the full pipeline writing PNGs, alternating with c
                     round by round; prints play -o DIR / play and its target >= 0.95
  --scale            only the scale check instead: trex gen rt --dims 1024
                     --steps 8 --bits 8 (about 9.0 GB; 12 GB free needed),
                     played once under /usr/bin/time -v: plays to the end
                     with max RSS <= (K+1) GiB + 1 GiB; frames/s, bottleneck,
                     read GB/s next to `trex iobench --runs 3`; the store is
                     deleted at the end unless --keep (with --store: that
                     store is played and never deleted)
  --trex PATH        the trex binary (default <repo>/build/trex)
  --max-busy F       before each round, wait until the other processes use
                     less than this fraction of all CPUs (default 0.10)
  --no-wait          do not wait for an idle machine
  --keep             keep the work directory (store, JSON reports, logs)
  -h, --help         this text
EOF
}

die() { echo "bench_pipeline: $*" >&2; exit 1; }

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
PARENT=""
STORE=""
DIMS=512
STEPS=8
TF="$REPO/data/rt.tf"
EYE="420,-330,300"
UP="0,0,1"
SIZE="512x512"
THREADS=$(nproc)
RING=2
LOOP=1
PAIRS=5
REPEAT=3
PNG=0
SCALE=0
SCALE_DIMS=1024     # --scale-dims N (not in --help): a small scale run, to test the script
TREX="$REPO/build/trex"
MAXBUSY=0.10
WAIT=1
KEEP=0

while [ $# -gt 0 ]; do
    case "$1" in
        --dir|--store|--dims|--steps|--tf|--eye|--up|--size|--threads|--ring|--loop|--pairs|\
        --repeat|--scale-dims|--trex|--max-busy)
            [ $# -ge 2 ] || die "$1 needs a value" ;;
    esac
    case "$1" in
        --dir) PARENT=$2; shift 2 ;;
        --store) STORE=$2; shift 2 ;;
        --dims) DIMS=$2; shift 2 ;;
        --steps) STEPS=$2; shift 2 ;;
        --tf) TF=$2; shift 2 ;;
        --eye) EYE=$2; shift 2 ;;
        --up) UP=$2; shift 2 ;;
        --size) SIZE=$2; shift 2 ;;
        --threads) THREADS=$2; shift 2 ;;
        --ring) RING=$2; shift 2 ;;
        --loop) LOOP=$2; shift 2 ;;
        --pairs) PAIRS=$2; shift 2 ;;
        --repeat) REPEAT=$2; shift 2 ;;
        --png) PNG=1; shift ;;
        --scale) SCALE=1; shift ;;
        --scale-dims) SCALE_DIMS=$2; shift 2 ;;
        --trex) TREX=$2; shift 2 ;;
        --max-busy) MAXBUSY=$2; shift 2 ;;
        --no-wait) WAIT=0; shift ;;
        --keep) KEEP=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown argument: $1" ;;
    esac
done

isint "$DIMS" || die "--dims must be a positive integer"
isint "$STEPS" || die "--steps must be a positive integer"
isint "$THREADS" || die "--threads must be a positive integer"
if ! isint "$RING" || [ "$RING" -gt 255 ]; then die "--ring must be 1..255"; fi
isint "$LOOP" || die "--loop must be a positive integer"
isint "$PAIRS" || die "--pairs must be a positive integer"
isint "$REPEAT" || die "--repeat must be a positive integer"
isint "$SCALE_DIMS" || die "--scale-dims must be a positive integer"
awk -v v="$MAXBUSY" 'BEGIN { exit !(v ~ /^[0-9.]+$/ && v > 0 && v <= 1) }' ||
    die "--max-busy must be in (0, 1]"
istriple "$EYE" || die "--eye: expected X,Y,Z"
istriple "$UP" || die "--up: expected X,Y,Z"
awk -v v="$SIZE" 'BEGIN { exit !(v ~ /^[1-9][0-9]*x[1-9][0-9]*$/) }' || die "--size: expected WxH"
[ -r "$TF" ] || die "no transfer function at $TF"
TF=$(cd "$(dirname "$TF")" && pwd)/$(basename "$TF")
[ -x "$TREX" ] || die "no trex binary at $TREX (build it, or pass --trex PATH)"
TREX=$(cd "$(dirname "$TREX")" && pwd)/$(basename "$TREX")
"$TREX" play --help 2>&1 | grep -q -- '--read-only' || die "$TREX play has no --read-only"
if [ -n "$STORE" ]; then
    [ -f "$STORE/manifest" ] || die "--store $STORE: not a trex store (no manifest)"
    STORE=$(cd "$STORE" && pwd)
fi
command -v awk >/dev/null 2>&1 || die "awk not found"
command -v python3 >/dev/null 2>&1 || die "python3 not found (bench/benchlib.py reads trex's JSON)"
TIMEV=/usr/bin/time
if [ "$SCALE" = 1 ]; then
    if ! { [ -x "$TIMEV" ] && "$TIMEV" -v true > /dev/null 2>&1; }; then
        die "--scale needs GNU time at /usr/bin/time (apt-get install time)"
    fi
fi

# ---- work directory and cleanup -------------------------------------------
bench_workdir trex-pipeline-bench
START=$(date +%s)

# The binary under test is copied first: a rebuild of build/ while the
# benchmark runs would otherwise change it between runs.
TREX_SRC=$TREX
cp -- "$TREX_SRC" "$W/trex"
TREX="$W/trex"

# ---- helpers ----------------------------------------------------------------
# the most frequent line of a file, and how often: "WORD N"
mode() { sort "$1" | uniq -c | sort -k1,1nr -k2 | awk 'NR == 1 { print $2, $1 }'; }
# fraction of all CPUs busy over 2 s (nothing of ours runs meanwhile)
# wait (up to 15 min) until the others use less than MAXBUSY of the CPUs
# gen_store DIR DIMS STEPS: trex gen rt (not measured)
gen_store() {
    local t0
    t0=$(date +%s.%N)
    "$TREX" gen rt -o "$1" --dims "$2" --steps "$3" --bits 8 --threads "$THREADS" > "$W/gen.log" 2>&1 ||
        { cat "$W/gen.log" >&2; die "trex gen rt failed"; }
    echo "store       trex gen rt --dims $2 --steps $3 --bits 8: $(calc '%.1f' "$(date +%s.%N) - $t0") s"
}
# store_info: prints the store line, sets NSTEPS, STEP_BYTES (slot bytes of one step), STORE_BYTES
store_info() {
    local dims bits nb slot
    "$TREX" info "$STORE" --json > "$W/info.json" || die "trex info failed on $STORE"
    read -r NSTEPS bits nb slot STORE_BYTES < <(jget "$W/info.json" steps bits bricks slot_bytes bytes)
    dims=$(jget "$W/info.json" dims.0 dims.1 dims.2 | tr ' ' x)
    STEP_BYTES=$((nb * slot))
    echo "volume      $STORE: $dims x $NSTEPS steps, $bits bits, $nb bricks; $(calc '%.3f' "$STEP_BYTES / 1073741824") GiB" \
         "per step (slots), $(calc '%.2f' "$STORE_BYTES / 1e9") GB in all"
}

VIEW=(--tf "$TF" --eye "$EYE" --up "$UP" --size "$SIZE" --threads "$THREADS")
PLAYOPT=(--ring "$RING")
[ "$LOOP" = 1 ] || PLAYOPT+=(--loop "$LOOP")

# ---- machine ----------------------------------------------------------------
echo "== machine"
bench_machine
echo "dir         $W${STORE:+ (store: $STORE)}"
bench_disk "${STORE:-$W}"
echo "trex        $TREX_SRC: $("$TREX" --version 2>&1 | head -n 1)$(git -C "$REPO" rev-parse --short HEAD 2>/dev/null | sed 's/^/, repository HEAD /' || true)"
echo "            built $(date -u -r "$TREX_SRC" '+%Y-%m-%d %H:%M:%S UTC'), sha256 $(sha256sum "$TREX" | cut -c1-16) (a copy of it is what runs)"
echo "load        $(cut -d" " -f1-3 /proc/loadavg) (1/5/15 min load average at start)"

# ============================================================================
# --scale: the issue's scale check
# ============================================================================
if [ "$SCALE" = 1 ]; then
    echo
    echo "== setup (not measured)"
    GENERATED=0
    if [ -z "$STORE" ]; then
        # 1024^3 x 8 at 8 bits: 512 bricks x (4096 + 8 x 2199552) bytes = 9.0 GB; ask for 12 GB (scaled for --scale-dims)
        NEED=$(awk -v n="$SCALE_DIMS" 'BEGIN { b = 12e9 * (n / 1024) ^ 3; if (b < 2e8) b = 2e8; printf "%.0f", b }')
        HAVE=$((FSAVAIL * 1024))
        [ "$HAVE" -ge "$NEED" ] ||
            die "--scale: need $(calc '%.1f' "$NEED / 1e9") GB free under $W for the ${SCALE_DIMS}^3 x 8 store, have $(calc '%.1f' "$HAVE / 1e9") GB (pass --dir on a larger file system)"
        STORE="$W/scale.trex"
        gen_store "$STORE" "$SCALE_DIMS" 8
        GENERATED=1
    else
        echo "store       $STORE (given; not deleted)"
    fi
    store_info
    [ "$NSTEPS" -ge 2 ] || echo "note        the store has $NSTEPS step(s); the issue's check is for 8"
    BOUND=$(( (RING + 1 + 1) * 1073741824 ))
    MEMTOTAL=$(awk '/^MemTotal/ { printf "%.0f\n", $2 * 1024 }' /proc/meminfo)
    [ "$MEMTOTAL" -gt "$BOUND" ] ||
        echo "note        the machine has $(calc '%.1f' "$MEMTOTAL / 1073741824") GiB of memory, not more than the bound"
    echo "view        ${VIEW[*]}; play also ${PLAYOPT[*]}"

    echo
    echo "== runs"
    b=$(wait_idle)
    echo "busy        $b (fraction of the CPUs used by other processes before the run)"
    t0=$(date +%s.%N)
    set +e
    "$TIMEV" -v "$TREX" play "$STORE" "${VIEW[@]}" "${PLAYOPT[@]}" --report "$W/scale.json" -q \
        > "$W/scale.log" 2> "$W/scale.time"
    rc=$?
    set -e
    t1=$(date +%s.%N)
    WITH=$(calc '%.4f' "$t1 - $t0")
    [ "$rc" = 0 ] || { cat "$W/scale.log" "$W/scale.time" >&2; die "trex play failed (exit $rc)"; }
    RSS_KB=$(awk -F: '/Maximum resident set size/ { gsub(/ /, "", $2); print $2 }' "$W/scale.time")
    [ -n "$RSS_KB" ] || die "no 'Maximum resident set size' in /usr/bin/time -v's output ($W/scale.time)"
    read -r F FT INTR DMG FPS GBS WALL BN RB < <(jget "$W/scale.json" frames frames_total interrupted \
        frames_damaged frames_per_s read_gb_per_s wall_s bottleneck bytes_read)
    VERDICT=$(jget "$W/scale.json" verdict)
    echo "play        /usr/bin/time -v trex play STORE VIEW --ring $RING --report R.json -q: $F of $FT frames," \
         "interrupted $INTR, damaged $DMG; $(calc '%.2f' "$FPS") frames/s, wall $(calc '%.2f' "$WALL") s" \
         "($(calc '%.2f' "$t1 - $t0") s with start-up)"
    echo "            read $(calc '%.2f' "$RB / 1e9") GB at $(calc '%.3f' "$GBS") GB/s; max RSS $(calc '%.3f' "$RSS_KB / 1048576") GiB"
    echo "            verdict: $VERDICT"
    t0=$(date +%s.%N)
    "$TREX" iobench "$STORE" --runs 3 --ring "$RING" --json > "$W/iobench.json" 2> "$W/iobench.log" ||
        { cat "$W/iobench.log" >&2; die "trex iobench failed"; }
    read -r IOMED IOMIN IOMAX IOENG IODIR < <(jget "$W/iobench.json" configurations.0.mbps_median \
        configurations.0.mbps_min configurations.0.mbps_max configurations.0.engine configurations.0.direct)
    echo "iobench     trex iobench STORE --runs 3 --ring $RING --json: median $(calc '%.1f' "$IOMED") MB/s" \
         "(min $(calc '%.1f' "$IOMIN"), max $(calc '%.1f' "$IOMAX")), $IOENG, direct $IODIR, every brick of every step," \
         "checksums verified ($(calc '%.1f' "$(date +%s.%N) - $t0") s)"
    if [ "$GENERATED" = 1 ] && [ "$KEEP" != 1 ]; then
        rm -rf -- "$STORE"
        echo "store       removed ($STORE)"
    fi

    echo
    echo "== summary (one play run)"
    echo "frames/s    $(calc '%.2f' "$FPS")"
    echo "bottleneck  $BN ($VERDICT)"
    echo "read        $(calc '%.3f' "$GBS") GB/s in playback (bytes read / wall; transparent or off-screen bricks are not read)"
    echo "disk        $(calc '%.3f' "$IOMED / 1000") GB/s, trex iobench median (reads every brick): playback reads at" \
         "$(calc '%.2f' "$GBS * 1000 / $IOMED") x that"
    echo "memory      max RSS $(calc '%.3f' "$RSS_KB / 1048576") GiB; bound (K+1) GiB + 1 GiB = $((RING + 2)) GiB with K = $RING" \
         "(a step of this store is $(calc '%.3f' "$STEP_BYTES / 1073741824") GiB in slots, so the ring's K+1 steps are" \
         "$(calc '%.3f' "$((RING + 1)) * $STEP_BYTES / 1073741824") GiB)"
    ENDED=no
    [ "$F" = "$FT" ] && [ "$INTR" = false ] && [ "$DMG" = 0 ] && ENDED=yes
    V=$(awk -v r="$((RSS_KB * 1024))" -v b="$BOUND" -v e="$ENDED" 'BEGIN { print (e == "yes" && r <= b) ? "PASS" : "MISS" }')
    echo "target: the series plays to the end ($ENDED) with max RSS <= $((RING + 2)) GiB" \
         "($(calc '%.2f' "$RSS_KB / 1048576") GiB): $V"
    SR=$(calc '%.3f' "$WITH / $WALL")
    echo "target: the wall time with start-up <= 1.3 x playback (issue 16; $(calc '%.2f' "$WITH") s / $(calc '%.2f' "$WALL") s = $SR):" \
         "$(awk -v r="$SR" 'BEGIN { print (r <= 1.3) ? "PASS" : "MISS" }')"
    echo
    echo "done in $(( $(date +%s) - START )) s; load average now $(cut -d" " -f1-3 /proc/loadavg)"
    exit 0
fi

# ============================================================================
# stage overlap
# ============================================================================
echo
echo "== setup (not measured)"
if [ -z "$STORE" ]; then
    NEED=$(awk -v n="$DIMS" -v t="$STEPS" 'BEGIN { printf "%.0f", n * n * n * t * 1.1 * 1.2 + 268435456 }')
    [ $((FSAVAIL * 1024)) -ge "$NEED" ] ||
        die "need about $(calc '%.1f' "$NEED / 1e9") GB free under $W, have $(calc '%.1f' "$FSAVAIL * 1024 / 1e9") GB"
    STORE="$W/rt.trex"
    gen_store "$STORE" "$DIMS" "$STEPS"
else
    echo "store       $STORE (given)"
fi
store_info
echo "view        ${VIEW[*]}; play also ${PLAYOPT[*]}"
NFR=$((NSTEPS * LOOP))
CPUS=$(nproc)
echo "frames      every play run: steps 0..$((NSTEPS - 1)) in order$([ "$LOOP" = 1 ] || echo ", $LOOP times") = $NFR frames;" \
     "trex render: each of the $NSTEPS steps, 1 warm-up + $REPEAT timed frames"

echo
echo "== runs (ms per frame; busy = fraction of the CPUs used by other processes before the round)"
: > "$W/read.ms"; : > "$W/read.gbs"; : > "$W/render.ms"; : > "$W/comp.ms"; : > "$W/frame.ms"
: > "$W/fps"; : > "$W/eff"; : > "$W/bn"; : > "$W/png.fps"; : > "$W/png.bn"; : > "$W/png.sink"
: > "$W/png.ratio"
for s in read render composite sink; do : > "$W/busy.$s"; : > "$W/pms.$s"; : > "$W/p95.$s"; done
run_c() {
    # c. the full pipeline, no output files
    "$TREX" play "$STORE" "${VIEW[@]}" "${PLAYOPT[@]}" --report "$W/play.$r.json" -q \
        > "$W/play.log" 2>&1 || { cat "$W/play.log" >&2; die "trex play failed"; }
    read -r fr fps bn < <(jget "$W/play.$r.json" frames frames_per_s bottleneck)
    [ "$fr" = "$NFR" ] || die "play played $fr frames, expected $NFR (see $W/play.$r.json)"
    echo "$fps" >> "$W/fps"; echo "$bn" >> "$W/bn"
    bl=""
    for s in read render composite sink; do
        read -r bf pm p9 < <(jget "$W/play.$r.json" "stages.$s.busy_fraction" "stages.$s.ms_per_frame_median" \
            "stages.$s.ms_per_frame_p95")
        echo "$bf" >> "$W/busy.$s"; echo "$pm" >> "$W/pms.$s"; echo "$p9" >> "$W/p95.$s"
        bl="$bl $s $(calc '%.2f' "$bf")"
    done
    slow=$(printf '%s\n%s\n%s\n' "$rms" "$rnd" "$cms" | sort -g | tail -n 1)
    eff=$(calc '%.4f' "$fps / (1000 / $slow)")
    echo "$eff" >> "$W/eff"
    printf '  c pipeline   play: %8.2f frames/s (%.2f ms/frame), bottleneck %s; busy%s\n' \
        "$fps" "$(calc '%.3f' "1000 / $fps")" "$bn" "$bl"
    printf '               this round: slowest standalone %.2f ms -> ideal %.2f frames/s, efficiency %.3f\n' \
        "$slow" "$(calc '%.3f' "1000 / $slow")" "$eff"
    CFPS=$fps
}

run_d() {
    # d. with PNG frames (this round's ratio to c: printed once both ran)
    rm -rf -- "$W/png"
    "$TREX" play "$STORE" "${VIEW[@]}" "${PLAYOPT[@]}" -o "$W/png" --report "$W/png.$r.json" -q \
        > "$W/png.log" 2>&1 || { cat "$W/png.log" >&2; die "trex play -o failed"; }
    read -r fr fps bn sb sm < <(jget "$W/png.$r.json" frames frames_per_s bottleneck \
        stages.sink.busy_fraction stages.sink.ms_per_frame_median)
    np=$(find "$W/png" -name 'frame_*.png' | wc -l)
    [ "$np" = "$NFR" ] || die "play -o wrote $np PNGs, expected $NFR"
    echo "$fps" >> "$W/png.fps"; echo "$bn" >> "$W/png.bn"; echo "$sb" >> "$W/png.sink"
    printf '  d png        play -o DIR: %8.2f frames/s, bottleneck %s; sink busy %.2f, %.2f ms/frame (%d PNGs, %.1f MB)\n' \
        "$fps" "$bn" "$sb" "$sm" "$np" "$(calc '%.1f' "$(du -s -k "$W/png" | cut -f1) * 1024 / 1e6")"
    rm -rf -- "$W/png"
    DFPS=$fps
}

for ((r = 1; r <= PAIRS; r++)); do
    b=$(wait_idle)
    echo "round $r/$PAIRS  busy $b"

    # a. read alone
    "$TREX" play "$STORE" "${VIEW[@]}" "${PLAYOPT[@]}" --read-only --report "$W/read.$r.json" -q \
        > "$W/read.log" 2>&1 || { cat "$W/read.log" >&2; die "trex play --read-only failed"; }
    read -r wall fr gbs rbytes < <(jget "$W/read.$r.json" wall_s frames read_gb_per_s bytes_read)
    [ "$fr" = "$NFR" ] || die "play --read-only played $fr frames, expected $NFR (see $W/read.$r.json)"
    rms=$(calc '%.4f' "1000 * $wall / $fr")
    echo "$rms" >> "$W/read.ms"; echo "$gbs" >> "$W/read.gbs"
    printf '  a read       play --read-only: %d frames in %.3f s = %8.2f ms/frame, %.3f GB/s (%.1f MB read)\n' \
        "$fr" "$wall" "$rms" "$gbs" "$(calc '%.1f' "$rbytes / 1e6")"

    # b. render and composite alone, every step
    : > "$W/r.$r.steps"
    for ((s = 0; s < NSTEPS; s++)); do
        "$TREX" render "$STORE" -t "$s" "${VIEW[@]}" -o "$W/x.png" --repeat "$REPEAT" --reprepare \
            > "$W/render.log" 2>&1 ||
            { cat "$W/render.log" >&2; die "trex render -t $s failed"; }
        line=$(grep -m1 '^repeat ' "$W/render.log") || { cat "$W/render.log" >&2; die "no 'repeat' line from trex render"; }
        # the render stage's work per frame: the ray casting plus the brick
        # preparation play does for every new step (--reprepare reads and
        # prepares every frame's bricks again; its render time includes the
        # preparation -- binaries before the one frame path printed it
        # apart, as "prepare X ms")
        vals=$(echo "$line" | awk '{ pre = 0; for (i = 1; i < NF; i++) {
                # the first of each word: the note at the end may say render again
                if ($i == "median" && tot == "") tot = $(i + 1)
                if ($i == "render" && ren == "") ren = $(i + 1)
                if ($i == "composite" && com == "") com = $(i + 1)
                if ($i == "prepare" && pre == 0) pre = $(i + 1) } }
            END { if (tot == "" || ren == "" || com == "") exit 1
                  print tot, ren + pre, com }') ||
            die "cannot read trex render's line: $line"
        echo "$vals" >> "$W/r.$r.steps"
    done
    fms=$(awk '{ print $1 }' "$W/r.$r.steps" | med)
    rnd=$(awk '{ print $2 }' "$W/r.$r.steps" | med)
    cms=$(awk '{ print $3 }' "$W/r.$r.steps" | med)
    read -r _ rlo rhi < <(awk '{ print $2 }' "$W/r.$r.steps" | stats)
    echo "$rnd" >> "$W/render.ms"; echo "$cms" >> "$W/comp.ms"; echo "$fms" >> "$W/frame.ms"
    printf '  b render     trex render --repeat %d --reprepare, median over %d steps: render + prepare %8.2f ms (steps %.2f .. %.2f),' \
        "$REPEAT" "$NSTEPS" "$rnd" "$rlo" "$rhi"
    printf ' composite %.2f ms; whole frame %.2f ms\n' "$cms" "$fms"

    if [ "$PNG" = 1 ]; then
        # c and d alternate which runs first, round by round
        if [ $((r % 2)) = 0 ]; then run_d; run_c; else run_c; run_d; fi
        pr=$(calc '%.4f' "$DFPS / $CFPS")
        echo "$pr" >> "$W/png.ratio"
        printf '               this round: play -o DIR / play = %.3f\n' "$pr"
    else
        run_c
    fi
done
echo "load        $(cut -d" " -f1-3 /proc/loadavg) (at the end)"

# ---- summary ------------------------------------------------------------------
read -r RMS RLO RHI < <(stats "$W/read.ms")
read -r RGB _ _ < <(stats "$W/read.gbs")
read -r RND NLO NHI < <(stats "$W/render.ms")
read -r CMS CLO CHI < <(stats "$W/comp.ms")
read -r FMS _ _ < <(stats "$W/frame.ms")
read -r FPS FLO FHI < <(stats "$W/fps")
read -r EFR ELO EHI < <(stats "$W/eff")
SLOWEST=$(printf 'read %s\nrender %s\ncomposite %s\n' "$RMS" "$RND" "$CMS" | sort -k2,2g | tail -n 1)
SNAME=${SLOWEST% *}
SMS=${SLOWEST#* }
IDEAL=$(calc '%.6f' "1000 / $SMS")
EFF=$(calc '%.4f' "$FPS / $IDEAL")
SERIAL=$(calc '%.6f' "$RMS + $RND + $CMS")
BOUNDF=$(calc '%.4f' "$NFR * $SMS / (($NFR - 1) * $SMS + $SERIAL)")
read -r BNM BNN < <(mode "$W/bn")
LASTV=$(jget "$W/play.$PAIRS.json" verdict)
THR=$(jget "$W/play.1.json" stages.read.threads stages.render.threads stages.composite.threads stages.sink.threads)
read -r TRD TRN TCO TSI <<< "$THR"

echo
echo "== summary (medians over $PAIRS rounds; min .. max over the rounds)"
printf '%-10s %-43s | %s\n' "" "standalone (a, b)" "in the pipeline (play, c)"
printf '%-10s %10s %19s %12s | %10s %8s %6s %7s\n' "stage" "ms/frame" "min .. max" "" "ms/frame" "p95" "busy" "threads"
f2() { calc '%.2f' "$1"; }
ROW='%-10s %10s %19s %12s | %10s %8s %6s %7s\n'
# shellcheck disable=SC2059
{
printf "$ROW" read "$(f2 "$RMS")" "$(f2 "$RLO") .. $(f2 "$RHI")" "$(calc '%.3f' "$RGB") GB/s" \
    "$(f2 "$(med "$W/pms.read")")" "$(f2 "$(med "$W/p95.read")")" "$(f2 "$(med "$W/busy.read")")" "$TRD"
printf "$ROW" render "$(f2 "$RND")" "$(f2 "$NLO") .. $(f2 "$NHI")" "" \
    "$(f2 "$(med "$W/pms.render")")" "$(f2 "$(med "$W/p95.render")")" "$(f2 "$(med "$W/busy.render")")" "$TRN"
printf "$ROW" composite "$(f2 "$CMS")" "$(f2 "$CLO") .. $(f2 "$CHI")" "" \
    "$(f2 "$(med "$W/pms.composite")")" "$(f2 "$(med "$W/p95.composite")")" "$(f2 "$(med "$W/busy.composite")")" "$TCO"
printf "$ROW" sink "-" "" "" \
    "$(f2 "$(med "$W/pms.sink")")" "$(f2 "$(med "$W/p95.sink")")" "$(f2 "$(med "$W/busy.sink")")" "$TSI"
}
echo "            (standalone read = 1000 x wall_s / frames of play --read-only; render = median over the steps of"
echo "            trex render --reprepare's render + prepare medians (the brick preparation -- 8^3 cells' min/max and"
echo "            classification -- that play's render threads do for every new step), composite = its composite"
echo "            median; in the pipeline: play's ms_per_frame_median / _p95 per stage: read = one step's read span,"
echo "            render and composite = busy time per frame / threads)"
echo "whole frame $(calc '%.2f' "$FMS") ms standalone (trex render's median per frame, prepare + render + composite + set-up)"
echo "serial      read + render + composite = $(calc '%.2f' "$SERIAL") ms, $(calc '%.2f' "1000 / $SERIAL") frames/s with no overlap at all"
echo "slowest     $SNAME, $(calc '%.2f' "$SMS") ms/frame standalone"
echo "ideal       $(calc '%.2f' "$IDEAL") frames/s = 1000 / $(calc '%.2f' "$SMS")"
echo "achieved    $(calc '%.2f' "$FPS") frames/s ($(calc '%.2f' "$FLO") .. $(calc '%.2f' "$FHI")), play without output files"
echo "efficiency  achieved / ideal = $(calc '%.3f' "$EFF") (per round: median $(calc '%.3f' "$EFR"), $(calc '%.3f' "$ELO") .. $(calc '%.3f' "$EHI"))"
echo "            the issue writes the ratio as \"(1 / slowest stage's standalone time) ÷ achieved frame rate\", which"
echo "            is the inverse (ideal / achieved = $(calc '%.3f' "$IDEAL / $FPS") here); printed is achieved / ideal, so that"
echo "            1.0 is perfect overlap and the target reads >= 0.9"
echo "fill/drain  $NFR frames per play run: even a perfect pipeline takes about ($NFR - 1) x slowest + read + render +"
echo "            composite, so efficiency <= $(calc '%.3f' "$BOUNDF") for these stage times (use --loop L for longer runs)"
echo "bottleneck  play's verdict: $BNM ($BNN of $PAIRS rounds); last: $LASTV"
echo "cpus        $CPUS online; in the pipeline the reader ($TRD thread(s), checksum verification), $TRN render and $TCO"
echo "            compositing threads and the sink share them, which the standalone runs do not see"
if [ "$CPUS" -le 4 ]; then
    echo "            (with $CPUS cores the stages compete for CPU: expect a lower efficiency than with spare cores)"
fi
if [ "$PNG" = 1 ]; then
    read -r PFPS PLO PHI < <(stats "$W/png.fps")
    read -r PBN PBNN < <(mode "$W/png.bn")
    echo "png         play -o DIR (PNG frames written; the sink encodes them): $(calc '%.2f' "$PFPS") frames/s" \
         "($(calc '%.2f' "$PLO") .. $(calc '%.2f' "$PHI")), $(calc '%.3f' "$PFPS / $IDEAL") of ideal; sink busy $(calc '%.2f' "$(med "$W/png.sink")");" \
         "bottleneck $PBN ($PBNN of $PAIRS rounds)"
    read -r PR PRLO PRHI < <(stats "$W/png.ratio")
    PV=$(awk -v e="$PR" 'BEGIN { print (e >= 0.95) ? "PASS" : "MISS" }')
    echo "png/play    play -o DIR / play in the same round (the two alternate which runs first): median $(calc '%.3f' "$PR")" \
         "($(calc '%.3f' "$PRLO") .. $(calc '%.3f' "$PRHI"))"
fi
V=$(awk -v e="$EFF" 'BEGIN { print (e >= 0.9) ? "PASS" : "MISS" }')
echo
echo "target: overlap efficiency >= 0.9 ($(calc '%.2f' "$EFF")): $V"
if [ "$PNG" = 1 ]; then
    echo "target: play -o DIR >= 0.95 x play's frame rate ($(calc '%.3f' "$PR")): $PV"
fi
echo
echo "done in $(( $(date +%s) - START )) s; load average now $(cut -d" " -f1-3 /proc/loadavg)"
