#!/usr/bin/env bash
# bench/bench_read.sh - read bandwidth of the streaming reader (`trex
# iobench`) against fio reading the same brick files, the same bytes, with
# the same engine (io_uring, O_DIRECT), queue depth and request size, run in
# alternation (fio, trex, fio, trex, ...).
#
# See bench/README.md.  Needs: bash, fio, awk, coreutils, python3 (the JSON
# fields, through bench/benchlib.py).
set -euo pipefail

usage() {
    cat <<'EOF'
usage: bench/bench_read.sh [--dir DIR] [--store STORE] [--pairs P]
                           [--qd LIST] [--bs LIST] [--trex PATH] [--probe] [--keep]

Streams a store through `trex iobench` (the real reader: io_uring, O_DIRECT,
checksums verified, --runs 1 per invocation) and reads the same brick files
with fio (--ioengine=io_uring --direct=1 --rw=read, fio's default memory:
each brick file sequentially from offset 4096 to its end, one job over the
list of files), alternating fio / trex on the same files, for every queue
depth x request size of the sweep.  Prints each pair, then for each
(qd, bs) the medians and the median of the per-pair trex/fio ratios, the
best configuration of each, and the targets:
    trex >= 1.3 x fio at the same qd and bs
    trex's best >= 1.0 x fio's best
MB = 10^6 bytes.

  --dir DIR    parent directory; a fresh subdirectory is made in it and
               removed at the end.  Default: a fresh directory under
               $TMPDIR (or /tmp) if that is on the same filesystem as the
               repository, else under <repo>/bench-out.
  --store DIR  measure this existing store instead of generating one
               (default: trex gen rt --dims 512 --steps 8 --bits 8, ~1.1 GB)
  --pairs P    fio/trex pairs per configuration (default 9)
  --qd LIST    queue depths, comma-separated (default 4,16,32)
  --bs LIST    request sizes, comma-separated, k/m suffixes (default 256k,1m,4m)
  --trex PATH  the trex binary (default: <repo>/build/trex)
  --probe      also run, in every round of every configuration, the three
               runs that explain the ratio (see bench/README.md): ioprobe
               (build/ioprobe: the reader's requests, order and checksums
               in the simplest io_uring loop) into the reader's footprint
               of K+1 steps ("probe ring") and into fio's qd x bs buffers
               ("probe fio-sized"), and fio with huge-page buffers
               (--iomem=shmhuge, when hugetlb pages can be reserved: root;
               vm.nr_hugepages is restored at the end)
  --keep       keep the work directory (store, logs, fio job files and JSON)
  -h, --help   this text
EOF
}

die() { echo "bench_read: $*" >&2; exit 1; }

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=bench/common.sh
. "$REPO/bench/common.sh"
PARENT=""
STORE=""
PAIRS=9
QDS="4,16,32"
BSS="256k,1m,4m"
TREX="$REPO/build/trex"
KEEP=0
PROBE=0

while [ $# -gt 0 ]; do
    case "$1" in
        --dir) [ $# -ge 2 ] || die "--dir needs a value"; PARENT=$2; shift 2 ;;
        --store) [ $# -ge 2 ] || die "--store needs a value"; STORE=$2; shift 2 ;;
        --pairs) [ $# -ge 2 ] || die "--pairs needs a value"; PAIRS=$2; shift 2 ;;
        --qd) [ $# -ge 2 ] || die "--qd needs a value"; QDS=$2; shift 2 ;;
        --bs) [ $# -ge 2 ] || die "--bs needs a value"; BSS=$2; shift 2 ;;
        --trex) [ $# -ge 2 ] || die "--trex needs a value"; TREX=$2; shift 2 ;;
        --probe) PROBE=1; shift ;;
        --keep) KEEP=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown argument: $1" ;;
    esac
done

