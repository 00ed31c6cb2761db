#!/bin/sh
# NUMA placement on a real two-node machine (issue 15): a qemu guest on
# Debian's 6.1 kernel with two memory nodes of one CPU each
# (tests/kernel/guest_lib.sh) plays a series with --numa auto and asks the
# kernel (move_pages, --test-check-nodes) where each brick's ring memory
# is: every page must be on its brick's node, both nodes must read bytes
# and render their own bricks, and the frames must equal those of
# --numa off (one node, nothing pinned) byte for byte.
#
# usage: numa.sh PATH-TO-TREX [WORKDIR]
# exit 0 pass, 1 fail, 77 skip (no qemu, no 6.1 kernel image, no static
# busybox, no python3).
set -u
trex=$1
work=${2:-$(mktemp -d "${TMPDIR:-/tmp}/trex-numa-XXXXXX")}
py=${TREX_PYTHON3:-python3}
. "$(dirname "$0")/guest_lib.sh"
guest_check
command -v "$py" > /dev/null || guest_skip "no $py"
guest_root
{ guest_init_head; cat <<INIT; } > "$work/init"
mount -t tmpfs -o size=700m tmpfs /t
run gen trex gen rt -o /t/s --dims 64 --steps 3 --brick 16
run play-numa trex play /t/s --size 64x64 --orbit 40 --loop 2 -o /t/f2 --report /t/r2.json --test-check-nodes
run play-off trex play /t/s --size 64x64 --orbit 40 --loop 2 -o /t/f1 --report /t/r1.json --numa off -q
n=0; bad=0
for f in /t/f1/*.png; do
  n=\$((n + 1))
  cmp -s "\$f" "/t/f2/\$(basename "\$f")" || bad=\$((bad + 1))
done
echo "FRAMES \$n differ \$bad"
sed 's/^/JSON2 /' /t/r2.json
sed 's/^/JSON1 /' /t/r1.json
echo "GUEST done"
poweroff -f
INIT
guest_boot "$work/init" ""
con=$(tr -d '\r' < "$work/console.txt")
echo "$con" | grep -E "^(GUEST|CASE|FRAMES|  \|)" || true
fail=0
echo "$con" | grep -q "GUEST done" || { echo "FAIL: the guest did not finish (qemu exit $qrc)"; fail=1; }
echo "$con" | grep -q "GUEST kernel 6\.1\..* nodes 2" ||
  { echo "FAIL: the guest did not run a 6.1 kernel with two nodes"; fail=1; }
nbad=$(echo "$con" | grep "^CASE " | grep -vc "rc=0$")
[ "$(echo "$con" | grep -c "^CASE ")" -eq 3 ] && [ "$nbad" -eq 0 ] || { echo "FAIL: cases failed"; fail=1; }
echo "$con" | grep -q "^FRAMES 6 differ 0$" || { echo "FAIL: the frames differ from one node's"; fail=1; }
echo "$con" | sed -n 's/^JSON2 //p' > "$work/r2.json"
echo "$con" | sed -n 's/^JSON1 //p' > "$work/r1.json"
chk=$("$py" "$(dirname "$0")/numa_check.py" "$work/r2.json" "$work/r1.json" 2>&1)
echo "numa: $chk"
case $chk in ok*) ;; *) fail=1 ;; esac
if [ $fail -eq 0 ]; then
  rm -rf "$work"
  exit 0
fi
echo "numa: see $work/console.txt"
exit 1
