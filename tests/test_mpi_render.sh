#!/usr/bin/env bash
# tests/test_mpi_render.sh TREX - `trex render` and `trex play` across MPI
# ranks (issue 15):
# under mpirun with P = 1..4 ranks, for a framed view, an eye inside the
# volume, an orthographic one and an oblique one, the frame equals the
# single-process frame within 1/255 per channel; the ranks' bricks read add
# up to one process's (each reads only its own region); a rank that cannot
# read a brick of its region makes every rank stop, within a bounded time,
# with one line naming the rank, the file and the reason; `trex play` with
# P = 1..4 writes the frames one process writes (orbiting: regions overlap
# in several orders), reports every stage over the ranks (the network
# stage, bytes, bricks per rank) and traces a process per rank, names the
# slowed rank and the imbalance, stops every rank with one line when a
# brick of a later step is damaged, and stops cleanly on SIGINT to mpirun
# (whole PNGs, no temporaries); projections (mip, minip, average) and
# embedded surfaces composite across ranks as on one; commands that do not
# run across ranks say so.  Exit 77 without mpirun.
set -u
trex=$1
command -v mpirun > /dev/null 2>&1 || { echo "mpirun not found: skipped"; exit 77; }
w=$(mktemp -d "${TMPDIR:-/tmp}/trex-mpi-render-XXXXXX")
trap 'rm -rf "$w"' EXIT
fail=0
bad() { echo "FAIL: $*" >&2; fail=1; }
mpi() { timeout 120 mpirun --oversubscribe --allow-run-as-root -np "$@"; }
"$trex" gen rt -o "$w/rt" --dims 64 --steps 1 --brick 16 > /dev/null || exit 1
py=${TREX_PYTHON3:-python3}
same() { # a.png b.png: the largest difference of a channel, in 1/255
    "$py" -c 'import sys
from PIL import Image
a = Image.open(sys.argv[1]).convert("RGB").tobytes(); b = Image.open(sys.argv[2]).convert("RGB").tobytes()
print(max(abs(x - y) for x, y in zip(a, b)) if len(a) == len(b) else 999)' "$1" "$2"
}
# the oblique views from opposite sides see the regions (slabs, then slabs
# of slabs) overlap on screen in opposite orders
printf 'v 44 -8 -8\nv 44 72 -8\nv 44 72 72\nv 44 -8 72\nf 1 2 3\nf 1 3 4\n' > "$w/plane.obj"
views=("" "--eye 20,25,30 --at 60,50,40 --up 0,0,1" "--view -z --ortho 80"
       "--view +x --azimuth 35 --elevation 25" "--view -x --azimuth -40 --elevation -30"
       "--view +y --azimuth 130 --elevation 60" "--blend mip --view +x --azimuth 30"
       "--blend average --view -y --elevation 20" "--blend minip --view +z --azimuth 25"
       "--geometry $w/plane.obj --view +x --azimuth 25 --elevation 15"
       "--geometry $w/plane.obj --view -x --azimuth 25 --elevation 15")
names=("framed" "eye inside" "orthographic" "oblique" "oblique, the other side"
       "oblique, from above" "mip" "average" "minip" "a surface, seen from +x"
       "a surface, seen from -x")
for i in "${!views[@]}"; do
    # shellcheck disable=SC2086
    one=$("$trex" render "$w/rt" -t 0 --size 96x96 --ert 1 ${views[$i]} -o "$w/one.png") ||
        { bad "${names[$i]}: one process failed"; continue; }
    rendered=$(echo "$one" | sed -n 's/.* \([0-9]*\) of [0-9]* bricks rendered.*/\1/p')
    for p in 1 2 3 4; do
        reads=""
        # shellcheck disable=SC2086
        out=$(mpi "$p" "$trex" render "$w/rt" -t 0 --size 96x96 --ert 1 ${views[$i]} -o "$w/p.png" 2>&1) ||
            { bad "${names[$i]}, P $p: $out"; continue; }
        d=$(same "$w/one.png" "$w/p.png")
        [ "$d" -le 1 ] || bad "${names[$i]}, P $p: off by $d/255"
        if [ "$p" -gt 1 ]; then
            reads=$(echo "$out" | sed -n 's/.*bricks read per rank: //p')
            sum=0
            for r in $reads; do sum=$((sum + r)); done
            [ "$(echo "$reads" | wc -w)" -eq "$p" ] && [ "$sum" -eq "$rendered" ] ||
                bad "${names[$i]}, P $p: ranks read '$reads' bricks, one process $rendered"
        fi
        echo "${names[$i]}, P $p: off by $d/255${reads:+; bricks read per rank: $reads}"
    done
