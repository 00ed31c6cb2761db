#!/usr/bin/env python3
"""NetCDF input against ncgen, libnetcdf's own writer (netcdf-bin), in the
classic and the netCDF-4 formats.

- a packed short variable (time, depth, lat, lon) with scale_factor,
  add_offset and _FillValue: the steps, the values (exact: the packed
  integers are kept), the missing voxels counted, spacing and origin from
  the coordinate variables, latitude decreasing as a flipped y axis, the
  physical value of every voxel as CF says (stored * scale + offset);
- missing_value and valid_range mean missing too; a float variable's
  default fill value is missing;
- two files concatenated in time;
- --var picks a variable, several candidates or a missing variable give
  one line listing them; a truncated file, a file that is not NetCDF and
  files whose variables differ in shape each give one line naming the file.
usage: test_fmt_netcdf.py TREX"""
import os
import re
import shutil
import subprocess
import sys

import numpy as np

import fmtlib
from fmtlib import check

t = fmtlib.Trex(sys.argv[1], "netcdf")
if not shutil.which("ncgen"):
    print("skip: ncgen (netcdf-bin) is not installed", file=sys.stderr)
    sys.exit(77)
rng = np.random.default_rng(11)


def arr(a, fmt="{}"):
    return ", ".join(fmt.format(x) for x in np.asarray(a).ravel())


def ncgen(name, cdl, kind):
    open(t.path(name + ".cdl"), "w").write(cdl)
    subprocess.run(["ncgen", "-k", kind, "-o", t.path(name), t.path(name + ".cdl")], check=True)
    return t.path(name)


T, Z, Y, X = 3, 4, 5, 6
packed = rng.integers(-500, 3000, size=(T, Z, Y, X)).astype(np.int16)
fill = (packed == packed[0, 0, 0, 0]) | (rng.random(packed.shape) < 0.05)
packed[fill] = -32767
lat = np.array([40.0, 39.5, 39.0, 38.5, 38.0])
lon = np.array([-10.0, -9.0, -8.0, -7.0, -6.0, -5.0])
depth = np.array([0.0, 25.0, 50.0, 75.0])


def cdl(name, data, times, extra=""):
    return f"""netcdf {name} {{
dimensions: time = UNLIMITED ; depth = {Z} ; lat = {Y} ; lon = {X} ;
variables:
  double time(time) ; time:units = "days since 2000-01-01" ;
  double depth(depth) ; depth:units = "m" ;
  double lat(lat) ; lat:units = "degrees_north" ;
  double lon(lon) ; lon:units = "degrees_east" ;
  short temp(time, depth, lat, lon) ; temp:_FillValue = -32767s ;
    temp:scale_factor = 0.01 ; temp:add_offset = 15.0 ; temp:units = "degC" ;
  {extra}
data:
  time = {arr(times)} ;
  depth = {arr(depth)} ;
  lat = {arr(lat)} ;
  lon = {arr(lon)} ;
  temp = {arr(data)} ;
}}"""


for kind, name in (("classic", "c.nc"), ("nc4", "n4.nc")):
    f = ncgen(name, cdl("t", packed, range(T)), kind)
    store = t.path(name + ".trex")
    out, _ = t.ok("convert", f, "-o", store, "--brick", "4")
    info = t.info(store)
    check(info["dims"] == [X, Y, Z] and info["steps"] == T, f"{name}: dims {info['dims']}")
    check(info["spacing"] == [1.0, 0.5, 25.0], f"{name}: spacing {info['spacing']}")
    check(info["origin"] == [-10.0, 40.0, 0.0], f"{name}: origin {info['origin']}")
    check(info["direction"] == [[1, 0, 0], [0, -1, 0], [0, 0, 1]],
          f"{name}: latitude decreasing is a flipped y: {info['direction']}")
    check("exact" in out, f"{name}: packed shorts not kept exactly: {out}")
    check(info["times"] == [0, 1, 2] and info["time_units"] == "days since 2000-01-01",
          f"{name}: the time coordinate per step: {info['times']} {info.get('time_units')}")
    check(info["counts"]["nan"] == int(fill.sum()),
          f"{name}: {info['counts']['nan']} missing voxels counted, {fill.sum()} in the file")
    phys = packed.astype(float) * 0.01 + 15.0
    for s in range(T):
        v = t.export_values(store, s).transpose(2, 1, 0)  # to NetCDF order (z, y, x)
        ok = ~fill[s]
        check(np.allclose(v[ok], phys[s][ok], rtol=0, atol=1e-9),
              f"{name} step {s}: values differ by {np.abs(v[ok] - phys[s][ok]).max()}")

# missing_value and valid_range; a float variable's default fill
f32 = rng.random((Z, Y, X)).astype(np.float32) * 10
f32[1, 2, 3] = 9.9692099683868690e+36  # NC_FILL_FLOAT: never written
f32[0, 0, 1] = -5
f32[2, 2, 2] = 99
f32[3, 1, 1] = -1
cdl2 = f"""netcdf m {{
dimensions: z = {Z} ; y = {Y} ; x = {X} ;
variables:
  float v(z, y, x) ; v:valid_range = 0.f, 50.f ; v:missing_value = -1.f ;
data:
  v = {arr(f32, "{:.9g}")} ;
}}"""
f = ncgen("m.nc", cdl2, "nc4")
t.ok("convert", f, "-o", t.path("m"))
info = t.info(t.path("m"))
check(info["counts"]["nan"] == 4, f"fill, missing_value and valid_range: {info['counts']['nan']} missing")
check(info["steps"] == 1 and info["dims"] == [X, Y, Z], "a 3-D variable is one step")

