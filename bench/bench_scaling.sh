#!/usr/bin/env bash
# bench/bench_scaling.sh [RUNS] - the measurements docs/SCALING.md's model
# is fitted to, and its check, in one run on this machine:
#   read    trex iobench on a 256^3 x 4 series (32^3 bricks): one rank's
#           read bandwidth (MB/s, median of RUNS)
#   render  trex play of that series at 512^2, one process, 2 threads: the
#           samples per frame and the render stage's busy thread-seconds
#           per sample
#   network bench/composite_mpi (trex only) for P = 2, 4 at 512^2..2048^2:
#           the compositing time per frame, to fit a cost per round and per
#           pixel
#   check   trex play under mpirun for P = 1, 2, 4 (2, 1, 1 render threads
#           per rank: P = 4 oversubscribes the 2 cores): frames/s and the
#           ranks' render and network ms per frame
# then bench/scaling_model.py fits the model, prints the check (model
# against measured for P = 1, 2, 4) and the predictions for 64 and 1024
# ranks.  Prints the machine first.
set -euo pipefail
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
RUNS=${1:-5}
isint "$RUNS" || { echo "usage: bench/bench_scaling.sh [RUNS]" >&2; exit 2; }
TREX=$REPO/build/trex
COMP=$REPO/build/composite_mpi
PY=${TREX_PYTHON3:-python3}
[ -x "$TREX" ] && [ -x "$COMP" ] || { echo "bench_scaling: build the project with MPI first" >&2; exit 1; }
command -v mpirun > /dev/null || { echo "bench_scaling: no mpirun" >&2; exit 1; }
mpi() { mpirun --oversubscribe --allow-run-as-root -np "$@"; }
# (playback: a rank's threads on every CPU, not the one core mpirun binds
# it to by default)
mpi_free() { mpirun --oversubscribe --allow-run-as-root --bind-to none -np "$@"; }
bench_workdir scaling
bench_machine
"$TREX" gen rt -o "$W/s" --dims 256 --steps 4 --brick 32 > /dev/null
"$TREX" iobench "$W/s" --runs "$RUNS" --json > "$W/io.json"
"$TREX" play "$W/s" --size 512x512 --loop 2 --threads 2 -q --report "$W/render.json"
mpi 2 "$COMP" "$RUNS" > "$W/comp2.txt"
mpi 4 "$COMP" "$RUNS" > "$W/comp4.txt"
for p in 1 2 4; do
    t=$((p == 1 ? 2 : 1))
    mpi_free "$p" "$TREX" play "$W/s" --size 512x512 --loop 2 --threads "$t" -q --report "$W/play$p.json"
done
"$PY" "$REPO/bench/scaling_model.py" "$W"
