# Shared by the guest tests (guest.sh, numa.sh): a busybox initramfs
# holding the trex binary and the libraries ldd lists, booted on Debian's
# own 6.1 kernel (linux-image-amd64) under qemu's software emulation
# (TCG; KVM hangs on this machine) with two NUMA nodes of one CPU each.
# Sourced; the caller sets trex and work, then:
#   guest_check            exit 77 (after saying why) when a part is missing
#   guest_root             $root: busybox, trex, its libraries, the modules
#                          for a second disk and ext4 ($mods_in: their paths)
#   guest_init_head        the start of an /init on stdout: busybox, /proc,
#                          /sys, /dev, the modules, a "GUEST kernel K nodes
#                          N" line, and run NAME CMD... (its output
#                          indented, then "CASE NAME rc=RC")
#   guest_boot INIT DISK   packs $root with INIT as /init, boots it with DISK
#                          (a raw image, or "" for none); the console in
#                          $work/console.txt, qemu's exit status in $qrc
qemu=$(command -v qemu-system-x86_64 || true)
kimg=$(ls /boot/vmlinuz-6.1.* 2>/dev/null | sort | tail -n 1)
busybox=$(command -v busybox || true)
mkfs=$(command -v mkfs.ext4 || echo /sbin/mkfs.ext4)
guest_skip() { echo "SKIP: $*"; rm -rf "$work"; exit 77; }
guest_check() {
  [ -n "$qemu" ] || guest_skip "qemu-system-x86_64 is not installed (apt-get install qemu-system-x86)"
  [ -n "$kimg" ] || guest_skip "no /boot/vmlinuz-6.1.* (apt-get install linux-image-amd64)"
  [ -n "$busybox" ] && ldd "$busybox" 2>&1 | grep -q "not a dynamic executable" ||
    guest_skip "no static busybox (apt-get install busybox-static)"
  [ -x "$mkfs" ] || guest_skip "no mkfs.ext4 (apt-get install e2fsprogs)"
  command -v cpio > /dev/null || guest_skip "no cpio (apt-get install cpio)"
  kver=${kimg#/boot/vmlinuz-}
  mods=/lib/modules/$kver
  [ -f "$mods/modules.dep" ] || guest_skip "no $mods/modules.dep"
}
guest_root() {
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
  for m in kernel/drivers/virtio/virtio_pci.ko kernel/drivers/block/virtio_blk.ko \
    kernel/crypto/crc32c_generic.ko kernel/fs/ext4/ext4.ko; do
    guest_add_mod "$m"
  done
  for m in $order; do cp "$mods/$m" "$root/lib/modules/"; done
  mods_in=$(for m in $order; do printf '%s ' "/lib/modules/$(basename "$m")"; done)
}
guest_add_mod() {
  for m in $order; do [ "$m" = "$1" ] && return; done
  deps=$(grep "^$1:" "$mods/modules.dep" | cut -d: -f2)
  for d in $deps; do guest_add_mod "$d"; done
  order="$order $1"
}
guest_init_head() {
  cat <<HEAD
#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
for m in $mods_in; do insmod \$m 2>/dev/null; done
echo "GUEST kernel \$(uname -r) nodes \$(ls -d /sys/devices/system/node/node* | wc -l)"
run() { # name, command...
  name=\$1; shift
  "\$@" > /tmp/out 2>&1
  rc=\$?
  sed "s/^/  | /" /tmp/out
  echo "CASE \$name rc=\$rc"
}
HEAD
}
guest_boot() {
  cp "$1" "$root/init"
  chmod +x "$root/init"
  (cd "$root" && find . | cpio -o -H newc 2>/dev/null | gzip -1) > "$work/initramfs.gz" ||
    { echo "FAIL: cannot pack the initramfs"; exit 1; }
  set -- "$2"
  disk=""
  [ -n "$1" ] && disk="-drive file=$1,if=virtio,format=raw,cache=unsafe"
  log=$work/console.txt
  # shellcheck disable=SC2086
  timeout 900 "$qemu" -accel tcg -machine q35 -cpu max -m 2048 -smp 2 \
    -object memory-backend-ram,id=m0,size=1024M -object memory-backend-ram,id=m1,size=1024M \
    -numa node,nodeid=0,cpus=0,memdev=m0 -numa node,nodeid=1,cpus=1,memdev=m1 \
    -kernel "$kimg" -initrd "$work/initramfs.gz" \
    -append "console=ttyS0 quiet panic=-1 rdinit=/init" $disk \
    -nographic -no-reboot -serial mon:stdio > "$log" 2>&1 < /dev/null
  qrc=$?
}
