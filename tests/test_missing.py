#!/usr/bin/env python3
"""Missing values are no data: a synthetic coastline.

Land (x < X0) is missing -- NaN in a float file, or -9999 named by
--missing in an int16 file -- and the ocean's values vary with y only, so
every ocean sample equals the value of its own column.  Seen from above:
- the store reserves code 0 for missing voxels (manifest 'missing 0'), info
  counts them, bricks of land only are transparent and never read;
- no halo: the pixel at the coast has the colour of a pixel deep in the
  ocean on the same row (within 2/255), in the ray caster (plain, shaded,
  pre-integrated), the slicer and the float64 reference; land is black;
- the image of the ray caster equals the reference within 2/255;
- export gives NaN (f32) or --fill back for missing voxels, the values
  elsewhere; an integer type without --fill is refused in one line.
Without the rule (missing as the lowest code, trex before issue 13) the
coast pixels take the colour of lower values: the test fails.
usage: test_missing.py TREX"""
import sys

import numpy as np

import fmtlib
from fmtlib import check
from PIL import Image

t = fmtlib.Trex(sys.argv[1], "missing")
NX, NY, NZ, X0 = 40, 24, 12, 19
y = np.arange(NY, dtype=float)
ocean = 10 + 10 * y / (NY - 1)  # 10 .. 20 along y
vol = np.broadcast_to(ocean[None, :, None], (NX, NY, NZ)).copy()
vol[:X0] = np.nan

# a transfer function that shows a halo: values below 10 are bright red
open(t.path("coast.tf"), "w").write(
    "trex-tf\n"
    "color 0 1 0 0\ncolor 9.9 1 0 0\ncolor 10 0 0.3 1\ncolor 20 0 1 0.4\n"
    "opacity 0 0.9\nopacity 9.9 0.9\nopacity 10 0.08\nopacity 20 0.08\n")

vol.astype("<f4").transpose(2, 1, 0).tofile(t.path("coast.f32"))
i16 = np.where(np.isnan(vol), -9999, np.round(vol * 100)).astype("<i2")
i16.transpose(2, 1, 0).tofile(t.path("coast.i16"))
stores = {
    "f32": ("convert", t.path("coast.f32"), "--dims", f"{NX},{NY},{NZ}", "--type", "f32",
            "--bits", "12", "--brick", "8", "-o", t.path("f32")),
    "i16": ("convert", t.path("coast.i16"), "--dims", f"{NX},{NY},{NZ}", "--type", "i16",
            "--missing", "-9999", "--brick", "8", "-o", t.path("i16")),
}
for name, args in stores.items():
    out, _ = t.ok(*args)
    check(f"step 0: missing {X0 * NY * NZ}," in out, f"{name}: no per-step count: {out}")
    man = open(t.path(name, "manifest")).read()
    check("\nmissing 0\n" in man, f"{name}: no missing code in the manifest")
    info = t.info(t.path(name))
    check(info["counts"]["nan"] == X0 * NY * NZ,
          f"{name}: {info['counts']['nan']} missing counted, {X0 * NY * NZ} in the file")

tf = t.path("coast.tf")
cx, cy, cz = (NX - 1) / 2, (NY - 1) / 2, (NZ - 1) / 2
view = f"--eye {cx},{cy},{cz + 100} --at {cx},{cy},{cz} --up 0,1,0 --ortho {NX} --size 160x96"


for name in stores:
    s = t.path(name)
    # the i16 store is in hundredths: scale the transfer function
    if name == "i16":
        open(t.path("coast100.tf"), "w").write(open(tf).read().replace(
            "color 0 1 0 0\ncolor 9.9 1 0 0\ncolor 10 0 0.3 1\ncolor 20 0 1 0.4",
            "color 0 1 0 0\ncolor 990 1 0 0\ncolor 1000 0 0.3 1\ncolor 2000 0 1 0.4").replace(
            "opacity 0 0.9\nopacity 9.9 0.9\nopacity 10 0.08\nopacity 20 0.08",
            "opacity 0 0.9\nopacity 990 0.9\nopacity 1000 0.08\nopacity 2000 0.08"))
    cases = [("raycast", ""), ("raycast", "--shade"), ("raycast", "--preintegrate"),
             ("slicer", ""), ("slicer", "--shade"), ("raycast", "--reference")]
    cases = [c for c in cases if c[0] in fmtlib.RENDERERS]
    imgs = {}
    for rend, extra in cases:
        tfx = t.path("coast100.tf") if name == "i16" else tf
        out = t.path(f"{name}-{rend}{extra.replace('--', '-')}.png")
        summary, _ = t.ok("render", s, "-t", 0, "-o", out, "--tf", tfx, "--ert", "1",
                          "--renderer", rend, *view.split(), *extra.split())
        if not extra:
            # of 5 x 3 x 2 bricks, those with x in [0, 16) are land only
            # (their ghosts too): transparent, neither read nor rendered
            check("18 of 30 bricks rendered (12 transparent" in summary,
                  f"{name} {rend}: land bricks not skipped: {summary.strip()}")
        img = np.asarray(Image.open(out).convert("RGB"), dtype=int)
        imgs[(rend, extra)] = img
        what = f"{name}, {rend} {extra}"
        lit = (img > 8).any(axis=2)
        rows = [r for r in range(8, 88) if lit[r].any()]
        check(len(rows) > 60, f"{what}: the ocean is not drawn")
        worst = 0
        for r in rows:
            first = int(np.argmax(lit[r]))
            deep = min(first + 40, img.shape[1] - 8)
            worst = max(worst, int(np.abs(img[r, first] - img[r, deep]).max()))
            check(not lit[r, :first].any(), f"{what}: land is not black on row {r}")
        check(worst <= 2, f"{what}: the coast pixel differs from the open ocean by up to {worst}")
        # the coast is where the rule puts it: half a voxel into the land
        first = int(np.argmax(lit[48]))
        x_world = (first + 0.5) / 160 * NX - NX / 2 + cx
        check(abs(x_world - (X0 - 0.5)) <= NX / 160 + 0.01,
              f"{what}: the coast at x = {x_world:.2f}, expected {X0 - 0.5}")
    d = np.abs(imgs[("raycast", "")] - imgs[("raycast", "--reference")]).max()
    check(d <= 2, f"{name}: ray caster and reference differ by {d}")

# export: NaN back for missing voxels; --fill in an integer type
v = t.export_values(t.path("f32"), 0)
check(np.isnan(v[:X0]).all() and not np.isnan(v[X0:]).any(), "f32 export: NaN where missing")
check(np.abs(v[X0:] - vol[X0:]).max() < 10 / 4094, "f32 export: the ocean's values")
t.ok("export", t.path("i16"), "-t", 0, "-o", t.path("back.raw"), "--type", "i16", "--values",
     "--fill", "-9999")
back = np.fromfile(t.path("back.raw"), dtype="<i2").reshape(NZ, NY, NX).transpose(2, 1, 0)
check(np.array_equal(back, i16), "i16 export with --fill: the file's values, bit for bit")
t.fails("integer export without --fill", "i16", "--fill", "export", t.path("i16"), "-t", 0, "-o",
        t.path("nofill.raw"), "--type", "i16", "--values")
t.cleanup()
fmtlib.done()
