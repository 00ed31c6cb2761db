#!/usr/bin/env python3
"""NIfTI input and output against nibabel, NIfTI's reference writer in Python.

- NIfTI-1 .nii.gz (int16, 4-D: steps, scl_slope/scl_inter, an oblique and
  mirrored sform), NIfTI-2 .nii (float32, qform only), an .hdr/.img pair
  (uint8, no transform: the voxel sizes) and a sheared sform with a usable
  qform: convert keeps the values (exactly, for integers), the steps and the
  index-to-world matrix (info --json);
- export .nii is read by nibabel with the same values and affine;
- a flipped and permuted scan renders as the same scan reoriented to RAS by
  nibabel (as_closest_canonical), in both renderers;
- truncated data, a corrupt gzip stream, a missing .img, a 5-D image and
  mismatched steps each give one line naming the file.
usage: test_fmt_nifti.py TREX"""
import os
import shutil
import sys

import numpy as np

import fmtlib
from fmtlib import check

nib, = fmtlib.skip_unless("nibabel")
t = fmtlib.Trex(sys.argv[1], "nifti")
rng = np.random.default_rng(7)


def rotation(deg, axis):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return c * np.eye(3) + (1 - c) * np.outer(a, a) + s * k


def check_geometry(store, aff, what):
    got = fmtlib.affine(t.info(store))
    check(np.abs(got - aff).max() < 1e-5 * max(1, np.abs(aff).max()),
          f"{what}: index-to-world\n{got}\nexpected\n{aff}")


# ---- NIfTI-1, gzip, int16, 4-D, scaled, oblique and mirrored -------------
r = rotation(25, (1, 2, 3)) @ np.diag([-1, 1, 1])
aff1 = np.eye(4)
aff1[:3, :3] = r * [0.9, 1.1, 2.5]
aff1[:3, 3] = [-40, 12.5, 7]
d1 = rng.integers(-300, 2500, size=(17, 13, 9, 3)).astype(np.int16)
img1 = nib.Nifti1Image(d1, aff1)
img1.header.set_slope_inter(0.5, -10)
img1.header.set_sform(aff1, code=1)
img1.header.set_qform(aff1, code=1)
nib.save(img1, t.path("a.nii.gz"))
out, _ = t.ok("convert", t.path("a.nii.gz"), "-o", t.path("a"), "--brick", "8")
check("exact" in out, f"int16 NIfTI is not stored exactly: {out}")
info = t.info(t.path("a"))
check(info["dims"] == [17, 13, 9] and info["steps"] == 3, f"dims/steps {info['dims']} {info['steps']}")
check_geometry(t.path("a"), aff1, "a.nii.gz")
want = np.asarray(nib.load(t.path("a.nii.gz")).dataobj, dtype=float)  # scaled
for s in range(3):
    v = t.export_values(t.path("a"), s)
    check(np.array_equal(v, want[..., s]), f"a.nii.gz step {s}: values differ by "
          f"{np.abs(v - want[..., s]).max()}")

# export .nii: nibabel reads the same values and the same affine
t.ok("export", t.path("a"), "-t", 2, "-o", t.path("a2.nii"))
back = nib.load(t.path("a2.nii"))
check(np.abs(back.affine - aff1).max() < 1e-5, f"export .nii affine\n{back.affine}")
check(np.array_equal(np.asarray(back.dataobj, dtype=float), want[..., 2]),
      "export .nii (codes with scl_slope): values differ")
check(int(back.header["sform_code"]) > 0 and int(back.header["qform_code"]) > 0,
      "export .nii: sform and qform codes")
t.ok("export", t.path("a"), "-t", 1, "-o", t.path("a1.nii"), "--type", "f32", "--values",
     "--box", "2,3,1,15,12,8")
back = nib.load(t.path("a1.nii"))
box_aff = aff1.copy()
box_aff[:3, 3] = aff1[:3, :3] @ [2, 3, 1] + aff1[:3, 3]
check(np.abs(back.affine - box_aff).max() < 1e-5, f"export .nii box affine\n{back.affine}")
check(np.array_equal(back.get_fdata(), want[2:15, 3:12, 1:8, 1]), "export .nii box values")

# ---- NIfTI-2, float32, qform only (sform code 0), a flip ----------------
aff2 = np.diag([0.5, -0.75, 2.0, 1.0])
aff2[:3, 3] = [1, 2, 3]
d2 = rng.random((11, 10, 6)).astype(np.float32) * 100 - 20
img2 = nib.Nifti2Image(d2, aff2)
img2.header.set_sform(None, code=0)
img2.header.set_qform(aff2, code=2)
nib.save(img2, t.path("b.nii"))
out, _ = t.ok("convert", t.path("b.nii"), "-o", t.path("b"), "--bits", "16")
check_geometry(t.path("b"), aff2, "b.nii (qform)")
v = t.export_values(t.path("b"), 0)
step = (d2.max() - d2.min()) / 65535
check(np.abs(v - d2).max() <= step / 2 * 1.0001, f"b.nii: error {np.abs(v - d2).max()} > half a code")

