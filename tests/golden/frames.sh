#!/bin/sh
# The golden frames: every output of a fixed set of render and play
# commands, as SHA-256 sums, so that a refactoring can show that each frame
# is byte-identical to before.  frames.sha256 beside this script was made by
# the gcc Release build of the commit that added it (before the renderer
# table of issue 11); the SIMD paths give bit-identical images
# (docs/RENDER.md), so the sums do not depend on the CPU.  Re-made three
# times since, each time in the commit that says why: when pre-integration
# became exact (its four frames changed), when the PNG encoder changed
# (every PNG's bytes changed, every one's pixels checked identical by
# decoding both) and when the ray caster's table came to hold the colour
# in 11, 11 and 10 bits (33 of 37 frames: 8-bit values by at most one
# level, 0.03-0.5 % of them; the 16-bit frame by at most 15/65535; the
# pre-integrated frames unchanged).
#
#   frames.sh TREX                 check: exit 0 when every sum matches, 1
#                                  otherwise (listing what differs)
#   frames.sh TREX --write         (re)write frames.sha256 from TREX
#   frames.sh TREX --check-compiler ID   skip (77) unless ID is GNU: other
#                                  compilers may round differently
set -u
case $1 in /*) trex=$1 ;; *) trex=$(pwd)/$1 ;; esac
mode=${2:-check}
here=$(cd "$(dirname "$0")" && pwd)
if [ "$mode" = --check-compiler ]; then
  if [ "${3:-}" != GNU ]; then
    echo "SKIP: the golden frames are the gcc build's (this build: ${3:-unknown})"
    exit 77
  fi
  mode=check
fi
w=$(mktemp -d "${TMPDIR:-/tmp}/trex-golden-XXXXXX")
trap 'rm -rf "$w"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cd "$w" || exit 1
"$trex" gen rt -o rt --dims 64 --steps 4 --brick 16 > /dev/null || fail "gen rt"
"$trex" gen shell -o shell --dims 40 --steps 3 --brick 16 --bits 12 > /dev/null || fail "gen shell"
printf 'eye 150,-120,110 at 32,32,32 up 0,0,1\neye 40,-160,60\neye -120,-60,140 up 0,1,0\n' > path.txt
v="--size 96x72 --tf $here/../../data/rt.tf --eye 150,-120,110 --at 32,32,32 --up 0,0,1"
n=0
r() { # name, args...: one render
  name=$1; shift
  "$trex" render "$@" -o "$name.png" > /dev/null 2> err.txt || fail "render $name: $(cat err.txt)"
  n=$((n + 1))
}
p() { # name, args...: one play into name/
  name=$1; shift
  "$trex" play "$@" -q -o "$name" 2> err.txt || fail "play $name: $(cat err.txt)"
  n=$((n + 1))
}
r render-default rt -t 3 $v
r render-scalar rt -t 3 $v --no-simd
r render-shade rt -t 3 $v --shade
r render-preint rt -t 2 $v --preintegrate
r render-shade-preint rt -t 2 $v --shade --preintegrate
r render-noskip rt -t 3 $v --no-skip --ert 1
r render-ortho rt -t 1 --size 80x80 --ortho 90
r render-inside rt -t 3 --size 64x64 --eye 32,32,32 --at 60,40,30 --fov 70
r render-png16 rt -t 3 $v --png16
r render-step rt -t 3 $v --step 2.5 --opacity-unit 3
r render-12bit shell -t 1 --size 72x72 --shade
r render-threads rt -t 3 $v --threads 3 --compositors 2
p play-forward rt $v
p play-reverse rt $v --steps 1:3 --reverse
p play-loop rt $v --steps 2:3 --loop 2 --shade
p play-orbit rt $v --steps 1 --loop 4 --orbit 30
p play-path rt --size 96x72 --camera-path path.txt --steps 0:2
p play-refine rt $v --steps 3 --loop 3 --orbit 20 --interactive-step 2
p play-preint rt $v --preintegrate --steps 0:3:2
"$trex" play rt $v --steps 0:3 -q --y4m play.y4m 2> err.txt || fail "play y4m: $(cat err.txt)"
find . -name '*.png' -o -name '*.y4m' | sort | xargs sha256sum > sums.txt
if [ "$mode" = --write ]; then
  cp sums.txt "$here/frames.sha256"
  echo "wrote $(wc -l < sums.txt) sums from $n commands to $here/frames.sha256"
  exit 0
fi
if cmp -s sums.txt "$here/frames.sha256"; then
  echo "golden: all $(wc -l < sums.txt) frames byte-identical"
  exit 0
fi
echo "golden frames that differ (- expected, + now):"
diff "$here/frames.sha256" sums.txt | grep '^[<>]' | sed 's/^</-/; s/^>/+/'
exit 1