done
# a brick of rank 1's region (x index 2 or 3 of the 4 x 4 x 4 grid, P = 2)
# damaged (its payload no longer matches its checksum): every rank stops,
# rank 0 says which rank, file and why
cp -r "$w/rt" "$w/cut"
printf '\377\377\377\377\377\377\377\377' | dd of="$w/cut/s0/00000003.brick" bs=1 seek=6000 conv=notrunc status=none
start=$(date +%s)
out=$(mpi 2 "$trex" render "$w/cut" -t 0 --size 64x64 -o "$w/c.png" 2>&1)
rc=$?
took=$(( $(date +%s) - start ))
[ "$rc" -ne 0 ] && [ "$rc" -ne 124 ] || bad "a damaged brick: exit $rc"
echo "$out" | grep -q "rank 1: .*00000003.brick" || bad "a damaged brick: '$out'"
[ "$took" -lt 60 ] || bad "a damaged brick took $took s"
[ ! -e "$w/c.png" ] || bad "a damaged brick: a frame was written"
echo "a damaged brick: exit $rc in $took s: $(echo "$out" | grep 'rank 1' | head -n 1)"
# play: the frames of one process
"$trex" gen rt -o "$w/rt2" --dims 48 --steps 3 --brick 8 > /dev/null || exit 1
# (orbiting: the frames see the regions overlap in several orders)
pv="--size 64x64 --ert 1 --loop 2 --orbit 65"
# shellcheck disable=SC2086
"$trex" play "$w/rt2" $pv -q -o "$w/play1" --report "$w/rep1.json" || bad "play, one process"
for p in 1 2 3 4; do
    # shellcheck disable=SC2086
    out=$(mpi "$p" "$trex" play "$w/rt2" $pv -q -o "$w/playp$p" --report "$w/rep$p.json" \
          --trace "$w/trace$p.json" 2>&1) || { bad "play, P $p: $out"; continue; }
    n=0
    for f in "$w"/play1/*.png; do
        d=$(same "$f" "$w/playp$p/$(basename "$f")")
        [ "$d" -le 1 ] || bad "play, P $p: $(basename "$f") off by $d/255"
        n=$((n + 1))
    done
    [ "$n" -eq 6 ] && [ "$(ls "$w/playp$p" | wc -l)" -eq 6 ] || bad "play, P $p: $n frames"
    # the report over the ranks: each stage's min / median / max, the
    # network stage on every rank, the bricks each read adding up to one
    # process's; the trace: a process per rank, each with its network
    # slices
    chk=$("$py" - "$w/rep1.json" "$w/rep$p.json" "$w/trace$p.json" "$p" <<'PY'
import json, sys
one, rep, tr, P = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), json.load(open(sys.argv[3])), int(sys.argv[4])
bad = []
if P == 1:
    if "ranks" in rep: bad.append("one rank has a ranks section")
    if rep["stages"]["network"]["threads"] != 0: bad.append("one rank has a network stage")
else:
    rk = rep["ranks"]
    if rk["n"] != P: bad.append("ranks.n %d" % rk["n"])
    per = rk["per_rank"]
    if [x["rank"] for x in per] != list(range(P)): bad.append("per_rank ranks")
    if sum(x["bricks_read"] for x in per) != one["bricks_read"]:
        bad.append("bricks read %s, one process %d" % ([x["bricks_read"] for x in per], one["bricks_read"]))
    if any(x["frames"] != 6 or x["bytes_sent"] + x["bytes_received"] <= 0 for x in per): bad.append("per-rank frames or bytes")
    for s, v in rk["stages"].items():
        b = v["busy_fraction"]
        if not (0 <= b["min"] <= b["median"] <= b["max"] <= 1.05): bad.append("%s: busy %s" % (s, b))
    if rep["stages"]["network"]["threads"] != 1 or rep["stages"]["network"]["frames"] != 6: bad.append("network stage")
    if not rep["verdict"].startswith("%s on rank %d" % (rk["limit"]["stage"], rk["limit"]["rank"])): bad.append("verdict: " + rep["verdict"])
    pids = {e["pid"] for e in tr["traceEvents"]}
    if pids != set(range(1, P + 1)): bad.append("trace pids %s" % sorted(pids))
    for q in range(1, P + 1):
        if not any(e["pid"] == q and e.get("name", "").startswith("network f") for e in tr["traceEvents"]):
            bad.append("no network slices for rank %d" % (q - 1))
print("; ".join(bad) if bad else "ok")
PY
)
    [ "$chk" = ok ] || bad "play, P $p: $chk"
    echo "play, P $p: $n frames as one process's; report and trace: $chk"
done
# the rank that limits playback named, and an imbalance said so
# shellcheck disable=SC2086
out=$(mpi 3 "$trex" play "$w/rt2" $pv -o "$w/slow" --test-slow render:60@1 2>&1) || bad "play, slow rank: $out"
echo "$out" | grep -q "^bottleneck: render on rank 1: .* busy, ranks' median .*: imbalance" ||
    bad "play, slow rank: '$(echo "$out" | grep bottleneck)'"
echo "play, rank 1 slowed: $(echo "$out" | grep '^bottleneck' | cut -c1-80)"
# play: a brick of rank 2's region damaged in step 1 (its payload starts at
# 4096 + 4096 bytes; x index 5 of the
# 6 x 6 x 6 grid, P = 3): every rank stops, one line names rank and file
cp -r "$w/rt2" "$w/cut2"
printf '\377\377\377\377\377\377\377\377' | dd of="$w/cut2/s0/00000005.brick" bs=1 seek=8292 conv=notrunc status=none
start=$(date +%s)
out=$(mpi 3 "$trex" play "$w/cut2" --size 64x64 -q -o "$w/cutplay" 2>&1)
rc=$?
took=$(( $(date +%s) - start ))
[ "$rc" -ne 0 ] && [ "$rc" -ne 124 ] || bad "play, a damaged brick: exit $rc"
echo "$out" | grep -q "rank 2: .*00000005.brick: step 1 brick 5" || bad "play, a damaged brick: '$out'"
[ "$took" -lt 60 ] || bad "play, a damaged brick took $took s"
echo "play, a damaged brick: exit $rc in $took s: $(echo "$out" | grep 'rank 2' | head -n 1)"
# play: SIGINT to mpirun stops every rank; what was written is whole
mpirun --oversubscribe --allow-run-as-root -np 3 "$trex" play "$w/rt2" --size 96x96 --loop 500 -q \
    -o "$w/intr" > "$w/intr.log" 2>&1 &
job=$!
sleep 3
kill -INT "$job"
start=$(date +%s)
while kill -0 "$job" 2> /dev/null && [ $(( $(date +%s) - start )) -lt 30 ]; do sleep 0.2; done
if kill -0 "$job" 2> /dev/null; then
    bad "SIGINT: mpirun still running after 30 s"
    kill -9 "$job"
fi
wait "$job" 2> /dev/null
left=$(ls -a "$w/intr" 2> /dev/null | grep -vc '^\.\{1,2\}$\|^frame_[0-9]*\.png$')
[ "$left" -eq 0 ] || bad "SIGINT: $left stray files in the frame directory"
"$py" -c 'import glob, sys
from PIL import Image
for f in glob.glob(sys.argv[1] + "/*.png"):
    Image.open(f).load()' "$w/intr" || bad "SIGINT: a frame is not a whole PNG"
[ -z "$(pgrep -f "$w/rt2" || true)" ] || bad "SIGINT: a rank is still running"
echo "SIGINT: stopped in $(( $(date +%s) - start )) s, $(ls "$w/intr" 2> /dev/null | wc -l) whole frames"
# commands that do not run across ranks
out=$(mpi 2 "$trex" info "$w/rt" 2>&1)
[ $? -eq 2 ] && echo "$out" | grep -q "does not run across MPI ranks" || bad "info across ranks: $out"
exit $fail
