#!/usr/bin/env bash
# bench/bench_footprint.sh - how read bandwidth depends on how much memory
# the reads land in.  Runs bench/ioprobe (the reader's requests, order and
# checksums in the simplest io_uring loop) over one store with the same
# queue depth and request size and only --buffers changed, sizes in
# alternation, and prints medians and each size's median per-round ratio
# to the reader's own footprint (--buffers ring: K+1 steps).  In the same
# rounds it runs the reader itself, `trex iobench` (which gives each brick
# back once it has it: its buffers stay few) and `trex iobench --hold`
# (every brick kept until its step is done: the ring's footprint).
#
# See bench/README.md ("bench_footprint.sh") and docs/READER.md.
set -euo pipefail

usage() {
    cat <<'EOF'
usage: bench/bench_footprint.sh [--dir DIR] [--store STORE] [--rounds N]
                                [--qd QD] [--bs SIZE] [--sizes LIST] [--keep]

  --dir DIR     parent of the fresh work directory (as bench_read.sh)
  --store DIR   measure this store (default: trex gen rt --dims 512 --steps 8,
                about 1.1 GB, made in the work directory)
  --rounds N    rounds; each runs every size once (default 7)
  --qd QD       requests in flight (default 4)
  --bs SIZE     largest request (default 256k)
  --sizes LIST  buffer footprints, comma-separated: sizes with k/m/g, or
                ring (default 4m,8m,16m,32m,64m,ring)
  --keep        keep the work directory
  -h, --help    this text
EOF
}

die() { echo "bench_footprint: $*" >&2; exit 1; }

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
PARENT=""
STORE=""
ROUNDS=7
QD=4
BS=256k
SIZES="4m,8m,16m,32m,64m,ring"
KEEP=0
TREX="$REPO/build/trex"
PROBE_BIN="$REPO/build/ioprobe"

while [ $# -gt 0 ]; do
    case "$1" in
        --dir) [ $# -ge 2 ] || die "--dir needs a value"; PARENT=$2; shift 2 ;;
        --store) [ $# -ge 2 ] || die "--store needs a value"; STORE=$2; shift 2 ;;
        --rounds) [ $# -ge 2 ] || die "--rounds needs a value"; ROUNDS=$2; shift 2 ;;
        --qd) [ $# -ge 2 ] || die "--qd needs a value"; QD=$2; shift 2 ;;
        --bs) [ $# -ge 2 ] || die "--bs needs a value"; BS=$2; shift 2 ;;
        --sizes) [ $# -ge 2 ] || die "--sizes needs a value"; SIZES=$2; shift 2 ;;
        --keep) KEEP=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown argument: $1" ;;
    esac
done
isint "$ROUNDS" || die "--rounds must be a positive integer"
isint "$QD" || die "--qd must be a positive integer"
IFS=, read -r -a SIZE_LIST <<< "$SIZES"
[ ${#SIZE_LIST[@]} -gt 0 ] || die "empty --sizes"
HAVE_RING=0
for z in "${SIZE_LIST[@]}"; do
    [ "$z" = ring ] && HAVE_RING=1
    case "$z" in ring|[0-9]*) ;; *) die "--sizes: '$z' is not a size or ring" ;; esac
done
[ -x "$PROBE_BIN" ] || die "no ioprobe at $PROBE_BIN (build it: make -C build ioprobe)"
[ -x "$TREX" ] || die "no trex binary at $TREX"
if [ -n "$STORE" ]; then
    [ -f "$STORE/manifest" ] || die "--store $STORE: not a trex store (no manifest)"
    STORE=$(cd "$STORE" && pwd)
fi
"$PROBE_BIN" --help > /dev/null

bench_workdir trex-footprint
START=$(date +%s)
echo "== machine"
bench_machine
bench_disk "${STORE:-$W}"
echo "commit      $(git -C "$REPO" rev-parse --short HEAD 2>/dev/null || echo unknown)"
echo "load        $(cut -d" " -f1-3 /proc/loadavg) (1/5/15 min)"
DROP=0
if { echo 1 > /proc/sys/vm/drop_caches; } 2>/dev/null; then DROP=1; fi

echo
echo "== setup (not measured)"
if [ -z "$STORE" ]; then
    [ "$FSAVAIL" -ge $((1200 * 1024 + 512 * 1024)) ] ||
        die "need about 1.7 GiB free under $W, have $((FSAVAIL / 1048576)) GiB"
    "$TREX" gen rt -o "$W/rt.trex" --dims 512 --steps 8 --bits 8 > "$W/setup.log" 2>&1 ||
        { cat "$W/setup.log" >&2; die "trex gen rt failed"; }
    STORE="$W/rt.trex"
