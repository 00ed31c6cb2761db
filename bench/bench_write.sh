#!/usr/bin/env bash
# bench/bench_write.sh - output bandwidth of `trex convert` and `trex gen`
# against the sequential write bandwidth of the same disk, measured by fio
# in the same run, interleaved (fio, trex, fio, trex, ...).
#
# See bench/README.md.  Needs: bash, fio, awk, coreutils, python3 (the JSON
# fields, through bench/benchlib.py).
set -euo pipefail

usage() {
    cat <<'EOF'
usage: bench/bench_write.sh [--dir DIR] [--dims N] [--steps T] [--bits B]
                            [--runs R] [--trex PATH] [--keep]

Measures the output bandwidth of `trex convert` (raw f32 input; once with
--range, once with the automatic range) and of `trex gen rt`, and the
sequential write bandwidth of the disk under DIR with fio (buffered psync
writes + fsync at the end, the same pattern trex uses; plus O_DIRECT libaio
qd 8 as a second reference).  Runs alternate fio / trex so that the disk's
noise affects both; prints each run, then median, min and max and the ratio
to fio's buffered median.  MB = 10^6 bytes.

  --dir DIR    parent directory; a fresh subdirectory is made in it and
               removed at the end.  Default: a fresh directory under
               $TMPDIR (or /tmp) if that is on the same filesystem as the
               repository, else under <repo>/bench-out.
  --dims N     N^3 voxels (default 512)
  --steps T    time steps (default 8)
  --bits B     bits of the measured stores: 8, 12 or 16 (default 12)
  --runs R     rounds (default 3); each round runs every configuration once
  --trex PATH  the trex binary (default: <repo>/build/trex)
  --keep       keep the work directory (inputs, logs, fio JSON)
  -h, --help   this text
EOF
}

die() { echo "bench_write: $*" >&2; exit 1; }

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
PARENT=""
DIMS=512
STEPS=8
BITS=12
RUNS=3
TREX="$REPO/build/trex"
KEEP=0

while [ $# -gt 0 ]; do
    case "$1" in
        --dir) [ $# -ge 2 ] || die "--dir needs a value"; PARENT=$2; shift 2 ;;
        --dims) [ $# -ge 2 ] || die "--dims needs a value"; DIMS=$2; shift 2 ;;
        --steps) [ $# -ge 2 ] || die "--steps needs a value"; STEPS=$2; shift 2 ;;
        --bits) [ $# -ge 2 ] || die "--bits needs a value"; BITS=$2; shift 2 ;;
        --runs) [ $# -ge 2 ] || die "--runs needs a value"; RUNS=$2; shift 2 ;;
        --trex) [ $# -ge 2 ] || die "--trex needs a value"; TREX=$2; shift 2 ;;
        --keep) KEEP=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown argument: $1" ;;
    esac
done

isint "$DIMS" || die "--dims must be a positive integer"
isint "$STEPS" || die "--steps must be a positive integer"
isint "$RUNS" || die "--runs must be a positive integer"
case "$BITS" in 8|12|16) ;; *) die "--bits must be 8, 12 or 16" ;; esac
[ -x "$TREX" ] || die "no trex binary at $TREX (build it, or pass --trex PATH)"
TREX=$(cd "$(dirname "$TREX")" && pwd)/$(basename "$TREX")
command -v fio >/dev/null 2>&1 || die "fio not found (apt-get install fio)"
command -v awk >/dev/null 2>&1 || die "awk not found"
command -v python3 >/dev/null 2>&1 || die "python3 not found (bench/benchlib.py reads the JSON)"

# ---- work directory and cleanup -------------------------------------------
bench_workdir trex-bench
START=$(date +%s)

# ---- helpers ----------------------------------------------------------------
now() { date +%s.%N; }
STATS_FMT=%.1f # stats: median min max, one decimal

# ---- machine ----------------------------------------------------------------
echo "== machine"
bench_machine
echo "writeback   vm.dirty_ratio $(cat /proc/sys/vm/dirty_ratio 2>/dev/null || echo ?)," \
     "dirty_background_ratio $(cat /proc/sys/vm/dirty_background_ratio 2>/dev/null || echo ?)," \
     "dirty_bytes $(cat /proc/sys/vm/dirty_bytes 2>/dev/null || echo ?)"
