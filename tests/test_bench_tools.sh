#!/bin/sh
# The read benchmark's own tools: bench/ioprobe (the loop bench_read.sh
# measures the reader against) and `trex iobench --no-verify`.  Each must
# read a two-stripe store with odd dims and check what it reads: a flipped
# payload byte fails ioprobe and iobench, and passes only iobench
# --no-verify.  Bad arguments give one line and a non-zero exit.
# usage: test_bench_tools.sh TREX IOPROBE
set -u
TREX=$1
PROBE=$2
D=$(mktemp -d "${TMPDIR:-/tmp}/trex-benchtools-XXXXXX") || exit 1
trap 'rm -rf "$D"' EXIT
fails=0
fail() { echo "FAIL: $*" >&2; fails=$((fails + 1)); }

mkdir -p "$D/a" "$D/b"
"$TREX" gen rt -o "$D/s" --dims 37x29x23 --steps 3 --brick 16 --stripes "$D/a,$D/b" \
    > "$D/gen.log" 2>&1 || { cat "$D/gen.log" >&2; echo "FAIL: trex gen" >&2; exit 1; }

# ioprobe has no fallbacks (it measures io_uring with O_DIRECT): where
# io_uring is unavailable (a seccomp profile, kernel.io_uring_disabled) or
# the file system refuses O_DIRECT (tmpfs), its cases are skipped and the
# iobench ones still run
PROBE_OK=1
"$PROBE" "$D/s" > "$D/p.out" 2> "$D/p.err"
rc=$?
if [ "$rc" != 0 ] && grep -q -e '^ioprobe: io_uring_queue_init: ' -e '\.brick: Invalid argument$' "$D/p.err"; then
    echo "note: ioprobe cannot run here ($(cat "$D/p.err")): its cases skipped" >&2
    PROBE_OK=0
fi

# whatever the footprint, queue depth and request size, every slot checks out
# (a note on stderr is allowed: fixed buffers refused under a small memlock)
if [ "$PROBE_OK" = 1 ]; then
    for args in "" "--runs 2" "--buffers min --qd 3 --request-size 8k" "--buffers 1 --qd 1" \
                "--buffers 1m --qd 7 --request-size 12k --ring 1" "--no-verify"; do
        # shellcheck disable=SC2086
        "$PROBE" "$D/s" $args > "$D/p.out" 2> "$D/p.err"
        rc=$?
        if [ "$rc" != 0 ]; then
            fail "ioprobe $args: exit $rc ($(cat "$D/p.err"))"
        elif ! grep -q '^[0-9.]* MB/s [0-9.]* s, [0-9]* buffers of ' "$D/p.out" ||
             grep -v -q '^ioprobe: note: ' "$D/p.err"; then
            fail "ioprobe $args: unexpected output: $(cat "$D/p.out" "$D/p.err")"
        fi
    done
fi
"$TREX" iobench "$D/s" --runs 1 --qd 4 > "$D/i.out" 2>&1 || fail "iobench on a good store: $(cat "$D/i.out")"
# --fixed yes,no: two configurations, the second with plain buffers
"$TREX" iobench "$D/s" --runs 1 --fixed yes,no --json > "$D/i.out" 2> "$D/i.err" ||
    fail "iobench --fixed yes,no: $(cat "$D/i.out" "$D/i.err")"
[ "$(grep -c '"engine_requested"' "$D/i.out")" = 2 ] && grep -q '"fixed": false' "$D/i.out" ||
    fail "iobench --fixed yes,no: not two configurations, the second plain: $(cat "$D/i.out")"
for args in "--fixed maybe" "--fixed yes,no,yes" "--fixed"; do
    # shellcheck disable=SC2086
    if "$TREX" iobench "$D/s" --runs 1 $args > "$D/i.out" 2> "$D/i.err"; then
        fail "iobench $args: accepted"
    elif ! grep -q -- '--fixed\|fixed' "$D/i.err"; then
        fail "iobench $args: no message naming --fixed: $(cat "$D/i.err")"
    fi
done

# bad arguments (checked before anything is read)
for args in "--qd 0" "--qd x" "--qd -1" "--request-size 1000" "--buffers lots" "--buffers -1" \
            "--ring 0" "--runs" "--bogus"; do
    # shellcheck disable=SC2086
    if "$PROBE" "$D/s" $args > "$D/p.out" 2> "$D/p.err"; then
        fail "ioprobe $args: accepted"
    elif ! grep -q '^ioprobe: ' "$D/p.err"; then
        fail "ioprobe $args: no 'ioprobe: ' message: $(cat "$D/p.err")"
    fi
done
if "$PROBE" "$D/nothere" > "$D/p.out" 2> "$D/p.err"; then
    fail "ioprobe on a missing store: accepted"
elif ! grep -q "nothere" "$D/p.err"; then
    fail "ioprobe on a missing store: the message does not name it: $(cat "$D/p.err")"
fi

# flip one byte of step 1's payload of brick 0 (after the 4096-byte header
# and step 0's slot)
slot=$("$TREX" info "$D/s" --json | sed -n 's/.*"slot_bytes": *\([0-9]*\).*/\1/p')
[ -n "$slot" ] || { echo "FAIL: no slot_bytes in trex info --json" >&2; exit 1; }
f=$(find "$D/a" "$D/b" -name "00000000.brick" | head -n 1)
off=$((4096 + slot + 100))
b=$(od -An -tu1 -j "$off" -N 1 "$f" | tr -d ' ')
# shellcheck disable=SC2059
printf "$(printf '\\%03o' $((b ^ 1)))" | dd of="$f" bs=1 seek="$off" conv=notrunc 2> /dev/null
[ "$(od -An -tu1 -j "$off" -N 1 "$f" | tr -d ' ')" = $((b ^ 1)) ] || { echo "FAIL: could not flip the byte" >&2; exit 1; }

if [ "$PROBE_OK" = 1 ]; then
    "$PROBE" "$D/s" > "$D/p.out" 2> "$D/p.err"
    rc=$?
    [ "$rc" = 1 ] || fail "ioprobe on a flipped byte: exit $rc, expected 1"
    grep -q '1 slots failed their checksum' "$D/p.err" || fail "ioprobe on a flipped byte: $(cat "$D/p.err")"
    "$PROBE" "$D/s" --no-verify > "$D/p.out" 2> "$D/p.err"
    rc=$?
    [ "$rc" = 0 ] || fail "ioprobe --no-verify on a flipped byte: exit $rc"
fi
if "$TREX" iobench "$D/s" --runs 1 > "$D/i.out" 2>&1; then
    fail "iobench on a flipped byte: accepted"
elif ! grep -q "checksum" "$D/i.out"; then
    fail "iobench on a flipped byte: no checksum error: $(cat "$D/i.out")"
fi
"$TREX" iobench "$D/s" --runs 1 --no-verify --json > "$D/i.out" 2> "$D/i.err" ||
    fail "iobench --no-verify on a flipped byte: $(cat "$D/i.out" "$D/i.err")"
grep -q '"verify": false' "$D/i.out" || fail "iobench --no-verify: the JSON does not say so"

[ "$fails" = 0 ] && echo "test_bench_tools: ok"
[ "$fails" = 0 ]