# ---- .hdr/.img pair, uint8, no transform: the voxel sizes ----------------
d3 = rng.integers(0, 256, size=(8, 7, 5)).astype(np.uint8)
img3 = nib.Nifti1Pair(d3, None)
img3.header.set_zooms((1.5, 2.0, 0.5))
nib.save(img3, t.path("c.img"))
for name in ("c.hdr", "c.img"):
    t.ok("convert", t.path(name), "-o", t.path("c_" + name), "--force")
    check(np.array_equal(t.export_values(t.path("c_" + name), 0), d3), f"{name}: values")
    info = t.info(t.path("c_" + name))
    check(info["spacing"] == [1.5, 2.0, 0.5] and info["bits"] == 8,
          f"{name}: spacing {info['spacing']} bits {info['bits']}")

# ---- a sheared sform with a usable qform: the qform, said once ----------
shear = aff2.copy()
shear[0, 1] = 0.3
img4 = nib.Nifti1Image(d2, shear)
img4.header.set_sform(shear, code=1)
img4.header.set_qform(aff2, code=1)
nib.save(img4, t.path("sheared.nii"))
out, err = t.ok("convert", t.path("sheared.nii"), "-o", t.path("sheared"))
check("sheared.nii" in err and "using the qform" in err and len(err.splitlines()) == 1,
      f"sheared sform: {err!r}")
check_geometry(t.path("sheared"), aff2, "sheared.nii (qform)")
img4.header.set_qform(None, code=0)
nib.save(img4, t.path("sheared2.nii"))
t.fails("sheared sform, no qform", "sheared2.nii", "not orthogonal",
        "convert", t.path("sheared2.nii"), "-o", t.path("x"))

# ---- orientation: a flipped, permuted scan and its RAS reorientation -----
perm = np.zeros((4, 4))
perm[0, 1], perm[1, 2], perm[2, 0], perm[3, 3] = -1.2, 1.0, -0.8, 1  # x<-(-y), y<-z, z<-(-x)
perm[:3, 3] = [30, -5, 12]
blob = np.fromfunction(lambda i, j, k: 200 * np.exp(-((i - 4) ** 2 + (j - 12) ** 2 + (k - 7) ** 2) / 20)
                       + 3 * i + 2 * j + k, (14, 18, 11))
img5 = nib.Nifti1Image(blob.astype(np.uint8), perm)
nib.save(img5, t.path("perm.nii.gz"))
canon = nib.as_closest_canonical(img5)
check(np.allclose(canon.affine[:3, :3], np.diag(np.diag(canon.affine[:3, :3]))) and
      (np.diag(canon.affine)[:3] > 0).all(), "as_closest_canonical gave a diagonal affine")
nib.save(canon, t.path("canon.nii"))
t.ok("convert", t.path("perm.nii.gz"), "-o", t.path("perm"), "--brick", "8")
t.ok("convert", t.path("canon.nii"), "-o", t.path("canon"), "--brick", "8")
lo = np.array(t.info(t.path("canon"))["bounds"])[:, 0]
hi = np.array(t.info(t.path("canon"))["bounds"])[:, 1]
check(np.allclose(t.info(t.path("perm"))["bounds"], t.info(t.path("canon"))["bounds"]),
      "the reoriented scan has other bounds")
c = (lo + hi) / 2
views = [f"--eye {c[0] + 30},{c[1] + 25},{c[2] + 40} --at {c[0]},{c[1]},{c[2]}",
         f"--eye {c[0] - 35},{c[1] + 5},{c[2] - 20} --at {c[0]},{c[1]},{c[2]} --up 0,0,1 --shade"]
for i, view in enumerate(views):
    for rend in fmtlib.RENDERERS:
        a = t.render(t.path("perm"), f"perm{i}{rend}", view, rend)
        b = t.render(t.path("canon"), f"canon{i}{rend}", view, rend)
        fmtlib.same_picture(a, b, f"flipped and permuted NIfTI, view {i}", rend)

# ---- refused inputs: one line naming the file ---------------------------
raw = open(t.path("b.nii"), "rb").read()
open(t.path("trunc.nii"), "wb").write(raw[:-100])
t.fails("truncated .nii", "trunc.nii", "truncated", "convert", t.path("trunc.nii"), "-o", t.path("x"))
open(t.path("short.nii"), "wb").write(raw[:200])
t.fails("header cut short", "short.nii", "NIfTI", "convert", t.path("short.nii"), "-o", t.path("x"))
gz = bytearray(open(t.path("a.nii.gz"), "rb").read())
for i in range(len(gz) // 2, len(gz) // 2 + 64):
    gz[i] ^= 0x5a
open(t.path("corrupt.nii.gz"), "wb").write(bytes(gz))
t.fails("corrupt gzip", "corrupt.nii.gz", "gzip", "convert", t.path("corrupt.nii.gz"), "-o",
        t.path("x"))
shutil.copy(t.path("c.hdr"), t.path("lonely.hdr"))
t.fails("missing .img", "lonely", "", "convert", t.path("lonely.hdr"), "-o", t.path("x"))
nib.save(nib.Nifti1Image(np.zeros((3, 3, 3, 2, 2), np.uint8), np.eye(4)), t.path("five.nii"))
t.fails("5-D", "five.nii", "only 3-D volumes and 4-D", "convert", t.path("five.nii"), "-o", t.path("x"))
nib.save(nib.Nifti1Image(np.zeros((8, 7, 6), np.uint8), np.eye(4)), t.path("other.nii"))
t.fails("steps of other dims", "other.nii", "differ", "convert", t.path("c.hdr"), t.path("other.nii"),
        "-o", t.path("x"))
check(not os.path.exists(t.path("x")), "a refused conversion left a store")
t.cleanup()
fmtlib.done()
