#!/usr/bin/env bash
# bench_first_frame.sh: how long `trex play -o DIR` takes to its first
# frame on disk, and to the end, for two trex binaries side by side,
# interleaved round by round, the page cache dropped before each run
# (cold, as a user's first look at a series is).  The first frame is
# timed from outside: the moment frame_000000.png appears (polled every
# 2 ms by one python process), so any binary can be measured, whatever
# its report says.
# Prints each binary's medians, the ratio B / A, and B's own report of
# its start-up and first frame; then B's two parts of a first frame alone
# (the first step's bricks read cold: play --steps 0 --read-only, timed
# from outside; one frame rendered from memory: render -t 0 --repeat 3
# --reprepare, its median whole frame) and the first frame over their
# sum, whose target is <= 1.5 (and <= 1 s for the 1024^3 store).
#
#   bench/bench_first_frame.sh --a OLD/trex --b build/trex [--rounds 5]
#                              [--dims 512] [--steps 4] [--brick 128]
#                              [--size 512x512] [--dir DIR] [--keep]
set -euo pipefail
REPO=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=common.sh
. "$REPO/bench/common.sh"
A="" B="$REPO/build/trex" ROUNDS=5 DIMS=512 STEPS=4 BRICK=128 SIZE=512x512 KEEP=0 PARENT=""
while [ $# -gt 0 ]; do
    case $1 in
    --a) A=$2; shift 2 ;;
    --b) B=$2; shift 2 ;;
    --rounds) ROUNDS=$2; shift 2 ;;
    --dims) DIMS=$2; shift 2 ;;
    --steps) STEPS=$2; shift 2 ;;
    --brick) BRICK=$2; shift 2 ;;
    --size) SIZE=$2; shift 2 ;;
    --dir) PARENT=$2; shift 2 ;;
    --keep) KEEP=1; shift ;;
    -h | --help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "bench_first_frame: unknown option $1" >&2; exit 2 ;;
    esac
done
[ -x "$A" ] && [ -x "$B" ] || { echo "bench_first_frame: --a and --b must be trex binaries" >&2; exit 2; }
isint "$ROUNDS" && isint "$DIMS" && isint "$STEPS" && isint "$BRICK" ||
    { echo "bench_first_frame: bad number" >&2; exit 2; }
PY=${TREX_PYTHON3:-python3}
bench_workdir trex-first
bench_machine
bench_disk "$W"
"$B" gen rt -o "$W/s" --dims "$DIMS" --steps "$STEPS" --brick "$BRICK" > /dev/null
echo "store: rt ${DIMS}^3 x $STEPS, ${BRICK}^3 bricks; play --size $SIZE -o DIR, page cache dropped"
now() { date +%s.%N; }
# one run: "first total" in seconds.  One python process starts trex and
# polls for the first frame every 2 ms (a stat, no fork: a shell loop
# forking sleep every 5 ms took a fifth of a core from the 2 here and
# made the first frame 0.3 s later)
run() { # binary tag
    rm -rf "$W/out"
    bench_drop_caches || true
    "$PY" - "$1" "$W/s" "$SIZE" "$W/out" "$W/$2.json" <<'PY'
import os, subprocess, sys, time
trex, store, size, out, rep = sys.argv[1:6]
png = os.path.join(out, "frame_000000.png")
t0 = time.monotonic()
p = subprocess.Popen([trex, "play", store, "--size", size, "-o", out, "-q", "--report", rep])
first = None
while p.poll() is None:
    if first is None and os.path.exists(png):
        first = time.monotonic()
    time.sleep(0.002)
t = time.monotonic()
if p.returncode != 0:
    sys.exit("bench_first_frame: %s play failed (%d)" % (trex, p.returncode))
print("%.4f %.4f" % ((first or t) - t0, t - t0))
PY
}
: > "$W/a.txt"
: > "$W/b.txt"
for _ in $(seq "$ROUNDS"); do
    run "$A" a >> "$W/a.txt"
    run "$B" b >> "$W/b.txt"
done
# B's parts: the first step read alone (cold), one frame from memory
: > "$W/read.txt"
: > "$W/render.txt"
for _ in $(seq "$ROUNDS"); do
    bench_drop_caches || true
    t0=$(now)
    "$B" play "$W/s" --size "$SIZE" --steps 0 --read-only -q > /dev/null
    t=$(now)
    awk -v a="$t0" -v e="$t" 'BEGIN { printf "%.4f\n", e - a }' >> "$W/read.txt"
    "$B" render "$W/s" -t 0 --size "$SIZE" -o "$W/x.png" --repeat 3 --reprepare > "$W/render.log" 2>&1 ||
        { cat "$W/render.log" >&2; exit 1; }
    grep -m1 '^repeat ' "$W/render.log" | awk '{ for (i = 1; i < NF; i++) if ($i == "median") { print $(i + 1) / 1000; exit } }' >> "$W/render.txt"
done
"$PY" - "$W" "$DIMS" <<'PY'
import json, statistics, sys, os
W = sys.argv[1]
def med(f, k):
    return statistics.median(float(l.split()[k]) for l in open(os.path.join(W, f)))
fa, fb, ta, tb = med("a.txt", 0), med("b.txt", 0), med("a.txt", 1), med("b.txt", 1)
print("A: first frame %.3f s, all frames %.3f s (medians)" % (fa, ta))
print("B: first frame %.3f s, all frames %.3f s (medians)" % (fb, tb))
print("B / A: first frame %.2f, all frames %.2f" % (fb / fa, tb / ta))
r = json.load(open(os.path.join(W, "b.json")))
if "first_frame_s" in r:
    print("B's last report: start-up %.3f s, first frame %.3f s after the command, playback %.3f s"
          % (r["startup_s"], r["first_frame_from_command_s"], r["wall_s"]))
rd = statistics.median(float(l) for l in open(os.path.join(W, "read.txt")))
rn = statistics.median(float(l) for l in open(os.path.join(W, "render.txt")))
print("B's parts (medians): step 0 read cold %.3f s (play --steps 0 --read-only, from outside), "
      "one frame from memory %.3f s (render --repeat 3 --reprepare)" % (rd, rn))
ratio = fb / (rd + rn)
print("target: first frame <= 1.5 x (read + render) = %.3f s: %.3f s, ratio %.2f: %s"
      % (1.5 * (rd + rn), fb, ratio, "PASS" if ratio <= 1.5 else "MISS"))
if int(sys.argv[2]) >= 1024:
    print("target: first frame <= 1 s at 1024^3: %.3f s: %s" % (fb, "PASS" if fb <= 1 else "MISS"))
PY
