#!/usr/bin/env python3
"""HDF5 input against h5py (HDF5's reference writer in Python).

- a 4-D dataset, time first, chunked and gzip-compressed, in a group, with
  spacing/origin/direction attributes: steps, exact values, geometry;
- one 3-D float dataset per file, several files: the steps in order;
- a _FillValue attribute counts as missing;
- --dataset picks one of several; several candidates, a missing dataset, a
  2-D dataset, a truncated file, files of other shapes and a file on which
  libhdf5 loops (given up after TREX_LIB_GUARD_SECONDS) each give one line
  naming the file.
usage: test_fmt_hdf5.py TREX"""
import os
import sys

import numpy as np

import fmtlib
from fmtlib import check

h5py, = fmtlib.skip_unless("h5py")
t = fmtlib.Trex(sys.argv[1], "hdf5")
rng = np.random.default_rng(5)

# 4-D, time first, chunked (chunks span several planes) and compressed
d = rng.integers(0, 60000, size=(3, 20, 14, 11)).astype(np.uint16)  # (t, z, y, x)
perm = np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], float)  # rows; columns are axes
with h5py.File(t.path("a.h5"), "w") as f:
    ds = f.create_dataset("/sim/density", data=d, chunks=(1, 8, 7, 11), compression="gzip")
    ds.attrs["spacing"] = [0.5, 1.0, 2.0]
    ds.attrs["origin"] = [1.0, -2.0, 3.0]
    ds.attrs["direction"] = perm.ravel()
    f.create_dataset("/sim/note", data=np.arange(5))
out, _ = t.ok("convert", t.path("a.h5"), "-o", t.path("a"), "--brick", "8")
info = t.info(t.path("a"))
check(info["dims"] == [11, 14, 20] and info["steps"] == 3, f"dims {info['dims']} steps {info['steps']}")
check(info["spacing"] == [0.5, 1.0, 2.0] and info["origin"] == [1.0, -2.0, 3.0],
      f"spacing {info['spacing']} origin {info['origin']}")
check(np.array_equal(np.array(info["direction"]).T, perm), f"direction {info['direction']}")
check("exact" in out, f"u16 not exact: {out}")
for s in range(3):
    v = t.export_values(t.path("a"), s).transpose(2, 1, 0)
    check(np.array_equal(v, d[s]), f"step {s}: values differ")

# one 3-D float dataset per file; a _FillValue
files = []
f32 = rng.random((3, 6, 7, 8)).astype(np.float32)
f32[1, 2, 3, 4] = -999
for s in range(3):
    p = t.path(f"s{s}.h5")
    with h5py.File(p, "w") as f:
        ds = f.create_dataset("field", data=f32[s])
        ds.attrs["_FillValue"] = np.float32(-999)
    files.append(p)
t.ok("convert", *files, "-o", t.path("s"), "--bits", "16")
info = t.info(t.path("s"))
check(info["steps"] == 3 and info["counts"]["nan"] == 1, f"steps {info['steps']}, missing "
      f"{info['counts']['nan']}")
v = t.export_values(t.path("s"), 2).transpose(2, 1, 0)
check(np.abs(v - f32[2]).max() < 1e-4, "step 2 values")

# --dataset, and the errors
with h5py.File(t.path("two.h5"), "w") as f:
    f.create_dataset("a", data=np.zeros((3, 3, 3), np.uint8))
    f.create_dataset("g/b", data=np.ones((2, 3, 3, 3), np.int16))
    f.create_dataset("flat", data=np.ones((4, 4), np.int16))
t.fails("two volumes", "two.h5", "--dataset", "convert", t.path("two.h5"), "-o", t.path("x"))
err = t.fails("no such dataset", "two.h5", "nope", "convert", t.path("two.h5"), "--dataset",
              "nope", "-o", t.path("x"))
check("/g/b" in err and "/a" in err, f"the list of datasets: {err}")
t.fails("2-D", "two.h5", "dimensions", "convert", t.path("two.h5"), "--dataset", "flat", "-o",
        t.path("x"))
t.ok("convert", t.path("two.h5"), "--dataset", "/g/b", "-o", t.path("b"))
check(t.info(t.path("b"))["steps"] == 2, "--dataset /g/b: 2 steps")
raw = open(t.path("a.h5"), "rb").read()
open(t.path("cut.h5"), "wb").write(raw[: len(raw) * 2 // 3])
t.fails("truncated", "cut.h5", "", "convert", t.path("cut.h5"), "-o", t.path("x"))
open(t.path("junk.h5"), "wb").write(b"not hdf5 at all" * 40)
t.fails("not HDF5", "junk.h5", "not a readable HDF5", "convert", t.path("junk.h5"), "-o", t.path("x"))
with h5py.File(t.path("other.h5"), "w") as f:
    f.create_dataset("field", data=np.zeros((6, 7, 9), np.float32))
t.fails("other dims", "other.h5", "differ", "convert", files[0], t.path("other.h5"), "-o", t.path("x"))
# a file on which libhdf5 1.10 loops for ever (found by fuzz_sources): the
# parse runs first in a child (io/guard.c), given up after the limit
seed = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "fuzz_sources",
                    "hdf5-libhdf5-loops")
open(t.path("loops.h5"), "wb").write(open(seed, "rb").read()[1:])
os.environ["TREX_LIB_GUARD_SECONDS"] = "1"
t.fails("libhdf5 loops", "loops.h5", "did not finish", "convert", t.path("loops.h5"), "-o",
        t.path("x"))
# (a crash in the child is tests/test_guard.c's)
del os.environ["TREX_LIB_GUARD_SECONDS"]
check(not os.path.exists(t.path("x")), "a refused conversion left a store")
t.cleanup()
fmtlib.done()
