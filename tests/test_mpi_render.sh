#!/usr/bin/env bash
# tests/test_mpi_render.sh TREX - `trex render` across MPI ranks (issue 15):
# under mpirun with P = 1..4 ranks, for a framed view, an eye inside the
# volume, an orthographic one and an oblique one, the frame equals the
# single-process frame within 1/255 per channel; the ranks' bricks read add
# up to one process's (each reads only its own region); a rank that cannot
# read a brick of its region makes every rank stop, within a bounded time,
# with one line naming the rank, the file and the reason; commands that do
# not run across ranks say so.  Exit 77 without mpirun.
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
views=("" "--eye 20,25,30 --at 60,50,40 --up 0,0,1" "--view -z --ortho 80" "--view +x --azimuth 35 --elevation 25")
names=("framed" "eye inside" "orthographic" "oblique")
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
# commands that do not run across ranks
out=$(mpi 2 "$trex" info "$w/rt" 2>&1)
[ $? -eq 2 ] && echo "$out" | grep -q "does not run across MPI ranks" || bad "info across ranks: $out"
exit $fail
