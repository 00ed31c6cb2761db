#!/bin/sh
# tests/mpi_run.sh P PROGRAM [ARGS...] - PROGRAM under Open MPI's mpirun with
# P ranks on this machine (oversubscribed: it has fewer cores; as root too,
# as CI runs).  Exit 77 (CTest: skipped) where no launcher is installed.
command -v mpirun > /dev/null 2>&1 || { echo "mpirun not found: skipped"; exit 77; }
p=$1
shift
exec mpirun --oversubscribe --allow-run-as-root -np "$p" "$@"