# bytes of "256k", "1m", "4096"
tobytes() {
    local v=${1%[kKmMgG]} m=1
    case "$1" in *[kK]) m=1024 ;; *[mM]) m=1048576 ;; *[gG]) m=1073741824 ;; esac
    isint "$v" || return 1
    echo $((v * m))
}
isint "$PAIRS" || die "--pairs must be a positive integer"
IFS=, read -r -a QD_LIST <<< "$QDS"
IFS=, read -r -a BS_LIST <<< "$BSS"
if [ ${#QD_LIST[@]} = 0 ] || [ ${#BS_LIST[@]} = 0 ]; then die "empty --qd or --bs list"; fi
for q in "${QD_LIST[@]}"; do isint "$q" || die "--qd: '$q' is not a positive integer"; done
for b in "${BS_LIST[@]}"; do
    n=$(tobytes "$b") || die "--bs: '$b' is not a size"
    [ $((n % 4096)) = 0 ] || die "--bs: '$b' is not a multiple of 4096"
done
[ -x "$TREX" ] || die "no trex binary at $TREX (build it, or pass --trex PATH)"
TREX=$(cd "$(dirname "$TREX")" && pwd)/$(basename "$TREX")
"$TREX" iobench --help > /dev/null 2>&1 || die "$TREX has no iobench command"
command -v fio >/dev/null 2>&1 || die "fio not found (apt-get install fio)"
PROBE_BIN=$(dirname "$TREX")/ioprobe
if [ "$PROBE" = 1 ]; then
    [ -x "$PROBE_BIN" ] || die "--probe: no ioprobe next to trex ($PROBE_BIN; make -C build ioprobe)"
fi
command -v awk >/dev/null 2>&1 || die "awk not found"
command -v python3 >/dev/null 2>&1 || die "python3 not found (bench/benchlib.py reads the JSON)"
if [ -n "$STORE" ]; then
    [ -f "$STORE/manifest" ] || die "--store $STORE: not a trex store (no manifest)"
    STORE=$(cd "$STORE" && pwd)
fi

# ---- work directory and cleanup -------------------------------------------
bench_workdir trex-bench
START=$(date +%s)

# ---- helpers ----------------------------------------------------------------
minmax() { sort -g | awk 'NR == 1 { lo = $1 } { hi = $1 } END { printf "%.1f %.1f\n", lo, hi }'; }

# ---- machine ----------------------------------------------------------------
echo "== machine"
bench_machine
MDIR=${STORE:-$W}
echo "dir         $W${STORE:+ (store: $STORE)}"
bench_disk "$MDIR"
if command -v lsblk >/dev/null 2>&1 && [ -b "$FSDEV" ]; then
    q=/sys/class/block/$(basename "$(readlink -f "$FSDEV")")/queue
    [ -d "$q" ] || q=/sys/class/block/$(basename "$(readlink -f "$FSDEV")")/../queue
    if [ -r "$q/scheduler" ]; then
        echo "queue       scheduler $(sed 's/.*\[\(.*\)\].*/\1/' "$q/scheduler"), nr_requests $(cat "$q/nr_requests"), max_sectors_kb $(cat "$q/max_sectors_kb"), read_ahead_kb $(cat "$q/read_ahead_kb")"
    fi
fi
echo "trex        $TREX: $("$TREX" --version 2>&1 | head -n 1)$(git -C "$REPO" rev-parse --short HEAD 2>/dev/null | sed 's/^/, commit /' || true)"
echo "fio         $(fio --version)"
echo "load        $(cut -d" " -f1-3 /proc/loadavg) (1/5/15 min load average at start; other work on the machine adds noise)"

DROP=0
if { echo 1 > /proc/sys/vm/drop_caches; } 2>/dev/null; then DROP=1; fi

# ---- the store ----------------------------------------------------------------
echo
echo "== setup (not measured)"
if [ -z "$STORE" ]; then
    [ "$FSAVAIL" -ge $((1200 * 1024 + 512 * 1024)) ] ||
        die "need about 1.7 GiB free under $W, have $((FSAVAIL / 1048576)) GiB"
    t0=$(date +%s.%N)
    "$TREX" gen rt -o "$W/rt.trex" --dims 512 --steps 8 --bits 8 > "$W/setup.log" 2>&1 ||
        { cat "$W/setup.log" >&2; die "trex gen rt failed"; }
    t1=$(date +%s.%N)
    STORE="$W/rt.trex"
    echo "store       trex gen rt --dims 512 --steps 8 --bits 8: $(calc '%.1f' "$t1 - $t0") s"
fi
"$TREX" info "$STORE" --json > "$W/info.json" || die "trex info $STORE failed"
NB=$(jget "$W/info.json" bricks)
STEPS=$(jget "$W/info.json" steps)
SLOT=$(jget "$W/info.json" slot_bytes)
PAYLOAD=$(jget "$W/info.json" payload_bytes)
mapfile -t STRIPES < <(jeval "$W/info.json" '"\n".join(d["stripes"])')
[ ${#STRIPES[@]} -gt 0 ] || die "could not read the stripes from trex info --json"
[ ${#STRIPES[@]} = 1 ] ||
    echo "note        ${#STRIPES[@]} stripes: trex reads them with one thread each (qd per stripe); fio with one job (qd in total)"
FILES=()
for ((b = 0; b < NB; b++)); do
    s=${STRIPES[$((b % ${#STRIPES[@]}))]}
    case "$s" in /*) d=$s ;; *) d=$STORE/$s ;; esac
    f=$(printf '%s/%08u.brick' "$d" "$b")
    [ -f "$f" ] || die "$f: missing"
    case "$f" in *:*) die "$f: fio cannot take a file name with ':'" ;; esac
    FILES+=("$f")
done
FLEN=$((STEPS * SLOT))                  # bytes after the 4096-byte header
TOTAL=$((NB * FLEN))
FSIZE=$(stat -c %s "${FILES[0]}")
[ "$FSIZE" = $((4096 + FLEN)) ] || die "${FILES[0]} is $FSIZE bytes, expected $((4096 + FLEN))"
echo "store       $STORE: $NB brick files, $STEPS steps, payload $PAYLOAD bytes in slots of $SLOT"
echo "bytes       $TOTAL per run for both: every brick file from offset 4096 to its end ($FLEN bytes each)"

# one fio job file per request size: "main" reads each file's bs-aligned
# part, "tail" (stonewalled) the remainder with bs = the remainder, so that
# fio reads exactly the bytes trex reads (fio skips a last block shorter than bs)
FLIST=$(IFS=:; echo "${FILES[*]}")
mkjob() { # bs qd -> job file path
    local bs=$1 qd=$2 j="$W/fio.$1.$2.job" full tail
    full=$((FLEN / bs * bs)); tail=$((FLEN - full))
    {
        echo "[global]"
        echo "ioengine=io_uring"
        echo "direct=1"
        echo "rw=read"
        echo "iodepth=$qd"
        echo "file_service_type=sequential"
        echo "filename=$FLIST"
        if [ "$full" -gt 0 ]; then
            echo "[main]"
            echo "bs=$bs"
            echo "offset=4096"
            echo "size=$((NB * full))"
        fi
        if [ "$tail" -gt 0 ]; then
            echo "[tail]"
            [ "$full" -gt 0 ] && echo "stonewall"
            echo "bs=$tail"
            echo "offset=$((4096 + full))"
            echo "size=$((NB * tail))"
        fi
    } > "$j"
    echo "$j"
}

echo
echo "== method"
echo "sweep       qd {${QDS}} x bs {${BSS}}; $PAIRS rounds, each runs every configuration as a pair: fio, then trex"
echo "fio         --ioengine=io_uring --direct=1 --rw=read --iodepth=QD, default memory (malloc), no fixed"
echo "            buffers or files; one job over the $NB files (file_service_type=sequential), each from 4096"
echo "            to its end in bs requests, plus a stonewalled job for the last (FLEN mod bs) bytes of each"
echo "            file when bs does not divide FLEN; MB/s = bytes / sum of the jobs' times (io_bytes / bw_bytes)"
echo "trex        trex iobench STORE --qd QD --request-size BS --runs 1 --json (io_uring, O_DIRECT, ring 2,"
echo "            checksums verified); MB/s = file bytes read (slot bytes, = fio's) / time from schedule to"
echo "            the last trex_reader_done.  trex reads in playback order (step by step: each brick's slot of that"
echo "            step, in requests of at most BS), not file by file; fio does not verify anything"
if [ "$DROP" = 1 ]; then
    echo "page cache  sync; echo 1 > /proc/sys/vm/drop_caches before every run (and iobench drops the brick files itself)"
else
    echo "page cache  /proc/sys/vm/drop_caches not writable: not dropped by the script (O_DIRECT runs do"
    echo "            not use it; iobench drops the brick files' pages with posix_fadvise itself)"
fi

HUGE=0
if [ "$PROBE" = 1 ]; then
    echo "probe       $PROBE_BIN STORE --qd QD --request-size BS --buffers ring|QD*BS: the reader's requests (equal"
    echo "            parts of at most BS per slot), order (step by step, brick by brick) and XXH3 checks after"
    echo "            each refill, in one io_uring loop (O_DIRECT, fixed files and buffer), into slot buffers"
    echo "            used round-robin: ring = (K+1) x bricks slots as the reader (K = 2), fio-sized = QD x BS"
    echo "            bytes (at least enough slots for QD requests), fio's buffer set"
    # fio --iomem=shmhuge: one segment of iodepth x bs per job (main, then
    # tail), each rounded up to 2 MiB; reserve for the largest, twice
    need=0
    for q in "${QD_LIST[@]}"; do
        for b in "${BS_LIST[@]}"; do
            n=$(( (q * $(tobytes "$b") + 2 * 2097152 - 1) / 2097152 ))
            [ "$n" -gt "$need" ] && need=$n
        done
    done
    need=$((2 * need))
    if [ -w /proc/sys/vm/nr_hugepages ]; then
        HP_OLD=$(cat /proc/sys/vm/nr_hugepages)
        bench_on_exit() { echo "$HP_OLD" > /proc/sys/vm/nr_hugepages 2>/dev/null; }
        echo $((HP_OLD + need)) > /proc/sys/vm/nr_hugepages 2>/dev/null || true
        hfree=$(awk '/^HugePages_Free/ { print $2 }' /proc/meminfo)
        if [ "${hfree:-0}" -ge "$need" ]; then
            HUGE=1
            echo "fio huge    the fio run again with --iomem=shmhuge (vm.nr_hugepages raised by $need to $((HP_OLD + need)), restored at exit)"
        else
            echo "fio huge    skipped: only ${hfree:-0} of $need hugetlb pages could be reserved"
        fi
    else
        echo "fio huge    skipped: /proc/sys/vm/nr_hugepages is not writable (not root)"
    fi
fi

prep() {
    sync
    if [ "$DROP" = 1 ]; then echo 1 > /proc/sys/vm/drop_caches; fi
}

N_RUN=0
# run_fio BS QD [FIO-OPTION]: sets FM (MB/s) and FC (CPU s/GB)
run_fio() {
    local bs=$1 qd=$2 extra=${3:-} j o io bw sec=0 bytes=0 cpu=0 n err rt usr sys
    j=$(mkjob "$bs" "$qd")
    N_RUN=$((N_RUN + 1))
    o="$W/fio.$N_RUN.json"
    prep
    fio --output-format=json --output="$o" ${extra:+"$extra"} "$j" > "$W/fio.log" 2>&1 ||
        { cat "$W/fio.log" >&2; die "fio failed ($j)"; }
    # per job: bytes read, seconds (bytes / bandwidth), CPU seconds; any error
    read -r err bytes sec cpu < <(jeval "$o" '"%d %d %.9f %.9f" % (
        max(abs(j["error"]) for j in d["jobs"]),
        sum(j["read"]["io_bytes"] for j in d["jobs"]),
        sum(j["read"]["io_bytes"] / j["read"]["bw_bytes"] for j in d["jobs"]),
        sum((j["usr_cpu"] + j["sys_cpu"]) / 100 * j["job_runtime"] / 1000 for j in d["jobs"]))')
    [ "$err" = 0 ] || die "fio reported error $err (see $o)"
    [ "$bytes" = "$TOTAL" ] || die "fio read $bytes bytes, expected $TOTAL (see $o)"
    FM=$(calc '%.3f' "$bytes / 1e6 / $sec")
    FC=$(calc '%.4f' "$cpu / ($bytes / 1e9)")
}

# run_trex BS QD: sets TM (MB/s), TC (CPU s/GB), TI (inflight), TD (dev q),
# TR (completions per reap), TF (fixed buffers)
run_trex() {
    local bs=$1 qd=$2 o sec dev cpu infl devq reap eng fixed direct
    N_RUN=$((N_RUN + 1))
    o="$W/trex.$N_RUN.json"
    prep
    "$TREX" iobench "$STORE" --qd "$qd" --request-size "$bs" --runs 1 --json > "$o" 2> "$W/trex.log" ||
        { cat "$W/trex.log" >&2; die "trex iobench failed (qd $qd, bs $bs)"; }
    if [ -s "$W/trex.log" ]; then sed 's/^/  stderr: /' "$W/trex.log" >&2; fi
    sec=$(jget "$o" configurations.0.seconds.0)
    dev=$(jget "$o" configurations.0.device_bytes)
    cpu=$(jget "$o" configurations.0.cpu_s_per_gb)
    infl=$(jget "$o" configurations.0.inflight_mean)
    devq=$(jget "$o" configurations.0.device_queue_mean)
    reap=$(jget "$o" configurations.0.completions_per_reap)
    eng=$(jget "$o" configurations.0.engine)
    fixed=$(jget "$o" configurations.0.fixed)
    direct=$(jget "$o" configurations.0.direct)
    [ "$dev" = "$TOTAL" ] || die "trex read $dev bytes, expected $TOTAL (see $o)"
    [ "$eng" = io_uring ] && [ "$direct" = true ] ||
        echo "  note: trex used $eng, direct=$direct (not io_uring O_DIRECT)" >&2
    TM=$(calc '%.3f' "$dev / 1e6 / $sec")
    TC=$cpu; TI=$infl; TD=$devq; TR=$reap; TF=$fixed
}

# run_probe ring|fio BS QD: sets PM (MB/s), PB (MiB of buffers) and PN
# (", NOT fixed" when it could not register its buffers)
run_probe() {
    local what=$1 bs=$2 qd=$3 bufs o
    if [ "$what" = ring ]; then bufs=ring; else bufs=$((qd * $(tobytes "$bs"))); fi
    N_RUN=$((N_RUN + 1))
    o="$W/probe.$N_RUN.txt"
    prep
    "$PROBE_BIN" "$STORE" --qd "$qd" --request-size "$bs" --buffers "$bufs" > "$o" 2>&1 ||
        { cat "$o" >&2; die "ioprobe failed (qd $qd, bs $bs, buffers $bufs)"; }
    PM=$(awk 'NR == 1 { print $1 }' "$o")
    PB=$(sed -n '1s/.*(\([0-9.]*\) MiB).*/\1/p' "$o")
    # the reader registers its memory; a probe that could not is not comparable
    PN=""
    if grep -q ', not fixed' "$o"; then PN=", NOT fixed"; fi
}

# ---- measurements --------------------------------------------------------------
echo
echo "== runs (MB = 10^6 bytes; CPU = user+sys seconds per GB read; trex: inflight = reader's mean"
echo "   requests in flight, dev q = mean reads in the device queue, per reap = completions per reap)"
for ((r = 1; r <= PAIRS; r++)); do
    echo "round $r/$PAIRS"
    for q in "${QD_LIST[@]}"; do
        for b in "${BS_LIST[@]}"; do
            bs=$(tobytes "$b")
            key="q${q}_b${b}"
            run_fio "$bs" "$q"
            run_trex "$b" "$q"
            echo "$FM" >> "$W/r.$key.fio"
            echo "$TM" >> "$W/r.$key.trex"
            calc '%.4f\n' "$TM / $FM" >> "$W/r.$key.ratio"
            echo "$TI $TD $TR $TC $FC" >> "$W/r.$key.extra"
            printf '  qd %3s bs %-5s fio %7.1f MB/s %.3f CPU s/GB | trex %7.1f MB/s %.3f CPU s/GB, inflight %.1f, dev q %.1f, per reap %.1f, fixed %s | trex/fio %.2f\n' \
                "$q" "$b" "$FM" "$FC" "$TM" "$TC" "$TI" "$TD" "$TR" "$TF" "$(calc '%.4f' "$TM / $FM")"
            if [ "$PROBE" = 1 ]; then
                fm=$FM
                run_probe ring "$b" "$q"; pr=$PM; prb=$PB; prn=$PN
                run_probe fio "$b" "$q"; pf=$PM; pfb=$PB; pfn=$PN
                echo "$pr" >> "$W/r.$key.pring"
                echo "$pf" >> "$W/r.$key.pfio"
                echo "$prb $pfb" > "$W/r.$key.pbuf"
                calc '%.4f\n' "$TM / $pr" >> "$W/r.$key.t_pring"
                calc '%.4f\n' "$TM / $pf" >> "$W/r.$key.t_pfio"
                calc '%.4f\n' "$pf / $pr" >> "$W/r.$key.pfio_pring"
                line=$(printf '               probe ring %7.1f MB/s (%s MiB%s) | probe fio-sized %7.1f MB/s (%s MiB%s)' \
                    "$pr" "$prb" "$prn" "$pf" "$pfb" "$pfn")
                if [ "$HUGE" = 1 ]; then
                    run_fio "$bs" "$q" --iomem=shmhuge
                    echo "$FM" >> "$W/r.$key.fhuge"
                    calc '%.4f\n' "$FM / $fm" >> "$W/r.$key.fhuge_fio"
                    calc '%.4f\n' "$FM / $pf" >> "$W/r.$key.fhuge_pfio"
                    line="$line$(printf ' | fio huge %7.1f MB/s' "$FM")"
                fi
                echo "$line"
            fi
        done
    done
done

# ---- summary ------------------------------------------------------------------
echo
echo "== summary: $NB brick files, $TOTAL bytes per run, $PAIRS pairs per configuration"
printf '%-4s %-5s %10s %15s %10s %15s %8s %8s %7s %8s %8s  %s\n' "qd" "bs" "fio MB/s" "fio min..max" \
    "trex MB/s" "trex min..max" "trex/fio" "inflight" "dev q" "trex CPU" "fio CPU" "target >= 1.3x"
printf '%-4s %-5s %10s %15s %10s %15s %8s %8s %7s %8s %8s\n' "" "" "median" "" "median" "" "median" \
    "trex" "trex" "s/GB" "s/GB"
BEST_F=0; BEST_FK=""; BEST_T=0; BEST_TK=""
NPASS=0; NCFG=0
for q in "${QD_LIST[@]}"; do
    for b in "${BS_LIST[@]}"; do
        key="q${q}_b${b}"
        fm=$(median < "$W/r.$key.fio"); tm=$(median < "$W/r.$key.trex")
        ratio=$(median < "$W/r.$key.ratio")
        read -r flo fhi < <(minmax < "$W/r.$key.fio")
        read -r tlo thi < <(minmax < "$W/r.$key.trex")
        infl=$(awk '{ print $1 }' "$W/r.$key.extra" | median)
        devq=$(awk '{ print $2 }' "$W/r.$key.extra" | median)
        tcpu=$(awk '{ print $4 }' "$W/r.$key.extra" | median)
        fcpu=$(awk '{ print $5 }' "$W/r.$key.extra" | median)
        if awk "BEGIN { exit !($ratio >= 1.3) }"; then v=PASS; NPASS=$((NPASS + 1)); else v=MISS; fi
        NCFG=$((NCFG + 1))
        printf '%-4s %-5s %10.1f %15s %10.1f %15s %8.2f %8.1f %7.1f %8.3f %8.3f  %s\n' "$q" "$b" "$fm" \
            "$flo..$fhi" "$tm" "$tlo..$thi" "$ratio" "$infl" "$devq" "$tcpu" "$fcpu" "$v"
        if awk "BEGIN { exit !($fm > $BEST_F) }"; then BEST_F=$fm; BEST_FK="qd $q bs $b"; fi
        if awk "BEGIN { exit !($tm > $BEST_T) }"; then BEST_T=$tm; BEST_TK="qd $q bs $b"; fi
    done
done
echo
echo "target: trex >= 1.3 x fio at the same qd and bs (median of the per-pair ratios): $NPASS of $NCFG configurations PASS"
BR=$(calc '%.2f' "$BEST_T / $BEST_F")
if awk "BEGIN { exit !($BEST_T >= $BEST_F) }"; then v=PASS; else v=MISS; fi
echo "target: trex's best >= 1.0 x fio's best (by median MB/s):"
echo "  trex best $(calc '%.1f' "$BEST_T") MB/s ($BEST_TK), fio best $(calc '%.1f' "$BEST_F") MB/s ($BEST_FK): $BR x -> $v"
if [ "$PROBE" = 0 ]; then
    echo "(--probe shows what the ratio is made of: bench/README.md, docs/READER.md)"
fi
if [ "$PROBE" = 1 ]; then
    echo
    echo "== what the ratio is made of (--probe; MB/s are medians, ratios medians of the per-round ratios)"
    printf '%-4s %-5s %9s %9s %10s %10s %9s %10s %10s %11s %10s %10s\n' "qd" "bs" "ring" "fio-sized" \
        "probe" "probe" "fio huge" "trex /" "trex /" "fio-sized /" "fio huge /" "fio huge /"
    printf '%-4s %-5s %9s %9s %10s %10s %9s %10s %10s %11s %10s %10s\n' "" "" "MiB" "MiB" "ring" \
        "fio-sized" "MB/s" "ring" "fio-sized" "ring" "fio" "fio-sized"
    for q in "${QD_LIST[@]}"; do
        for b in "${BS_LIST[@]}"; do
            key="q${q}_b${b}"
            read -r prb pfb < "$W/r.$key.pbuf"
            if [ "$HUGE" = 1 ]; then
                fh=$(calc '%.1f' "$(median < "$W/r.$key.fhuge")")
                fhf=$(calc '%.2f' "$(median < "$W/r.$key.fhuge_fio")")
                fhp=$(calc '%.2f' "$(median < "$W/r.$key.fhuge_pfio")")
            else
                fh=nan; fhf=nan; fhp=nan
            fi
            printf '%-4s %-5s %9s %9s %10.1f %10.1f %9s %10.2f %10.2f %11.2f %10s %10s\n' "$q" "$b" "$prb" "$pfb" \
                "$(median < "$W/r.$key.pring")" "$(median < "$W/r.$key.pfio")" "$fh" \
                "$(median < "$W/r.$key.t_pring")" "$(median < "$W/r.$key.t_pfio")" \
                "$(median < "$W/r.$key.pfio_pring")" "$fhf" "$fhp"
        done
    done
    echo
    echo "trex / ring           the reader against the simplest loop doing the same (requests, order, checks,"
    echo "                      memory): 1.00 = the reader costs nothing on top"
    echo "fio-sized / ring      the same loop into fio's small buffer set instead of K+1 steps: what writing"
    echo "                      into a few cached MiB, rather than memory last written K+1 steps ago, gains here"
    echo "trex / fio-sized      what trex/fio comes to when fio's buffers happen to be contiguous"
    echo "fio huge / fio        what fio's default 4 KiB pages cost it (scattered pages: more segments per read)"
    echo "fio huge / fio-sized  how well the probe models fio given contiguous memory (about 1)"
fi
echo
echo "done in $(( $(date +%s) - START )) s; load average now $(cut -d" " -f1-3 /proc/loadavg)"