echo "dir         $W"
bench_disk "$W"
echo "trex        $TREX: $("$TREX" --version 2>&1 | head -n 1)$(git -C "$REPO" rev-parse --short HEAD 2>/dev/null | sed 's/^/, commit /' || true)"
echo "fio         $(fio --version)"
echo "load        $(cut -d" " -f1-3 /proc/loadavg) (1/5/15 min load average at start; other work on the machine adds noise)"

# ---- space and memory checks ----------------------------------------------
VOX=$((DIMS * DIMS * DIMS * STEPS))
IN_BYTES=$((VOX * 4))
# peak: raw inputs + the 16-bit source store while exporting, or raw inputs +
# one measured store (<= 2.3 bytes per voxel with ghosts) later; +512 MiB
NEED_KB=$(( (VOX * 4 + VOX * 23 / 10 + 536870912) / 1024 ))
[ "$FSAVAIL" -ge "$NEED_KB" ] ||
    die "need about $((NEED_KB / 1048576)) GiB free under $W, have $((FSAVAIL / 1048576)) GiB"
AVAIL_MEM_KB=$(awk '/^MemAvailable/ { print $2 }' /proc/meminfo)
if [ $((IN_BYTES / 1024)) -gt $((AVAIL_MEM_KB * 2 / 3)) ]; then
    echo "warning: the $((IN_BYTES >> 20)) MiB input may not stay in the page cache" \
         "($((AVAIL_MEM_KB >> 10)) MiB available); convert then also measures reads"
fi

DROP=0
if { echo 1 > /proc/sys/vm/drop_caches; } 2>/dev/null; then DROP=1; fi
echo
echo "== method"
echo "size        ${DIMS}^3 x $STEPS steps, $BITS-bit stores; input $((STEPS)) raw f32 files of $((DIMS * DIMS * DIMS * 4)) bytes"
echo "rounds      $RUNS; each: fio, convert --range, fio, convert auto, fio, gen rt, fio direct"
if [ "$DROP" = 1 ]; then
    echo "page cache  before every measured command: previous outputs deleted, sync," \
         "echo 1 > /proc/sys/vm/drop_caches, then the raw inputs re-read (cat) so they are cached (warm) for every command"
else
    echo "page cache  /proc/sys/vm/drop_caches not writable: NOT dropping caches; before every" \
         "measured command previous outputs are deleted (freeing their cache) and synced, and the raw inputs" \
         "are re-read (cat) so they stay cached (warm)"
fi
echo "timing      wall clock (date +%s.%N) around each command; for trex that includes its final syncfs"
echo "            fio MB/s is fio's own bw_bytes (runtime includes end_fsync); wall-clock fio MB/s shown too"

# ---- input --------------------------------------------------------------------
echo
echo "== setup (not measured)"
mkdir -p "$W/in"
t0=$(now)
"$TREX" gen rt -o "$W/src16" --dims "$DIMS" --steps "$STEPS" --bits 16 > "$W/setup.log" 2>&1 ||
    { cat "$W/setup.log" >&2; die "trex gen rt (16-bit source) failed"; }
"$TREX" info "$W/src16" --json > "$W/src16.json"
RANGE=$(jeval "$W/src16.json" '"%r:%r" % tuple(d["values_present"])')
[ -n "$RANGE" ] || die "could not read values_present from trex info --json"
t1=$(now)
echo "source      trex gen rt --bits 16: $(calc '%.1f' "$t1 - $t0") s; value range $RANGE"
INPUTS=()
for ((t = 0; t < STEPS; t++)); do
    f="$W/in/step$(printf %04d "$t").f32"
    "$TREX" export "$W/src16" -t "$t" -o "$f" --type f32 >> "$W/setup.log" 2>&1 ||
        { cat "$W/setup.log" >&2; die "trex export -t $t failed"; }
    [ "$(stat -c %s "$f")" = $((DIMS * DIMS * DIMS * 4)) ] || die "$f has the wrong size"
    INPUTS+=("$f")
