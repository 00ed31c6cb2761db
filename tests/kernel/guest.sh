#!/bin/sh
# Runs trex on Debian 12's own kernel (6.1) in a qemu guest, to take the
# paths this machine's newer kernel never takes: tmpfs refusing O_DIRECT,
# and the io_uring features 6.1 lacks.  The guest boots Debian's
# linux-image-amd64 with a busybox initramfs holding the trex binary and
# the libraries ldd lists, under software emulation (TCG), with two NUMA
# nodes, and runs gen, convert, verify, export, iobench and play on tmpfs
# and on an ext4 image (a second virtual disk).  Every case must exit 0;
# the script prints each case's output and checks it.
#
# usage: guest.sh PATH-TO-TREX [WORKDIR]
# exit 0 pass, 1 fail, 77 skip (no qemu-system-x86_64, no 6.1 kernel image,
# no static busybox, no mkfs.ext4).
set -u
trex=$1
work=${2:-$(mktemp -d "${TMPDIR:-/tmp}/trex-kernel-XXXXXX")}
. "$(dirname "$0")/guest_lib.sh"
guest_check
guest_root

{ guest_init_head; cat <<EOF; } > "$work/init"
mount -t tmpfs -o size=600m tmpfs /t
i=0; while [ ! -b /dev/vda ] && [ \$i -lt 50 ]; do sleep 0.1; i=\$((i+1)); done
mount -t ext4 /dev/vda /mnt || echo "GUEST cannot mount /dev/vda"
for fs in t mnt; do
  d=/\$fs
  run \$fs-gen trex gen rt -o \$d/s --dims 48 --steps 3 --brick 16 --stripes \$d
  run \$fs-verify trex verify \$d/s
  run \$fs-export trex export \$d/s -t 1 --type f32 -o \$d/x.raw
  run \$fs-convert trex convert \$d/x.raw \$d/x.raw --dims 48,48,48 --type f32 -o \$d/c
  run \$fs-verify-c trex verify \$d/c
  run \$fs-force trex gen box -o \$d/c --dims 32 --steps 2 --force
  run \$fs-iobench trex iobench \$d/s --runs 1
  run \$fs-iobench-aio trex iobench \$d/s --runs 1 --io-engine libaio
  run \$fs-play trex play \$d/s --size 48x40 -o \$d/frames -q --report \$d/r.json
  run \$fs-play-buffered trex play \$d/s --size 48x40 --buffered -q
  run \$fs-leftovers sh -c "ls -a \$d | grep -v '^\\.\\.\\?\$' | grep '^\\.' && exit 1 || exit 0"
done
echo "GUEST done"
sync
poweroff -f
EOF
rm -f "$work/ext4.img"
truncate -s 700M "$work/ext4.img"
"$mkfs" -q -F "$work/ext4.img" || { echo "FAIL: mkfs.ext4"; exit 1; }
guest_boot "$work/init" "$work/ext4.img"
tr -d '\r' < "$log" | grep -E "^(GUEST|CASE|  \|)" || true
fail=0
grep -q "GUEST done" "$log" || { echo "FAIL: the guest did not finish (qemu exit $qrc)"; fail=1; }
grep -q "GUEST kernel 6\.1\." "$log" || { echo "FAIL: the guest did not run a 6.1 kernel"; fail=1; }
grep -q "GUEST kernel .* nodes 2" "$log" || { echo "FAIL: the guest has not two NUMA nodes"; fail=1; }
ncase=$(tr -d '\r' < "$log" | grep -c "^CASE ")
nbad=$(tr -d '\r' < "$log" | grep "^CASE " | grep -vc "rc=0$")
[ "$ncase" -eq 22 ] || { echo "FAIL: $ncase cases ran, want 22"; fail=1; }
[ "$nbad" -eq 0 ] || { echo "FAIL: $nbad cases failed"; fail=1; }
# on tmpfs the 6.1 kernel refuses O_DIRECT: the writer and the reader say so
tr -d '\r' < "$log" | grep -q "does not support direct I/O" ||
  { echo "FAIL: no buffered-write note on tmpfs"; fail=1; }
if [ $fail -eq 0 ]; then
  echo "kernel: all $ncase cases passed on $(basename "$kimg")"
  rm -rf "$work"
  exit 0
fi
echo "kernel: see $work/console.txt"
exit 1
