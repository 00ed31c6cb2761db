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