done
rm -rf -- "$W/src16"
t2=$(now)
echo "inputs      ${#INPUTS[@]} x trex export --type f32: $(calc '%.1f' "$t2 - $t1") s, $IN_BYTES bytes in $W/in"

# size of a store of this geometry (payload slots are fixed-size, so any kind
# gives the same bytes); `gen box` is cheap and doubles as a warm-up write
"$TREX" gen box -o "$W/size.trex" --dims "$DIMS" --steps "$STEPS" --bits "$BITS" >> "$W/setup.log" 2>&1 ||
    { cat "$W/setup.log" >&2; die "trex gen box failed"; }
"$TREX" info "$W/size.trex" --json > "$W/size.json"
STORE_BYTES=$(jget "$W/size.json" bytes)
rm -rf -- "$W/size.trex"
MIB=1048576
FIO_SIZE=$(( (STORE_BYTES + MIB - 1) / MIB * MIB ))
echo "store size  $STORE_BYTES bytes ($(calc '%.1f' "$STORE_BYTES / 1e6") MB); fio writes $FIO_SIZE bytes (rounded up to 1 MiB)"

prep() {
    rm -rf -- "$W/out.trex" "$W/fio.tmp"
    sync
    if [ "$DROP" = 1 ]; then echo 1 > /proc/sys/vm/drop_caches; fi
    cat "${INPUTS[@]}" > /dev/null
}

if command -v fincore >/dev/null 2>&1; then
    prep
    res=$(fincore -b -n -o RES "${INPUTS[@]}" | awk '{ s += $1 } END { print s + 0 }')
    echo "inputs      $(calc '%.1f' "100 * $res / $IN_BYTES")% resident in the page cache before a measured command (fincore)"
fi

# ---- measurements --------------------------------------------------------------
: > "$W/r.fio"; : > "$W/r.fiowall"; : > "$W/r.fiodirect"
: > "$W/r.range"; : > "$W/r.auto"; : > "$W/r.gen"
N_FIO=0

# run_fio LABEL RESULTFILE fio-args...
run_fio() {
    local label=$1 res=$2 j t0 t1 bw io err wall
    shift 2
    N_FIO=$((N_FIO + 1))
    j="$W/fio.$N_FIO.json"
    prep
    t0=$(now)
    fio --name=seqwrite --rw=write --bs=1M --size="$FIO_SIZE" --end_fsync=1 \
        --filename="$W/fio.tmp" --output-format=json --output="$j" "$@" > "$W/fio.log" 2>&1 ||
        { cat "$W/fio.log" >&2; die "fio failed"; }
    t1=$(now)
    read -r err bw io < <(jget "$j" jobs.0.error jobs.0.write.bw_bytes jobs.0.write.io_bytes)
    [ "$err" = 0 ] || die "fio reported error $err (see $j)"
    calc '%.3f\n' "$bw / 1e6" >> "$res"
    wall=$(calc '%.3f' "$t1 - $t0")
    [ "$res" = "$W/r.fio" ] && calc '%.3f\n' "$io / 1e6 / $wall" >> "$W/r.fiowall"
    printf '  %-24s %9.1f MB %7.2f s wall  %7.1f MB/s (fio), %7.1f MB/s (wall)\n' \
        "$label" "$(calc '%.3f' "$io / 1e6")" "$wall" "$(calc '%.3f' "$bw / 1e6")" \
        "$(calc '%.3f' "$io / 1e6 / $wall")"
    rm -f -- "$W/fio.tmp"
}

