#!/bin/sh
# docs/pictures.sh TREX - the pictures of docs/PICTURES.md, one per option of
# issue 14 so far, rendered from `trex gen` data into docs/img/ (overwritten).
#   sh docs/pictures.sh build/trex
set -eu
case ${1:-} in /*) trex=$1 ;; "") echo "usage: docs/pictures.sh TREX" >&2; exit 2 ;; *) trex=$(pwd)/$1 ;; esac
here=$(cd "$(dirname "$0")" && pwd)
out=$here/img
mkdir -p "$out"
w=$(mktemp -d "${TMPDIR:-/tmp}/trex-pictures-XXXXXX")
trap 'rm -rf "$w"' EXIT
"$trex" gen rt -o "$w/rt" --dims 128 --steps 4 > /dev/null
"$trex" gen shell -o "$w/shell" --dims 96 --steps 3 > /dev/null
r() { # name, store, step, options...: one picture
  name=$1 store=$2 step=$3
  shift 3
  "$trex" render "$w/$store" -t "$step" --size 320x240 -o "$out/$name.png" "$@" > /dev/null
}
r default rt 3                                        # the default camera and transfer function
r view-z rt 3 --view -z                               # --view
r azimuth rt 3 --azimuth 40 --elevation 20 --zoom 1.3 # relative moves
r roll rt 3 --roll 30 --dolly 1.5                     # roll and dolly
r viridis rt 3 --tf viridis --opacity tent:0.5,0.5    # a preset with an opacity preset
r colormap rt 3 --tf "$here/../data/rt.tf" --colormap magma  # a file's opacity, a map's colour
r coolwarm rt 3 --tf coolwarm --opacity tent:0.5,0.5  # a diverging preset
r background rt 3 --tf "$here/../data/rt.tf" --background 1,1,1  # --background
r legend rt 3 --tf "$here/../data/rt.tf" --legend --label --title "gen rt, step 3"
r shell shell 1 --legend                              # the default transfer function on a shell
"$trex" play "$w/rt" --steps 3 --size 320x240 -q -o "$w/probe" --tf "$here/../data/rt.tf" \
  --probe 64,64,64 --probe 100,30,80
cp "$w/probe/frame_000000.png" "$out/probe.png"
r mip rt 3 --blend mip                                # maximum-intensity projection
r minip rt 3 --blend minip                            # minimum-intensity projection
r average rt 3 --blend average                        # the mean along each ray
r range rt 3 --tf viridis --opacity tent:0.5,0.5 --range 1.5:2.5  # the map over part of the values
r jitter-off shell 1 --tf viridis --opacity tent:0.5,0.6 --step 1.5 --zoom 1.8  # view-aligned rings ...
r jitter-on shell 1 --tf viridis --opacity tent:0.5,0.6 --step 1.5 --zoom 1.8 --jitter  # ... become noise
r light rt 3 --tf "$here/../data/rt.tf" --light 1,0.4,0.3 --specular 0.6 --shininess 40  # a directional light
r gradient-opacity rt 3 --tf "$here/../data/rt.tf" --gradient-opacity 0:0.1  # boundaries stay, uniform regions fade
# a tetrahedron with coloured corners, through the mixing layer
printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n20 20 20 255 60 60\n110 30 30 60 255 60\n40 110 40 60 60 255\n64 64 115 255 255 60\n3 0 1 2\n3 0 1 3\n3 1 2 3\n3 0 2 3\n' > "$w/tet.ply"
r geometry rt 3 --tf "$here/../data/rt.tf" --geometry "$w/tet.ply"  # embedded geometry
r clip rt 3 --tf "$here/../data/rt.tf" --clip 1,0,0,64 --clip-tf viridis  # a clip plane and its face
echo "wrote $(ls "$out" | wc -l) pictures to $out"
