# shellcheck shell=bash
# Shared by the bench/*.sh scripts (sourced, not run).

# bench_workdir PREFIX: a fresh work directory W under $PARENT, removed on
# exit unless KEEP=1.  Without PARENT: $TMPDIR (or /tmp) when it is on the
# same file system as the repository ($REPO), else $REPO/bench-out (removed
# again if this run made it), so the disk measured is the repository's.
bench_workdir() {
    MADE_BENCH_OUT=""
    if [ -z "${PARENT:-}" ]; then
        local tmp=${TMPDIR:-/tmp}
        if [ -d "$tmp" ] && [ "$(stat -c %d "$tmp")" = "$(stat -c %d "$REPO")" ]; then
            PARENT=$tmp
        else
            PARENT="$REPO/bench-out"
            [ -d "$PARENT" ] || MADE_BENCH_OUT=$PARENT
        fi
    fi
    mkdir -p "$PARENT"
    W=$(mktemp -d "$PARENT/$1.XXXXXX")
    W=$(cd "$W" && pwd)
    trap bench_cleanup EXIT
    trap 'exit 130' INT
    trap 'exit 143' TERM
}

bench_cleanup() {
    local rc=$?
    set +e
    # a script's own undo (restoring a system setting), when it defines one
    if declare -F bench_on_exit > /dev/null; then bench_on_exit; fi
    if [ "${KEEP:-0}" = 1 ]; then
        echo "kept $W"
    else
        rm -rf -- "$W"
        [ -n "$MADE_BENCH_OUT" ] && rmdir -- "$MADE_BENCH_OUT" 2>/dev/null
    fi
    exit $rc
}

# bench_machine: the lines every benchmark starts its report with.
bench_machine() {
    echo "date        $(date -u '+%Y-%m-%d %H:%M:%S UTC')"
    echo "kernel      $(uname -r) ($(uname -m))"
    echo "cpus        $(nproc) online; model: $(grep -m1 -E '^(model name|Model|cpu model)' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ *//' || true)"
    echo "memory      $(awk '/^MemTotal/ { printf "%.1f GiB total", $2 / 1048576 } /^MemAvailable/ { printf ", %.1f GiB available", $2 / 1048576 }' /proc/meminfo)"
}

# bench_disk DIR: file system, mount and device of DIR; sets FSDEV and
# FSAVAIL (KiB free).
bench_disk() {
    local fstype fsmnt
    read -r FSDEV fstype FSAVAIL fsmnt < <(df -T -P -k "$1" | awk 'NR == 2 { print $1, $2, $5, $7 }')
    echo "filesystem  $fstype on $FSDEV mounted at $fsmnt, $(awk -v k="$FSAVAIL" 'BEGIN { printf "%.1f", k / 1048576 }') GiB free"
    if command -v findmnt >/dev/null 2>&1; then
        echo "mount       $(findmnt -n -o SOURCE,FSTYPE,OPTIONS -T "$1" || true)"
    fi
    if command -v lsblk >/dev/null 2>&1 && [ -b "$FSDEV" ]; then
        echo "device      $(lsblk -d -n -o NAME,SIZE,ROTA,MODEL "$FSDEV" 2>/dev/null | sed 's/  */ /g' || true) (NAME SIZE ROTA MODEL)"
    fi
}

# bench_drop_caches: sync and drop the page cache; fails (quietly) where
# /proc/sys/vm/drop_caches is not writable (not root).
bench_drop_caches() {
    sync
    { echo 3 > /proc/sys/vm/drop_caches; } 2> /dev/null
}

# Small helpers the scripts share.
isint() { case "$1" in ''|*[!0-9]*) return 1 ;; *) [ "$1" -gt 0 ] ;; esac; }
istriple() { awk -v v="$1" 'BEGIN { n = split(v, p, ","); if (n != 3) exit 1
    for (i = 1; i <= 3; i++) if (p[i] !~ /^[-+]?[0-9]*\.?[0-9]+([eE][-+]?[0-9]+)?$/) exit 1 }'; }
calc() { awk "BEGIN { printf \"$1\", $2 }"; }
# JSON fields and statistics: bench/benchlib.py, the one helper (stdlib
# Python).  jget FILE PATH... (dotted paths); jeval FILE EXPR (Python over
# `d`); stats [FILE] -> "median min max" in STATS_FMT (default %.6f); med
# [FILE] -> the median alone; median (stdin) -> the median, %.3f.
BENCHLIB="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/benchlib.py"
jget() { python3 "$BENCHLIB" jget "$@"; }
jeval() { python3 "$BENCHLIB" jeval "$@"; }
stats() { python3 "$BENCHLIB" stats "${1:--}" "${STATS_FMT:-%.6f}"; }
med() { stats "$@" | awk '{ print $1 }'; }
median() { python3 "$BENCHLIB" median; }

