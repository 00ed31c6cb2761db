#!/usr/bin/env bash
# bench/bench_composite_mpi.sh [--icet] [RUNS] - trex's compositing across
# MPI ranks (composite/mpi.c: radix-k, binary swap for powers of two) for
# P = 2 and 4 ranks on 512^2, 1024^2 and 2048^2 frames of overlapping
# translucent discs, one per rank (bench/composite_mpi.c): the median and
# min ms per frame over RUNS runs (default 7) and the bytes sent per frame;
# and IceT's (2.2, from Debian's paraview) on the same images in the same
# run, taking turns with trex, with the ratio of the medians and the
# largest difference between the two results.  IceT comes from
# paraview-dev where it is installed; with --icet, where it is not, the
# paraview and paraview-dev packages are downloaded (apt-get download, no
# installation) and unpacked under build-icet/root.  Prints the machine
# first.  On this 2-core machine P = 4 is oversubscribed: its times say
# what the code costs, not what four nodes would take.
set -euo pipefail
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
ICET=0
if [ "${1:-}" = --icet ]; then ICET=1; shift; fi
RUNS=${1:-7}
isint "$RUNS" || { echo "usage: bench/bench_composite_mpi.sh [--icet] [RUNS]" >&2; exit 2; }
command -v mpirun > /dev/null || { echo "bench_composite_mpi: no mpirun" >&2; exit 1; }
BIN=$REPO/build/composite_mpi
if [ "$ICET" = 1 ]; then
    # a build of its own, with IceT: the system's, or the packages unpacked
    B=$REPO/build-icet
    root=""
    if [ ! -f /usr/include/paraview-5.11/vtkicet/src/include/IceT.h ]; then
        root=$B/root
        if [ ! -f "$root/usr/include/paraview-5.11/vtkicet/src/include/IceT.h" ]; then
            mkdir -p "$B/debs" "$root"
            (cd "$B/debs" && apt-get download paraview paraview-dev > /dev/null) ||
                { echo "bench_composite_mpi: cannot download paraview, paraview-dev" >&2; exit 1; }
            for d in "$B"/debs/*.deb; do dpkg -x "$d" "$root"; done
        fi
    fi
    cmake -S "$REPO" -B "$B" -DCMAKE_BUILD_TYPE=Release -DTREX_ICET_ROOT="$root" > "$B.cmake.log" 2>&1 ||
        { echo "bench_composite_mpi: cmake failed ($B.cmake.log)" >&2; exit 1; }
    grep -q "IceT for bench" "$B.cmake.log" ||
        { echo "bench_composite_mpi: IceT not found by cmake ($B.cmake.log)" >&2; exit 1; }
    cmake --build "$B" --target composite_mpi -j"$(nproc)" > /dev/null
    BIN=$B/composite_mpi
fi
[ -x "$BIN" ] || { echo "bench_composite_mpi: build the project with MPI first ($BIN)" >&2; exit 1; }
bench_machine
for p in 2 4; do
    mpirun --oversubscribe --allow-run-as-root -np "$p" "$BIN" "$RUNS"
done
