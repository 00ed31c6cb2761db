#!/usr/bin/env bash
# bench/bench_pairs.sh - one `trex render --repeat` two ways, alternating:
# two binaries, two option sets, or two environments.  Prints the machine,
# each way's median ms per frame over the pairs, and the median of the
# pairs' ratios B / A (this machine's speed drifts between minutes, so
# the ratio within a pair is what compares).  See bench/README.md.
set -euo pipefail

usage() {
    cat <<'EOF'
usage: bench/bench_pairs.sh [--pairs N] [--a TREX] [--b TREX] [--a-opts "OPTS"]
                            [--b-opts "OPTS"] [--a-env "VAR=V ..."] [--b-env "VAR=V ..."]
                            -- RENDER-ARGS...

Runs `TREX render RENDER-ARGS... OPTS` with A's and B's binary, options
and environment, N times each (default 6), A then B; RENDER-ARGS must
include --repeat R (each run's median is what is compared).  The
binaries default to <repo>/build/trex (both).

  bench/bench_pairs.sh --b-opts --no-skip -- STORE -t 0 --renderer slicer --repeat 3 -o /dev/null
  bench/bench_pairs.sh --b-env TREX_SLICER_R8=1 -- STORE -t 0 --renderer slicer --repeat 3 -o /dev/null
EOF
}

die() { echo "bench_pairs: $*" >&2; exit 1; }
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
N=6 TA="$REPO/build/trex" TB="" OA="" OB="" EA="" EB=""
while [ $# -gt 0 ]; do
    case "$1" in
        --pairs|--a|--b|--a-opts|--b-opts|--a-env|--b-env) [ $# -ge 2 ] || die "$1 needs a value" ;;
    esac
    case "$1" in
        --pairs) N=$2; shift 2 ;;
        --a) TA=$2; shift 2 ;;
        --b) TB=$2; shift 2 ;;
        --a-opts) OA=$2; shift 2 ;;
        --b-opts) OB=$2; shift 2 ;;
        --a-env) EA=$2; shift 2 ;;
        --b-env) EB=$2; shift 2 ;;
        --) shift; break ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown argument: $1" ;;
    esac
done
TB=${TB:-$TA}
isint "$N" || die "--pairs must be a positive integer"
[ $# -gt 0 ] || { usage >&2; die "no render arguments after --"; }
case " $* " in *" --repeat "*) ;; *) die "the render arguments need --repeat R" ;; esac
[ -x "$TA" ] && [ -x "$TB" ] || die "no trex binary at $TA or $TB"

bench_machine
echo "A           $TA render $* ${OA}${EA:+ (env $EA)}"
echo "B           $TB render $* ${OB}${EB:+ (env $EB)}"

# one run: the median ms per frame `render --repeat` prints
run() { # binary, "env", "opts", render args...
    local t=$1 en=$2 op=$3 out
    shift 3
    # shellcheck disable=SC2086 # the env and options are word lists
    out=$(env $en "$t" render "$@" $op 2>&1) || { echo "$out" >&2; die "trex render failed"; }
    ! grep -q "instead" <<< "$out" || { echo "$out" >&2; die "a renderer fell back (above)"; }
    awk '/^repeat / { print $4 }' <<< "$out"
}
: > "${TMPDIR:-/tmp}/bench_pairs.$$.a"
: > "${TMPDIR:-/tmp}/bench_pairs.$$.b"
: > "${TMPDIR:-/tmp}/bench_pairs.$$.r"
trap 'rm -f "${TMPDIR:-/tmp}"/bench_pairs.$$.*' EXIT
for i in $(seq 1 "$N"); do
    a=$(run "$TA" "$EA" "$OA" "$@")
    b=$(run "$TB" "$EB" "$OB" "$@")
    r=$(calc '%.4f' "$b / $a")
    echo "$a" >> "${TMPDIR:-/tmp}/bench_pairs.$$.a"
    echo "$b" >> "${TMPDIR:-/tmp}/bench_pairs.$$.b"
    echo "$r" >> "${TMPDIR:-/tmp}/bench_pairs.$$.r"
    printf 'pair %d  A %8.2f ms  B %8.2f ms  B/A %s\n' "$i" "$a" "$b" "$r"
done
STATS_FMT=%.2f
read -r AM _ _ < <(stats "${TMPDIR:-/tmp}/bench_pairs.$$.a")
read -r BM _ _ < <(stats "${TMPDIR:-/tmp}/bench_pairs.$$.b")
STATS_FMT=%.3f
read -r RM RL RH < <(stats "${TMPDIR:-/tmp}/bench_pairs.$$.r")
echo "median      A $AM ms, B $BM ms per frame; B/A $RM (pairs $RL .. $RH)"