# busy: the fraction of all CPUs that other processes used over 2 s.
busy() {
    local a b
    # /proc/stat cpu: user nice system idle iowait irq softirq steal
    a=$(awk '/^cpu / { print $2 + $3 + $4 + $7 + $8 + $9, $5 + $6; exit }' /proc/stat)
    sleep 2
    b=$(awk '/^cpu / { print $2 + $3 + $4 + $7 + $8 + $9, $5 + $6; exit }' /proc/stat)
    awk -v a="$a" -v b="$b" 'BEGIN { split(a, x, " "); split(b, y, " ")
        u = y[1] - x[1]; i = y[2] - x[2]; f = 0; if (u + i > 0) f = u / (u + i)
        printf "%.2f\n", f }'
}

# wait_idle: prints busy's fraction; with WAIT=1 first waits (up to 15 min)
# until it is below MAXBUSY.
wait_idle() {
    local b waited=0
    b=$(busy)
    [ "$WAIT" = 1 ] || { echo "$b"; return; }
    while awk -v b="$b" -v m="$MAXBUSY" 'BEGIN { exit !(b >= m) }'; do
        if [ "$waited" -ge 900 ]; then
            echo "warning: machine still $b busy after 15 min; going on" >&2
            break
        fi
        [ "$waited" = 0 ] && echo "  (waiting: other processes use $b of the CPUs; want < $MAXBUSY)" >&2
        sleep 8
        waited=$((waited + 10))
        b=$(busy)
    done
    echo "$b"
}

# bench_need_vtk NAME: python3 with VTK 9 and numpy, xvfb-run, Xvfb, xauth
# and awk, or say everything that is missing at once (with what the caller
# put in MISSING / PKGS first); as root, unless INSTALL=0, installs the
# missing Debian packages and runs the script again (ARGS: its arguments).
# Sets PY (the caller's PY: the python to try first).
bench_need_vtk() {
    local p
    MISSING=(${MISSING[@]+"${MISSING[@]}"})
    PKGS=(${PKGS[@]+"${PKGS[@]}"})
    has_mods() { "$1" -c 'import numpy, vtkmodules.vtkRenderingVolume' >/dev/null 2>&1; }
    if [ -n "$PY" ]; then
        command -v "$PY" >/dev/null 2>&1 || die "--python / \$PYTHON: no such program: $PY"
        PYCANDS=("$PY")
    else
        PYCANDS=()
        for p in /usr/bin/python3 python3; do command -v "$p" >/dev/null 2>&1 && PYCANDS+=("$p"); done
        [ ${#PYCANDS[@]} -gt 0 ] || { MISSING+=("python3"); PKGS+=(python3); }
    fi
    PYOK=""
    for p in ${PYCANDS[@]+"${PYCANDS[@]}"}; do
        if has_mods "$p"; then PYOK=$p; break; fi
    done
    if [ -z "$PYOK" ] && [ ${#PYCANDS[@]} -gt 0 ]; then
        p=${PYCANDS[0]}
        "$p" -c 'import vtkmodules.vtkRenderingVolume' >/dev/null 2>&1 ||
            { MISSING+=("python module vtk for $p (tried: ${PYCANDS[*]})"); PKGS+=(python3-vtk9); }
        "$p" -c 'import numpy' >/dev/null 2>&1 ||
            { MISSING+=("python module numpy for $p"); PKGS+=(python3-numpy); }
    fi
    command -v xvfb-run >/dev/null 2>&1 || { MISSING+=("xvfb-run"); PKGS+=(xvfb); }
    command -v Xvfb >/dev/null 2>&1 || { MISSING+=("Xvfb"); PKGS+=(xvfb); }
    command -v xauth >/dev/null 2>&1 || { MISSING+=("xauth (xvfb-run needs it)"); PKGS+=(xauth); }
    command -v awk >/dev/null 2>&1 || { MISSING+=("awk"); PKGS+=(gawk); }
    if [ ${#MISSING[@]} -gt 0 ] && [ "$INSTALL" = 1 ] && [ "$(id -u)" = 0 ] &&
        command -v apt-get >/dev/null 2>&1; then
        echo "$1: installing: $(printf '%s\n' "${PKGS[@]}" | sort -u | tr '\n' ' ')" >&2
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
            $(printf '%s\n' "${PKGS[@]}" | sort -u) >&2 || die "apt-get install failed"
        exec "$0" ${ARGS[@]+"${ARGS[@]}"} --no-install # once more, with what is now there
    fi
    if [ ${#MISSING[@]} -gt 0 ]; then
        echo "$1: missing:" >&2
        for m in "${MISSING[@]}"; do echo "  - $m" >&2; done
        echo "on Debian/Ubuntu: apt-get install -y $(printf '%s\n' "${PKGS[@]}" | sort -u | tr '\n' ' ')" >&2
        echo "(VTK must be importable by the python that runs bench/vtk_render.py: pass --python" \
             "or set PYTHON if it is not /usr/bin/python3)" >&2
        exit 1
    fi
    PY=$PYOK
}
