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
qemu=$(command -v qemu-system-x86_64 || true)
kimg=$(ls /boot/vmlinuz-6.1.* 2>/dev/null | sort | tail -n 1)
busybox=$(command -v busybox || true)
mkfs=$(command -v mkfs.ext4 || echo /sbin/mkfs.ext4)
skip() { echo "SKIP: $*"; rm -rf "$work"; exit 77; }
[ -n "$qemu" ] || skip "qemu-system-x86_64 is not installed (apt-get install qemu-system-x86)"
[ -n "$kimg" ] || skip "no /boot/vmlinuz-6.1.* (apt-get install linux-image-amd64)"
[ -n "$busybox" ] && ldd "$busybox" 2>&1 | grep -q "not a dynamic executable" ||
  skip "no static busybox (apt-get install busybox-static)"
[ -x "$mkfs" ] || skip "no mkfs.ext4 (apt-get install e2fsprogs)"
command -v cpio > /dev/null || skip "no cpio (apt-get install cpio)"
kver=${kimg#/boot/vmlinuz-}
mods=/lib/modules/$kver
[ -f "$mods/modules.dep" ] || skip "no $mods/modules.dep"

root=$work/root
rm -rf "$root"
mkdir -p "$root/bin" "$root/lib/modules" "$root/proc" "$root/sys" "$root/dev" "$root/t" \
  "$root/mnt" "$root/tmp"
cp "$busybox" "$root/bin/busybox"
cp "$trex" "$root/bin/trex"
# the libraries the binary needs, at the paths the loader looks in
ldd "$trex" | awk '/=>/ {print $3} /^[[:space:]]*\// {print $1}' | while read -r lib; do
  [ -f "$lib" ] || continue
  mkdir -p "$root$(dirname "$lib")"
  cp -L "$lib" "$root$lib"
done
# modules for the second disk and ext4, dependencies first (modules.dep)
order=""
add_mod() {
  for m in $order; do [ "$m" = "$1" ] && return; done
  deps=$(grep "^$1:" "$mods/modules.dep" | cut -d: -f2)
  for d in $deps; do add_mod "$d"; done
  order="$order $1"
}
for m in kernel/drivers/virtio/virtio_pci.ko kernel/drivers/block/virtio_blk.ko \
  kernel/crypto/crc32c_generic.ko kernel/fs/ext4/ext4.ko; do
  add_mod "$m"
done
for m in $order; do cp "$mods/$m" "$root/lib/modules/"; done
mods_in=$(for m in $order; do printf '%s ' "/lib/modules/$(basename "$m")"; done)

cat > "$root/init" <<EOF
#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
for m in $mods_in; do insmod \$m 2>/dev/null; done
echo "GUEST kernel \$(uname -r) nodes \$(ls -d /sys/devices/system/node/node* | wc -l)"
mount -t tmpfs -o size=600m tmpfs /t
i=0; while [ ! -b /dev/vda ] && [ \$i -lt 50 ]; do sleep 0.1; i=\$((i+1)); done
mount -t ext4 /dev/vda /mnt || echo "GUEST cannot mount /dev/vda"
run() { # name, command...
  name=\$1; shift
  "\$@" > /tmp/out 2>&1
  rc=\$?
  sed "s/^/  | /" /tmp/out
  echo "CASE \$name rc=\$rc"
}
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
chmod +x "$root/init"
(cd "$root" && find . | cpio -o -H newc 2>/dev/null | gzip -1) > "$work/initramfs.gz" ||
  { echo "FAIL: cannot pack the initramfs"; exit 1; }
rm -f "$work/ext4.img"
truncate -s 700M "$work/ext4.img"
"$mkfs" -q -F "$work/ext4.img" || { echo "FAIL: mkfs.ext4"; exit 1; }

log=$work/console.txt
timeout 900 "$qemu" -accel tcg -machine q35 -cpu max -m 2048 -smp 2 \
  -object memory-backend-ram,id=m0,size=1024M -object memory-backend-ram,id=m1,size=1024M \
  -numa node,nodeid=0,cpus=0,memdev=m0 -numa node,nodeid=1,cpus=1,memdev=m1 \
  -kernel "$kimg" -initrd "$work/initramfs.gz" \
  -append "console=ttyS0 quiet panic=-1 rdinit=/init" \
  -drive file="$work/ext4.img",if=virtio,format=raw,cache=unsafe \
  -nographic -no-reboot -serial mon:stdio > "$log" 2>&1 < /dev/null
qrc=$?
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
