#!/usr/bin/env python3
"""VTK XML image data (.vti) and ParaView collections (.pvd) against VTK's
own vtkXMLImageDataWriter (python3-vtk9).

- every encoding the writer has: ascii, binary (base64), appended raw and
  appended base64, each with and without zlib (several blocks), UInt32 and
  UInt64 headers, little- and big-endian; types u8, i16, f32, f64: the
  values come back (exactly for integers);
- an extent that does not start at 0, a Direction (rotation and flip): the
  origin and orientation info reports; two point-data arrays and --var;
- a .pvd of three .vti files, listed out of time order: the steps in the
  order of their timesteps;
- truncated raw data, a corrupt zlib block, bad base64, a missing array,
  cell data only, a vector array, a .pvd naming a missing file, and
  collections of mismatched files each give one line naming the file.
usage: test_fmt_vti.py TREX"""
import os
import sys

import numpy as np

import fmtlib
from fmtlib import check

vtk, = fmtlib.skip_unless("vtk")
from vtk.util import numpy_support as ns  # noqa: E402

t = fmtlib.Trex(sys.argv[1], "vti")
rng = np.random.default_rng(9)
NX, NY, NZ = 13, 11, 9


def image(data, name="v", extent0=(0, 0, 0), direction=None, spacing=(1.0, 1.5, 2.0),
          origin=(-3.0, 4.0, 10.0), extra=None):
    img = vtk.vtkImageData()
    x0, y0, z0 = extent0
    img.SetExtent(x0, x0 + NX - 1, y0, y0 + NY - 1, z0, z0 + NZ - 1)
    img.SetSpacing(*spacing)
    img.SetOrigin(*origin)
    if direction is not None:
        img.SetDirectionMatrix(list(np.asarray(direction, float).ravel()))
    a = ns.numpy_to_vtk(data.transpose(2, 1, 0).ravel(), deep=1)  # x fastest
    a.SetName(name)
    img.GetPointData().SetScalars(a)
    if extra is not None:
        b = ns.numpy_to_vtk(extra.transpose(2, 1, 0).ravel(), deep=1)
        b.SetName("other")
        img.GetPointData().AddArray(b)
    return img


def write(img, name, mode, zlib, header64=False, big=False, encode=True, block=None):
    w = vtk.vtkXMLImageDataWriter()
    w.SetInputData(img)
    w.SetFileName(t.path(name))
    w.SetDataMode(mode)
    if zlib:
        w.SetCompressorTypeToZLib()
        if block:
            w.SetBlockSize(block)
    else:
        w.SetCompressorTypeToNone()
    if header64:
        w.SetHeaderTypeToUInt64()
    if big:
        w.SetByteOrderToBigEndian()
    w.SetEncodeAppendedData(1 if encode else 0)
    check(w.Write() == 1, f"VTK could not write {name}")
    return t.path(name)


types = {"u8": np.uint8, "i16": np.int16, "f32": np.float32, "f64": np.float64}
modes = {"ascii": (0, True), "binary": (1, True), "app-b64": (2, True), "app-raw": (2, False)}
k = 0
for tname, dt in types.items():
    if dt in (np.float32, np.float64):
        d = (rng.random((NX, NY, NZ)) * 100 - 30).astype(dt)
    else:
        info_ = np.iinfo(dt)
        d = rng.integers(max(info_.min, -2000), min(info_.max, 2000) + 1, size=(NX, NY, NZ)).astype(dt)
    for mname, (mode, enc) in modes.items():
        for zl in (False, True):
            if mode == 0 and zl:
                continue  # ascii is never compressed
            k += 1
            name = f"{tname}-{mname}{'-z' if zl else ''}.vti"
            f = write(image(d), name, mode, zl, header64=k % 2 == 0, big=k % 3 == 0,
                      encode=enc, block=4096 if zl else None)
            store = t.path(name + ".trex")
            t.ok("convert", f, "-o", store, "--bits", "16" if dt != np.uint8 else "8",
                 "--brick", "8")
            v = t.export_values(store, 0)
            info = t.info(store)
            check(info["dims"] == [NX, NY, NZ], f"{name}: dims {info['dims']}")
            if dt in (np.uint8, np.int16):
                check(np.array_equal(v, d), f"{name}: values differ")
            else:
                tol = (d.max() - d.min()) / 65535 / 2 * 1.001
                check(np.abs(v - d).max() <= tol, f"{name}: error {np.abs(v - d).max()} > {tol}")

# extent not at 0, a Direction (90 degrees about z, then z flipped), --var
rot = np.array([[0, -1, 0], [1, 0, 0], [0, 0, -1]], float)
d = rng.integers(0, 255, size=(NX, NY, NZ)).astype(np.uint8)
other = rng.integers(0, 255, size=(NX, NY, NZ)).astype(np.uint8)
f = write(image(d, extent0=(2, 3, 4), direction=rot, extra=other), "geo.vti", 2, True)
t.ok("convert", f, "-o", t.path("geo"))
info = t.info(t.path("geo"))
want_origin = np.array([-3.0, 4.0, 10.0]) + rot @ (np.array([1.0, 1.5, 2.0]) * [2, 3, 4])
check(np.allclose(info["origin"], want_origin), f"origin {info['origin']}, want {want_origin}")
check(np.array_equal(np.array(info["direction"]).T, rot), f"direction {info['direction']}")
check(np.array_equal(t.export_values(t.path("geo"), 0), d), "the Scalars array is the default")
t.ok("convert", f, "--var", "other", "-o", t.path("other"))
check(np.array_equal(t.export_values(t.path("other"), 0), other), "--var other")
t.fails("no such array", "geo.vti", "other", "convert", f, "--var", "nope", "-o", t.path("x"))

