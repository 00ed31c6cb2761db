#!/usr/bin/env bash
# bench_ab.sh: two trex binaries side by side on one store, interleaved
# round by round: read bandwidth (trex iobench, O_DIRECT, page cache
# dropped), render time (trex render --repeat, median per frame) and
# playback rate (trex play of the whole series through the pipeline).
# Prints each binary's medians over the rounds and the ratio B / A, for
# checking that a change did not make the reader or the ray caster slower.
#
#   bench/bench_ab.sh --a OLD/trex --b build/trex [--rounds 7] [--dims 384]
#                     [--steps 8] [--size 768x768] [--step 1] [--opts "ARGS"]
#                     [--store STORE [-t STEP]] [--dir DIR] [--keep]
# --opts: view options both binaries take, for render and play (e.g. an
# explicit --tf and --eye/--at where the defaults changed between them).
# --step: the sample distance of render and play.
# --store: this store instead of a generated one (never written or
# removed), its step STEP rendered (default 0); e.g. the Colin27 store of
# bench_render_vtk.sh --colin27 --keep.
# --gen a|b: which binary writes the store (default b; a when B writes a
# manifest A cannot read, e.g. a newer key).
set -euo pipefail
REPO=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=common.sh
. "$REPO/bench/common.sh"
A="" B="$REPO/build/trex" ROUNDS=7 DIMS=384 STEPS=8 SIZE=768x768 KEEP=0 PARENT="" OPTS="" GEN=b
STORE="" TSTEP="" DSTEP=1
while [ $# -gt 0 ]; do
    case $1 in
    --a) A=$2; shift 2 ;;
    --b) B=$2; shift 2 ;;
    --rounds) ROUNDS=$2; shift 2 ;;
    --dims) DIMS=$2; shift 2 ;;
    --steps) STEPS=$2; shift 2 ;;
    --size) SIZE=$2; shift 2 ;;
    --opts) OPTS=$2; shift 2 ;;
    --gen) GEN=$2; shift 2 ;;
    --store) STORE=$2; shift 2 ;;
    -t) TSTEP=$2; shift 2 ;;
    --step) DSTEP=$2; shift 2 ;;
    --dir) PARENT=$2; shift 2 ;;
    --keep) KEEP=1; shift ;;
    -h | --help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "bench_ab: unknown option $1" >&2; exit 2 ;;
    esac
done
[ -x "$A" ] && [ -x "$B" ] || { echo "bench_ab: --a and --b must be trex binaries" >&2; exit 2; }
isint "$ROUNDS" && isint "$DIMS" && isint "$STEPS" || { echo "bench_ab: bad number" >&2; exit 2; }
[ -z "$TSTEP" ] || isint "$TSTEP" || { echo "bench_ab: bad -t" >&2; exit 2; }
[ -z "$STORE" ] || [ -f "$STORE/manifest" ] || { echo "bench_ab: $STORE: not a brick store" >&2; exit 2; }
[ -n "$TSTEP" ] || { [ -n "$STORE" ] && TSTEP=0 || TSTEP=3; }
bench_workdir trex-ab
bench_machine
bench_disk "$W"
echo "binaries    A = $A"
echo "            B = $B"
if [ -n "$STORE" ]; then
    S=$STORE
    echo "store       $S ($(du -sh "$S" | cut -f1)); render step $TSTEP at $SIZE (the SIMD ray caster), sample distance $DSTEP; $ROUNDS rounds, A and B alternating"
else
    S=$W/s
    GENBIN=$B; [ "$GEN" = a ] && GENBIN=$A
    "$GENBIN" gen rt -o "$S" --dims "$DIMS" --steps "$STEPS" --bits 8 > /dev/null
    echo "store       written by $(echo "$GEN" | tr ab AB): rt ${DIMS}^3 x $STEPS steps, 8 bits ($(du -sh "$S" | cut -f1)); render $SIZE (the SIMD ray caster), step $TSTEP, sample distance $DSTEP; $ROUNDS rounds, A and B alternating"
fi
[ -z "$OPTS" ] || echo "options     $OPTS (render and play)"
read_mbps() { "$1" iobench "$S" --runs 1 --json | sed -n 's/.*"mbps_median": \([0-9.]*\).*/\1/p' | head -n 1; }
# shellcheck disable=SC2086 # OPTS is a list of words
play_fps() { "$1" play "$S" --size "$SIZE" --step "$DSTEP" $OPTS -q --report "$W/r.json" > /dev/null &&
    sed -n 's/.*"frames_per_s": \([0-9.]*\).*/\1/p' "$W/r.json"; }
# shellcheck disable=SC2086
render_ms() { "$1" render "$S" -t "$TSTEP" --size "$SIZE" --step "$DSTEP" $OPTS --repeat 5 -o "$W/x.png" |
    sed -n 's/^repeat 5: median \([0-9.]*\) ms.*/\1/p'; }
: > "$W/ra"; : > "$W/rb"; : > "$W/ma"; : > "$W/mb"; : > "$W/pa"; : > "$W/pb"
for ((i = 0; i < ROUNDS; i++)); do
    if ((i % 2)); then first=B; else first=A; fi # alternate who goes first
    for who in $first $([ $first = A ] && echo B || echo A); do
        bin=$A; [ $who = B ] && bin=$B
        low=$(echo $who | tr AB ab)
        read_mbps "$bin" >> "$W/r$low"
        render_ms "$bin" >> "$W/m$low"
        play_fps "$bin" >> "$W/p$low"
    done
done
ra=$(median < "$W/ra") rb=$(median < "$W/rb") ma=$(median < "$W/ma") mb=$(median < "$W/mb")
pa=$(median < "$W/pa") pb=$(median < "$W/pb")
printf '%-26s %12s %12s %10s\n' "" "A" "B" "B / A"
printf '%-26s %12s %12s %10s\n' "read MB/s (median)" "$ra" "$rb" "$(calc %.3f "$rb / $ra")"
printf '%-26s %12s %12s %10s\n' "render ms/frame (median)" "$ma" "$mb" "$(calc %.3f "$mb / $ma")"
printf '%-26s %12s %12s %10s\n' "play frames/s (median)" "$pa" "$pb" "$(calc %.3f "$pb / $pa")"
echo "read  A: $(tr '\n' ' ' < "$W/ra")"
echo "read  B: $(tr '\n' ' ' < "$W/rb")"
echo "render A: $(tr '\n' ' ' < "$W/ma")"
echo "render B: $(tr '\n' ' ' < "$W/mb")"
echo "play A: $(tr '\n' ' ' < "$W/pa")"
echo "play B: $(tr '\n' ' ' < "$W/pb")"
