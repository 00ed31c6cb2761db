#!/usr/bin/env python3
"""trex export to NetCDF-4, HDF5 and VTK image data, read by the reference
readers (h5py, which reads netCDF-4 files as the HDF5 they are, and VTK's
vtkXMLImageDataReader) and converted back by trex:

- a store from an HDF5 file with a flipped axis, missing voxels (a
  _FillValue), a variable name, units and a time: the values (NaN where
  missing), coordinates or spacing/origin/direction, units, _FillValue and
  time in each format; converted back, the same values and geometry;
- the default export (codes) carries the linear map as scale_factor and
  add_offset, so NetCDF and HDF5 readers see values;
- an integer store exported as integers comes back bit for bit;
- an oblique direction: HDF5 and VTK keep it, NetCDF says once that it
  cannot (one warning line) and writes coordinates along the grid's axes;
- a box: its own origin;
- an existing file is refused without --force, a file in a folder that
  does not exist gives one line, and neither leaves a file behind.
usage: test_fmt_export.py TREX"""
import os
import sys

import numpy as np

import fmtlib
from fmtlib import check

h5py, = fmtlib.skip_unless("h5py")
t = fmtlib.Trex(sys.argv[1], "export")
rng = np.random.default_rng(11)

X, Y, Z = 9, 7, 5
vals = (rng.random((Z, Y, X)) * 40 - 5).astype(np.float32)  # (z, y, x)
miss = rng.random(vals.shape) < 0.1
vals[miss] = -999
flip = np.diag([1.0, -1.0, 1.0])
with h5py.File(t.path("in.h5"), "w") as f:
    ds = f.create_dataset("temperature", data=vals)
    ds.attrs["spacing"] = [0.5, 2.0, 3.0]
    ds.attrs["origin"] = [10.0, 20.0, -4.0]
    ds.attrs["direction"] = flip.ravel()
    ds.attrs["_FillValue"] = np.float32(-999)
    ds.attrs["units"] = "degC"
    ds.attrs["time"] = 42.5
    ds.attrs["time_units"] = "days since 2000-01-01"
t.ok("convert", t.path("in.h5"), "-o", t.path("s"), "--bits", "16")
info = t.info(t.path("s"))
check(info["variable"] == "temperature" and info["units"] == "degC",
      f"variable {info['variable']!r} units {info['units']!r}")
check(info["times"] == [42.5] and info["time_units"] == "days since 2000-01-01",
      f"times {info['times']} {info['time_units']!r}")
want = t.export_values(t.path("s"), 0).transpose(2, 1, 0)  # (z, y, x), NaN missing
check(np.array_equal(np.isnan(want), miss), "missing voxels in the store")
q = (np.nanmax(want) - np.nanmin(want)) / 65534 * 0.51  # half a code


def same(a, b):
    """a (read from an f32 export) is b (the store's values) as floats."""
    b = b.astype(np.float32).astype(np.float64)
    return a.shape == b.shape and np.array_equal(np.isnan(a), np.isnan(b)) and \
        np.array_equal(a[~np.isnan(a)], b[~np.isnan(b)])


def back(path, name):
    """Converted back by trex: (values (z, y, x), info)."""
    t.ok("convert", path, "-o", t.path(name), "--bits", "16")
    return t.export_values(t.path(name), 0).transpose(2, 1, 0), t.info(t.path(name))


# ---- values, every format ----
for ext in ("nc", "h5", "vti"):
    out = t.path(f"v.{ext}")
    _, err = t.ok("export", t.path("s"), "-t", 0, "-o", out, "--type", "f32")
    check(err == "", f".{ext}: a warning: {err!r}")
    got, binfo = back(out, f"back-{ext}")
    check(np.abs(np.nan_to_num(got - want)).max() <= q and
          np.array_equal(np.isnan(got), np.isnan(want)), f".{ext}: values converted back")
    for k in ("dims", "spacing", "origin", "direction"):
        check(np.allclose(binfo[k], info[k]), f".{ext}: {k} {binfo[k]} != {info[k]}")
    if ext != "vti":
        check(binfo["variable"] == "temperature" and binfo["units"] == "degC",
              f".{ext}: variable {binfo['variable']!r} units {binfo['units']!r}")
        check(binfo["times"] == [42.5], f".{ext}: times {binfo['times']}")

# NetCDF as h5py reads it: the variable over z, y, x coordinates, CF attributes
with h5py.File(t.path("v.nc"), "r") as f:
    v = f["temperature"]
    check(v.shape == (1, Z, Y, X), f".nc shape {v.shape}")
    check(same(v[0].astype(np.float64), want), ".nc values (h5py)")
    check(np.isnan(v.attrs["_FillValue"]).all(), f".nc _FillValue {v.attrs['_FillValue']}")
    check(v.attrs["units"] in (b"degC", "degC"), f".nc units {v.attrs['units']}")
    check(np.allclose(f["x"][:], 10 + 0.5 * np.arange(X)), f".nc x {f['x'][:]}")
    check(np.allclose(f["y"][:], 20 - 2.0 * np.arange(Y)), f".nc y (flipped) {f['y'][:]}")
    check(np.allclose(f["z"][:], -4 + 3.0 * np.arange(Z)), f".nc z {f['z'][:]}")
    check(f["time"][:].tolist() == [42.5], f".nc time {f['time'][:]}")
    check(f["time"].attrs["units"] in (b"days since 2000-01-01", "days since 2000-01-01"),
          ".nc time units")