# uneven depth levels (19, 0 .. 1000 m): resampled to the finest step (10 m),
# the levels kept in the store, the resampling error as numpy finds it
levels = np.array([0, 10, 20, 30, 50, 75, 100, 125, 150, 200, 250, 300, 400, 500, 600, 700,
                   800, 900, 1000], float)
xs = np.arange(X, dtype=float)
temp = (20 * np.exp(-levels / 200))[:, None, None] + xs[None, None, :] * 0.5 + np.zeros((1, Y, 1))
cdl3 = f"""netcdf d {{
dimensions: depth = {len(levels)} ; lat = {Y} ; lon = {X} ;
variables:
  double depth(depth) ; depth:units = "m" ; depth:positive = "down" ;
  double lat(lat) ; double lon(lon) ;
  double t(depth, lat, lon) ;
data:
  depth = {arr(levels)} ; lat = {arr(lat)} ; lon = {arr(lon)} ;
  t = {arr(temp, "{:.17g}")} ;
}}"""
f = ncgen("depth.nc", cdl3, "nc4")
out, _ = t.ok("convert", f, "-o", t.path("depth"), "--bits", "16")
info = t.info(t.path("depth"))
check(info["dims"][2] == 101 and info["spacing"][2] == 10, f"resampled z: {info['dims']} {info['spacing']}")
check(info["levels"] == list(levels), f"levels kept: {info['levels']}")
u = np.arange(101) * 10.0
want = np.stack([np.interp(u, levels, temp[:, 0, i]) for i in range(X)], axis=1)  # (z, x)
v = t.export_values(t.path("depth"), 0)  # [x, y, z]
q = (temp.max() - temp.min()) / 65534 / 2 * 1.01
check(np.abs(v[:, 0, :].T - want).max() <= q, f"resampled values off by {np.abs(v[:, 0, :].T - want).max()}")
errs = []
for k, c in enumerate(levels):
    j = int(np.ceil(c / 10))
    if c % 10 and 0 < j < 101:  # strictly between planes j - 1 and j
        back = want[j - 1] + (c - u[j - 1]) / 10 * (want[j] - want[j - 1])
        errs.append(np.abs(temp[k, 0] - back).max())
want_err = max(errs) if errs else 0.0
m = re.search(r"largest resampling error ([0-9.e+-]+)", out)
check(m and abs(float(m.group(1)) - want_err) <= 1e-3 * max(want_err, 1e-9) + 1e-12,
      f"resampling error: {m.group(1) if m else out} reported, numpy {want_err}")
t.ok("export", t.path("depth"), "-t", 0, "-o", t.path("depth.nrrd"))
check(b"trex original z levels:=0 10 20" in open(t.path("depth.nrrd"), "rb").read(600),
      "export keeps the levels")

# two files, concatenated in time
a = ncgen("a.nc", cdl("a", packed[:2], [0, 1]), "nc4")
b = ncgen("b.nc", cdl("b", packed[2:], [2]), "classic")
t.ok("convert", a, b, "-o", t.path("ab"))
check(t.info(t.path("ab"))["steps"] == 3, "two files: 3 steps")
check(t.info(t.path("ab"))["times"] == [0, 1, 2], "two files: their times in order")
v = t.export_values(t.path("ab"), 2).transpose(2, 1, 0)
check(np.allclose(v[~fill[2]], (packed[2].astype(float) * 0.01 + 15)[~fill[2]]),
      "the second file's step")

# --var, and the errors
two = cdl("two", packed, range(T), extra="float salt(time, depth, lat, lon) ;").replace(
    "temp = ", f"salt = {arr(np.ones(packed.size))} ;\n  temp = ")
f = ncgen("two.nc", two, "nc4")
t.fails("two volumes", "two.nc", "--var", "convert", f, "-o", t.path("x"))
err = t.fails("no such variable", "two.nc", "salt", "convert", f, "--var", "nope", "-o", t.path("x"))
check("temp" in err, f"the list of variables: {err}")
t.ok("convert", f, "--var", "salt", "-o", t.path("salt"))
check(t.info(t.path("salt"))["values_present"] == [1, 1], "--var salt: the salt variable")
raw = open(t.path("c.nc"), "rb").read()
open(t.path("cut.nc"), "wb").write(raw[: len(raw) // 2])
t.fails("truncated classic file", "cut.nc", "", "convert", t.path("cut.nc"), "-o", t.path("x"))
open(t.path("junk.nc"), "wb").write(b"this is not netcdf" * 10)
t.fails("not NetCDF", "junk.nc", "not a readable NetCDF", "convert", t.path("junk.nc"), "-o",
        t.path("x"))
small = cdl("s", packed[:, :, :4, :], range(T)).replace(f"lat = {Y}", "lat = 4").replace(
    f"lat = {arr(lat)}", f"lat = {arr(lat[:4])}")
f = ncgen("small.nc", small, "nc4")
t.fails("other dims", "small.nc", "differ", "convert", t.path("c.nc"), f, "-o", t.path("x"))
check(not os.path.exists(t.path("x")), "a refused conversion left a store")
t.cleanup()
fmtlib.done()