# a ParaView collection, out of time order
steps = [rng.integers(0, 255, size=(NX, NY, NZ)).astype(np.uint8) for _ in range(3)]
for i, s in enumerate(steps):
    write(image(s), f"series_{i}.vti", 2, i == 1, encode=i == 2)
os.makedirs(t.path("pv"), exist_ok=True)
open(t.path("pv", "run.pvd"), "w").write(
    '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n<Collection>\n'
    '<DataSet timestep="2.5" part="0" file="../series_2.vti"/>\n'
    '<DataSet timestep="0.5" part="0" file="../series_0.vti"/>\n'
    '<DataSet timestep="1.5" part="0" file="../series_1.vti"/>\n'
    '</Collection>\n</VTKFile>\n')
t.ok("convert", t.path("pv", "run.pvd"), "-o", t.path("run"))
check(t.info(t.path("run"))["steps"] == 3, "pvd: 3 steps")
check(t.info(t.path("run"))["times"] == [0.5, 1.5, 2.5], "pvd: the timesteps kept per step")
for i in range(3):
    check(np.array_equal(t.export_values(t.path("run"), i), steps[i]), f"pvd step {i}")

# refused inputs
raw = open(t.path("u8-app-raw.vti"), "rb").read()
i = raw.index(b"<AppendedData")
open(t.path("cut.vti"), "wb").write(raw[: i + 200])
t.fails("truncated raw", "cut.vti", "truncated", "convert", t.path("cut.vti"), "-o", t.path("x"))
raw = bytearray(open(t.path("i16-app-raw-z.vti"), "rb").read())
j = raw.index(b"_", raw.index(b"<AppendedData")) + 200
raw[j:j + 40] = bytes(40)
open(t.path("badz.vti"), "wb").write(bytes(raw))
t.fails("corrupt zlib", "badz.vti", "corrupted", "convert", t.path("badz.vti"), "-o", t.path("x"))
txt = open(t.path("u8-binary.vti")).read()
a = txt.index(">", txt.index('format="binary"')) + 30
open(t.path("b64.vti"), "w").write(txt[:a] + "!!!" + txt[a + 3:])
t.fails("bad base64", "b64.vti", "base64", "convert", t.path("b64.vti"), "-o", t.path("x"))
img = vtk.vtkImageData()
img.SetDimensions(3, 3, 3)
c = ns.numpy_to_vtk(np.zeros(8, np.float32))
c.SetName("c")
img.GetCellData().SetScalars(c)
w = vtk.vtkXMLImageDataWriter()
w.SetInputData(img)
w.SetFileName(t.path("cells.vti"))
w.Write()
t.fails("cell data", "cells.vti", "cell data", "convert", t.path("cells.vti"), "-o", t.path("x"))
img = vtk.vtkImageData()
img.SetDimensions(3, 3, 3)
vec = ns.numpy_to_vtk(np.zeros((27, 3), np.float32))
vec.SetName("vel")
img.GetPointData().AddArray(vec)
w.SetInputData(img)
w.SetFileName(t.path("vec.vti"))
w.Write()
t.fails("vector array", "vec.vti", "", "convert", t.path("vec.vti"), "--var", "vel", "-o", t.path("x"))
open(t.path("miss.pvd"), "w").write(
    '<VTKFile type="Collection"><Collection><DataSet timestep="0" file="series_0.vti"/>'
    '<DataSet timestep="1" file="nothere.vti"/></Collection></VTKFile>')
t.fails("pvd with a missing file", "nothere.vti", "cannot open", "convert", t.path("miss.pvd"), "-o",
        t.path("x"))
write(image(d), "same.vti", 2, False)
small = vtk.vtkImageData()
small.SetDimensions(4, 4, 4)
sa = ns.numpy_to_vtk(np.zeros(64, np.uint8))
sa.SetName("v")
small.GetPointData().SetScalars(sa)
w.SetInputData(small)
w.SetFileName(t.path("small.vti"))
w.Write()
t.fails("mismatched steps", "small.vti", "differ", "convert", t.path("same.vti"), t.path("small.vti"),
        "-o", t.path("x"))
open(t.path("notxml.vti"), "w").write("<VTKFile type='ImageData'><ImageData WholeExtent='0 1 0 1 0 1'")
t.fails("broken XML", "notxml.vti", "", "convert", t.path("notxml.vti"), "-o", t.path("x"))
check(not os.path.exists(t.path("x")), "a refused conversion left a store")
t.cleanup()
fmtlib.done()