# HDF5 as h5py reads it
with h5py.File(t.path("v.h5"), "r") as f:
    v = f["temperature"]
    check(same(v[:].astype(np.float64), want), ".h5 values (h5py)")
    check(np.allclose(v.attrs["spacing"], [0.5, 2, 3]) and
          np.allclose(v.attrs["origin"], [10, 20, -4]) and
          np.allclose(v.attrs["direction"], flip.ravel()), ".h5 geometry attributes")
# VTK as vtkXMLImageDataReader reads it
try:
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(t.path("v.vti"))
    r.Update()
    img = r.GetOutput()
    arr = img.GetPointData().GetArray("temperature")
    check(arr is not None, ".vti: no array named temperature")
    if arr is not None:
        a = vtk_to_numpy(arr).reshape(Z, Y, X).astype(np.float64)
        check(same(a, want), ".vti values (VTK)")
    check(img.GetDimensions() == (X, Y, Z), f".vti dims {img.GetDimensions()}")
    check(np.allclose(img.GetOrigin(), [10, 20, -4]) and np.allclose(img.GetSpacing(), [0.5, 2, 3]),
          f".vti origin {img.GetOrigin()} spacing {img.GetSpacing()}")
    dm = img.GetDirectionMatrix()
    d = np.array([[dm.GetElement(i, j) for j in range(3)] for i in range(3)])
    check(np.allclose(d, flip), f".vti direction {d}")
except ImportError:
    print("note: python3-vtk9 not installed; .vti not read by VTK", file=sys.stderr)

# ---- codes: scale_factor/add_offset make values ----
for ext in ("nc", "h5"):
    out = t.path(f"c.{ext}")
    t.ok("export", t.path("s"), "-t", 0, "-o", out)
    with h5py.File(out, "r") as f:
        v = f["temperature"]
        c = v[:].astype(np.float64).reshape(Z, Y, X)
        phys = c * float(v.attrs["scale_factor"]) + float(v.attrs["add_offset"])
        fill = float(np.ravel(v.attrs["_FillValue"])[0])
        check(fill == 0 and np.array_equal(c == 0, miss), f".{ext} codes: missing as code 0")
        check(np.abs(phys[~miss] - want[~miss]).max() <= q * 1.01,
              f".{ext} codes: scaled values off by {np.abs(phys[~miss] - want[~miss]).max()}")
    got, _ = back(out, f"cback-{ext}")
    check(np.abs(np.nan_to_num(got - want)).max() <= 2 * q and
          np.array_equal(np.isnan(got), miss), f".{ext} codes converted back")

# ---- integers come back bit for bit ----
ints = rng.integers(-3000, 3000, size=(Z, Y, X)).astype(np.int16)
ints.tofile(t.path("i.raw"))
t.ok("convert", t.path("i.raw"), "--dims", f"{X},{Y},{Z}", "--type", "i16", "-o", t.path("i"))
for ext in ("nc", "h5", "vti"):
    out = t.path(f"i.{ext}")
    t.ok("export", t.path("i"), "-t", 0, "-o", out, "--type", "i16")
    got, _ = back(out, f"iback-{ext}")
    check(np.array_equal(got, ints), f".{ext}: i16 values not bit for bit")
with h5py.File(t.path("i.nc"), "r") as f:
    check(f["values"].dtype == np.int16 and np.array_equal(f["values"][:], ints),
          ".nc i16 (h5py): the unnamed variable is 'values'")

# ---- an oblique direction ----
c, s_ = np.cos(0.5), np.sin(0.5)
rot = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
t.ok("convert", t.path("i.raw"), "--dims", f"{X},{Y},{Z}", "--type", "i16", "-o", t.path("o"),
     "--direction", ",".join(f"{x:.17g}" for x in rot.ravel()))
oinfo = t.info(t.path("o"))
for ext in ("h5", "vti"):
    out = t.path(f"o.{ext}")
    _, err = t.ok("export", t.path("o"), "-t", 0, "-o", out, "--type", "i16")
    check(err == "", f"oblique .{ext}: {err!r}")
    _, binfo = back(out, f"oback-{ext}")
    check(np.allclose(binfo["direction"], oinfo["direction"]),
          f"oblique .{ext}: direction {binfo['direction']}")
_, err = t.ok("export", t.path("o"), "-t", 0, "-o", t.path("o.nc"), "--type", "i16")
lines = [l for l in err.splitlines() if l.strip()]
check(len(lines) == 1 and "direction" in err and "o.nc" in err, f"oblique .nc: warning {err!r}")

# ---- a box has its own origin ----
t.ok("export", t.path("s"), "-t", 0, "-o", t.path("box.h5"), "--type", "f32",
     "--box", "2,1,1,7,6,4")
with h5py.File(t.path("box.h5"), "r") as f:
    v = f["temperature"]
    check(v.shape == (3, 5, 5) and same(v[:].astype(np.float64), want[1:4, 1:6, 2:7]), "box values")
    check(np.allclose(v.attrs["origin"], [10 + 2 * 0.5, 20 - 1 * 2.0, -4 + 3.0]),
          f"box origin {v.attrs['origin']}")

# ---- outputs appear whole or not at all ----
for ext in ("nc", "h5", "vti"):
    out = t.path(f"v.{ext}")
    before = open(out, "rb").read()
    t.fails(f"existing .{ext}", out, "already exists", "export", t.path("s"), "-t", 0, "-o", out)
    check(open(out, "rb").read() == before, f"existing .{ext} changed")
    nodir = t.path("no-such-dir", f"x.{ext}")
    t.fails(f".{ext} in a missing folder", nodir, "cannot create", "export", t.path("s"), "-t", 0,
            "-o", nodir)
leftover = [n for n in os.listdir(t.dir) if ".tmp-" in n]
check(not leftover, f"temporaries left: {leftover}")

t.cleanup()
fmtlib.done()
