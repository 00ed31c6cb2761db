#!/bin/sh
# The trex libraries as others link them: install the build into a
# temporary prefix, then build tests/consumer/consumer.c against it twice
# -- with CMake's find_package(trex) and with pkg-config --static -- and
# play three frames of a generated store with each.  No include path into
# the source tree is given to either build.
#   run.sh BUILD_DIR TREX CC
set -u
build=$1 trex=$2 cc=$3
here=$(cd "$(dirname "$0")" && pwd)
w=$(mktemp -d "${TMPDIR:-/tmp}/trex-consumer-XXXXXX")
trap 'rm -rf "$w"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cmake --install "$build" --prefix "$w/prefix" > "$w/install.log" 2>&1 ||
  { cat "$w/install.log"; fail "cmake --install"; }
"$trex" gen rt -o "$w/store" --dims 48 --steps 3 --brick 16 > /dev/null || fail "trex gen"
# 1. CMake's package
cmake -S "$here" -B "$w/cm" -DCMAKE_C_COMPILER="$cc" -DCMAKE_PREFIX_PATH="$w/prefix" \
  > "$w/cm.log" 2>&1 || { cat "$w/cm.log"; fail "configure the consumer (find_package)"; }
cmake --build "$w/cm" > "$w/cmb.log" 2>&1 || { cat "$w/cmb.log"; fail "build the consumer (find_package)"; }
grep -q -- "-I$(cd "$here/../.." && pwd)" "$w/cm/CMakeFiles/consumer.dir/flags.make" &&
  fail "the consumer's build has an include path into the source tree"
"$w/cm/consumer" "$w/store" > "$w/out1.txt" 2>&1 || { cat "$w/out1.txt"; fail "consumer (find_package)"; }
grep -q '^3 frames' "$w/out1.txt" || { cat "$w/out1.txt"; fail "consumer (find_package) did not play 3 frames"; }
# 2. pkg-config
export PKG_CONFIG_PATH="$w/prefix/lib/pkgconfig"
[ -f "$PKG_CONFIG_PATH/trex.pc" ] || PKG_CONFIG_PATH=$(dirname "$(find "$w/prefix" -name trex.pc | head -n 1)")
flags=$(pkg-config --static --cflags --libs trex) || fail "pkg-config trex"
"$cc" -std=c11 -o "$w/consumer-pc" "$here/consumer.c" $flags > "$w/pc.log" 2>&1 ||
  { cat "$w/pc.log"; fail "build the consumer (pkg-config: $flags)"; }
"$w/consumer-pc" "$w/store" > "$w/out2.txt" 2>&1 || { cat "$w/out2.txt"; fail "consumer (pkg-config)"; }
grep -q '^3 frames' "$w/out2.txt" || { cat "$w/out2.txt"; fail "consumer (pkg-config) did not play 3 frames"; }
# the frames are the same (the bottleneck line depends on timing)
grep '^frame' "$w/out1.txt" > "$w/f1.txt"
grep '^frame' "$w/out2.txt" > "$w/f2.txt"
cmp -s "$w/f1.txt" "$w/f2.txt" || fail "the two consumers drew different frames"
cat "$w/out1.txt"
echo "consumer: find_package and pkg-config builds each played 3 frames"
