#!/usr/bin/env bash
# bench/bench_composite_mpi.sh - trex's compositing across MPI ranks
# (composite/mpi.c: radix-k, binary swap for powers of two) for P = 2 and 4
# ranks on 512^2, 1024^2 and 2048^2 frames of overlapping translucent discs,
# one per rank (build/composite_mpi): the median and min ms per frame over
# RUNS runs and the bytes sent per frame.  Prints the machine first.  On
# this 2-core machine P = 4 is oversubscribed: its times say what the code
# costs, not what four nodes would take.  (Issue 15 asks for IceT on the
# same images beside it: Debian's paraview package ships IceT 2.2; not
# installed here yet -- see bench/README.md.)
set -euo pipefail
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
RUNS=${1:-7}
isint "$RUNS" || { echo "usage: bench/bench_composite_mpi.sh [RUNS]" >&2; exit 2; }
BIN=$REPO/build/composite_mpi
[ -x "$BIN" ] || { echo "bench_composite_mpi: build the project with MPI first ($BIN)" >&2; exit 1; }
command -v mpirun > /dev/null || { echo "bench_composite_mpi: no mpirun" >&2; exit 1; }
bench_machine
for p in 2 4; do
    mpirun --oversubscribe --allow-run-as-root -np "$p" "$BIN" "$RUNS"
done