# run_trex LABEL RESULTFILE trex-args...   (the store is $W/out.trex)
run_trex() {
    local label=$1 res=$2 t0 t1 bytes wall ut
    shift 2
    prep
    t0=$(now)
    if ! { TIMEFORMAT='%3U %3S'; time "$TREX" "$@" -o "$W/out.trex" > "$W/trex.log" 2>&1; } 2> "$W/time.log"; then
        cat "$W/trex.log" "$W/time.log" >&2; die "trex $1 failed"
    fi
    t1=$(now)
    "$TREX" info "$W/out.trex" --json > "$W/out.json"
    bytes=$(jget "$W/out.json" bytes)
    if [ "$bytes" != "$STORE_BYTES" ]; then
        echo "  note: $label wrote $bytes bytes, the fio size is based on $STORE_BYTES"
    fi
    wall=$(calc '%.3f' "$t1 - $t0")
    read -r ut st < "$W/time.log"
    calc '%.3f\n' "$bytes / 1e6 / $wall" >> "$res"
    printf '  %-24s %9.1f MB %7.2f s wall  %7.1f MB/s   (user %.2f s, sys %.2f s)\n' \
        "$label" "$(calc '%.3f' "$bytes / 1e6")" "$wall" "$(calc '%.3f' "$bytes / 1e6 / $wall")" "$ut" "$st"
    cp "$W/trex.log" "$W/trex.$(echo "$label" | tr -c 'a-z0-9\n' '_').log"
    rm -rf -- "$W/out.trex"
}

FIO_BUF=(--direct=0 --ioengine=psync)
FIO_DIR=(--direct=1 --ioengine=libaio --iodepth=8)
CONV=(convert "${INPUTS[@]}" --dims "$DIMS,$DIMS,$DIMS" --type f32 --bits "$BITS")
echo
echo "== runs (MB = 10^6 bytes)"
for ((r = 1; r <= RUNS; r++)); do
    echo "round $r/$RUNS"
    run_fio  "fio buffered"      "$W/r.fio"   "${FIO_BUF[@]}"
    run_trex "convert --range"   "$W/r.range" "${CONV[@]}" --range "$RANGE"
    run_fio  "fio buffered"      "$W/r.fio"   "${FIO_BUF[@]}"
    run_trex "convert auto range" "$W/r.auto" "${CONV[@]}"
    run_fio  "fio buffered"      "$W/r.fio"   "${FIO_BUF[@]}"
    run_trex "gen rt"            "$W/r.gen"   gen rt --dims "$DIMS" --steps "$STEPS" --bits "$BITS"
    run_fio  "fio direct qd8"    "$W/r.fiodirect" "${FIO_DIR[@]}"
done

# ---- summary ------------------------------------------------------------------
read -r FIO_MED _ _ < <(stats "$W/r.fio")
row() { # label file
    local n med lo hi
    n=$(wc -l < "$2")
    read -r med lo hi < <(stats "$2")
    printf '%-40s %4s %10s %8s %8s %8s\n' "$1" "$n" "$med" "$lo" "$hi" "$(calc '%.2f' "$med / $FIO_MED")"
}
echo
echo "== summary: ${DIMS}^3 x $STEPS steps, $BITS bits, $STORE_BYTES bytes per store, $RUNS rounds"
printf '%-40s %4s %10s %8s %8s %8s\n' "configuration" "runs" "median" "min" "max" "x fio"
printf '%-40s %4s %10s %8s %8s %8s\n' "" "" "MB/s" "MB/s" "MB/s" "buffered"
row "fio buffered psync bs=1M + end_fsync"  "$W/r.fio"
row "  same, by wall clock (incl. start-up)" "$W/r.fiowall"
row "fio direct libaio bs=1M iodepth=8"      "$W/r.fiodirect"
row "trex convert --range $RANGE"            "$W/r.range"
row "trex convert (automatic range)"         "$W/r.auto"
row "trex gen rt"                            "$W/r.gen"
echo
verdict() { # label file
    local med ratio
    read -r med _ _ < <(stats "$2")
    ratio=$(calc '%.2f' "$med / $FIO_MED")
    if awk "BEGIN { exit !($med >= 0.70 * $FIO_MED) }"; then v=PASS; else v=MISS; fi
    echo "  $1: $med MB/s = $ratio x -> $v"
}
echo "target: convert >= 0.70 x disk write bandwidth (fio buffered median $FIO_MED MB/s; 0.70 x = $(calc '%.1f' "0.70 * $FIO_MED") MB/s)"
verdict "convert --range" "$W/r.range"
verdict "convert auto   " "$W/r.auto"
echo
echo "done in $(( $(date +%s) - START )) s; load average now $(cut -d" " -f1-3 /proc/loadavg)"