fi
echo "store       $STORE"
echo "method      $ROUNDS rounds; each runs, in turn, $PROBE_BIN STORE --qd $QD --request-size $BS"
echo "            --buffers SIZE for every size of {$SIZES}, then trex iobench STORE --qd $QD"
echo "            --request-size $BS --runs 1, without and with --hold (sync and drop_caches before"
echo "            each run$([ "$DROP" = 1 ] || echo ": not writable, not dropped")); MB = 10^6 bytes of slot data"

echo
echo "== runs"
for ((r = 1; r <= ROUNDS; r++)); do
    line="round $r/$ROUNDS:"
    ring=""
    for z in "${SIZE_LIST[@]}"; do
        sync
        if [ "$DROP" = 1 ]; then echo 1 > /proc/sys/vm/drop_caches; fi
        o=$("$PROBE_BIN" "$STORE" --qd "$QD" --request-size "$BS" --buffers "$z" 2> "$W/probe.err") ||
            { cat "$W/probe.err" >&2; die "ioprobe failed (--buffers $z)"; }
        [ ! -s "$W/probe.err" ] || sed 's/^/  stderr: /' "$W/probe.err" >&2
        mb=$(echo "$o" | awk '{ print $1 }')
        mib=$(echo "$o" | sed -n 's/.*(\([0-9.]*\) MiB).*/\1/p')
        echo "$mb" >> "$W/r.$z"
        echo "$mib" > "$W/mib.$z"
        [ "$z" = ring ] && ring=$mb
        line="$line $z $mb"
    done
    for h in give hold; do
        sync
        if [ "$DROP" = 1 ]; then echo 1 > /proc/sys/vm/drop_caches; fi
        "$TREX" iobench "$STORE" --qd "$QD" --request-size "$BS" --runs 1 --json \
            $([ "$h" = hold ] && echo --hold) > "$W/ib.json" 2> "$W/ib.err" ||
            { cat "$W/ib.err" >&2; die "trex iobench failed"; }
        # file bytes over the reader's time, as bench_read.sh
        mb=$(awk 'match($0, /"device_bytes": *[0-9]+/) { split(substr($0, RSTART, RLENGTH), a, ":"); d = a[2] }
                  match($0, /"seconds": *\[[0-9.eE+-]+/) { split(substr($0, RSTART, RLENGTH), a, "["); t = a[2] }
                  END { if (t > 0) printf "%.1f\n", d / 1e6 / t }' "$W/ib.json")
        bufs=$(sed -n 's/.*"max_buffers_held": *\([0-9]*\).*/\1/p' "$W/ib.json" | head -n 1)
        [ -n "$mb" ] || die "no MB/s in trex iobench's JSON"
        echo "$mb" >> "$W/r.trex-$h"
        echo "$bufs" >> "$W/b.trex-$h"
        line="$line trex-$h $mb ($bufs buffers)"
    done
    calc '%.4f\n' "$(tail -n 1 "$W/r.trex-give") / $(tail -n 1 "$W/r.trex-hold")" >> "$W/q.give_hold"
    if [ "$HAVE_RING" = 1 ]; then
        for z in "${SIZE_LIST[@]}"; do
            calc '%.4f\n' "$(tail -n 1 "$W/r.$z") / $ring" >> "$W/q.$z"
        done
    fi
    echo "$line"
done


echo
echo "== summary (qd $QD, request size $BS, $ROUNDS rounds)"
printf '%-8s %10s %10s %10s %10s %10s\n' "buffers" "MiB" "MB/s" "min" "max" "/ ring"
for z in "${SIZE_LIST[@]}"; do
    read -r lo hi < <(sort -g "$W/r.$z" | awk 'NR == 1 { lo = $1 } { hi = $1 } END { print lo, hi }')
    q=nan
    [ "$HAVE_RING" = 1 ] && q=$(median < "$W/q.$z")
    printf '%-8s %10s %10.1f %10.1f %10.1f %10.2f\n' "$z" "$(cat "$W/mib.$z")" \
        "$(median < "$W/r.$z")" "$lo" "$hi" "$q"
done
for h in give hold; do
    read -r lo hi < <(sort -g "$W/r.trex-$h" | awk 'NR == 1 { lo = $1 } { hi = $1 } END { print lo, hi }')
    printf '%-10s %8s %10.1f %10.1f %10.1f %10s\n' "trex-$h" "$(sort -g "$W/b.trex-$h" | tail -n 1)b" \
        "$(median < "$W/r.trex-$h")" "$lo" "$hi" "-"
done
echo
echo "/ ring: median of the per-round ratios to --buffers ring (the reader's footprint, K+1 = 3 steps)"
echo "trex-give: trex iobench (each brick given back once it has it); trex-hold: with --hold;"
echo "           NNb = most slot buffers in use (max_buffers_held); median per-round ratio"
echo "           give / hold: $(median < "$W/q.give_hold")"
echo "done in $(( $(date +%s) - START )) s"
