#!/usr/bin/env python3
"""trex probe (issue 14): exact at voxel centres, trilinear between, within
its error bound of the original floats, in the store's geometry (spacing,
origin and a flipped axis), missing where the data is missing (the
renderers' rule: valid corners renormalised, missing below half the
weight), a time series over steps as CSV and JSON, a one-voxel volume, and
a point outside refused in one line.
usage: test_probe.py TREX"""
import csv
import io
import json
import sys

import numpy as np

import fmtlib
from fmtlib import check

t = fmtlib.Trex(sys.argv[1], "probe")
rng = np.random.default_rng(3)
X, Y, Z = 9, 7, 6
f = (rng.random((2, Z, Y, X)) * 50 - 10).astype(np.float32)  # (t, z, y, x)
f[1] = f[0] + 1
f[0, 2, 3, 4] = np.nan  # one missing voxel in step 0
for s in range(2):
    f[s].tofile(t.path(f"s{s}.raw"))
sp, org = np.array([0.5, 2.0, 1.5]), np.array([10.0, -3.0, 4.0])
D = np.diag([1.0, -1.0, 1.0])  # y flipped
t.ok("convert", t.path("s0.raw"), t.path("s1.raw"), "--dims", f"{X},{Y},{Z}", "--type", "f32",
     "--spacing", "0.5,2,1.5", "--origin", "10,-3,4", "--direction", "1,0,0,0,-1,0,0,0,1",
     "-o", t.path("p"), "--bits", "16")
deq = [t.export_values(t.path("p"), s) for s in range(2)]  # [x, y, z], NaN missing


def world(ijk):
    return org + D @ (sp * np.asarray(ijk, float))


def probe(*args):
    out, _ = t.ok("probe", t.path("p"), *args)
    return list(csv.DictReader(io.StringIO(out)))


def trilinear(vol, ijk):
    """The renderers' rule on vol [x, y, z]: valid corners renormalised."""
    i0 = np.minimum(np.floor(ijk).astype(int), np.array([X, Y, Z]) - 2)
    fr = np.asarray(ijk) - i0
    s = w = 0.0
    for k in range(8):
        c = [(k >> a) & 1 for a in range(3)]
        wk = np.prod([fr[a] if c[a] else 1 - fr[a] for a in range(3)])
        v = vol[i0[0] + c[0], i0[1] + c[1], i0[2] + c[2]]
        if wk > 0 and not np.isnan(v):
            s += wk * v
            w += wk
    return s / w if w >= 0.5 else np.nan


orig = [f[s].transpose(2, 1, 0).astype(np.float64) for s in range(2)]
# voxel centres: exact (the dequantized value), within the bound of the floats
for ijk in [(0, 0, 0), (8, 6, 5), (3, 2, 1), (4, 3, 3)]:
    p = world(ijk)
    r = probe("--at", ",".join(map(repr, p)), "-t", "0")[0]
    v, b = float(r["value"]), float(r["error_bound"])
    check(abs(v - deq[0][ijk]) <= 1e-12 * max(1, abs(v)), f"centre {ijk}: {v} vs {deq[0][ijk]}")
    check(abs(v - orig[0][ijk]) <= b * (1 + 1e-9), f"centre {ijk}: {v} off the float {orig[0][ijk]} by more than {b}")
# between centres: trilinear, of the dequantized values and within the bound of the floats
for _ in range(25):
    ijk = rng.random(3) * (np.array([X, Y, Z]) - 1)
    rows = probe("--at", ",".join(map(repr, world(ijk))))
    check(len(rows) == 2 and [r["step"] for r in rows] == ["0", "1"], f"steps: {rows}")
    for s in range(2):
        want, wf = trilinear(deq[s], ijk), trilinear(orig[s], ijk)
        got = rows[s]
        if np.isnan(want):
            check(got["missing"] == "1" and got["value"] == "", f"{ijk} step {s}: not missing {got}")
            continue
        v, b = float(got["value"]), float(got["error_bound"])
        check(abs(v - want) <= 1e-9 * max(1, abs(want)), f"{ijk} step {s}: {v} vs trilinear {want}")
        check(abs(v - wf) <= b * (1 + 1e-9), f"{ijk} step {s}: {v} vs the floats' {wf} (bound {b})")
# next to the missing voxel (4, 3, 2): nearer it missing, further renormalised
for ijk, miss in [((4.1, 3.1, 2.1), True), ((4.9, 3.0, 2.0), False)]:
    r = probe("--at", ",".join(map(repr, world(ijk))), "-t", "0")[0]
    want = trilinear(deq[0], np.array(ijk))
    check((r["missing"] == "1") == miss, f"near the missing voxel {ijk}: {r}")
    if not miss:
        check(abs(float(r["value"]) - want) <= 1e-9 * abs(want), f"renormalised {ijk}: {r['value']} vs {want}")
# JSON: the same numbers
p = world((2.5, 1.5, 4.25))
out, _ = t.ok("probe", t.path("p"), "--at", ",".join(map(repr, p)), "--steps", "0:1", "--json")
js = json.loads(out)
csvr = probe("--at", ",".join(map(repr, p)), "--steps", "0:1")
check(len(js) == 2 and all(abs(js[s]["value"] - float(csvr[s]["value"])) == 0 for s in range(2)),
      f"JSON {js} vs CSV {csvr}")
check(abs(js[1]["value"] - js[0]["value"] - 1) < 1e-3, "step 1 is step 0 + 1")
# outside, bad steps: one line naming the store, exit 1
t.fails("outside", t.path("p"), "outside the volume", "probe", t.path("p"), "--at", "0,0,0")
t.fails("bad step", t.path("p"), "do not exist", "probe", t.path("p"), "--at",
        ",".join(map(repr, world((1, 1, 1)))), "-t", "7")
# a one-voxel volume
np.array([42.0], np.float32).tofile(t.path("one.raw"))
t.ok("convert", t.path("one.raw"), "--dims", "1,1,1", "--type", "f32", "-o", t.path("one"))
out, _ = t.ok("probe", t.path("one"), "--at", "0,0,0")
r = list(csv.DictReader(io.StringIO(out)))[0]
check(abs(float(r["value"]) - 42) <= float(r["error_bound"]) + 1e-12, f"one voxel: {r}")
# play --probe: its report has the values trex probe gives for each frame's
# step, and each frame differs from the unprobed one only in small white
# crosses (the markers)
from PIL import Image

pts = [world((2.5, 1.5, 4.25)), world((6, 5, 1))]
pargs = [a for q in pts for a in ("--probe", ",".join(map(repr, q)))]
t.ok("play", t.path("p"), "--size", "48x40", "--steps", "1:0", "-q", "-o", t.path("plain"))
t.ok("play", t.path("p"), "--size", "48x40", "--steps", "1:0", "-q", "-o", t.path("marked"),
     "--report", t.path("rep.json"), *pargs)
rep = json.load(open(t.path("rep.json")))
check(len(rep["probes"]) == 2, f"probes in the report: {rep.get('probes')}")
for k, q in enumerate(pts):
    want = probe("--at", ",".join(map(repr, q)), "--steps", "0:1")
    got = rep["probes"][k]["values"]
    check(got == [float(want[1]["value"]), float(want[0]["value"])],
          f"probe {k}: report {got}, trex probe {[w['value'] for w in want]}")
for i in range(2):
    a = np.asarray(Image.open(t.path("plain", f"frame_{i:06d}.png")).convert("RGB"), int)
    b = np.asarray(Image.open(t.path("marked", f"frame_{i:06d}.png")).convert("RGB"), int)
    diff = np.argwhere((a != b).any(axis=2))
    white = (b == 255).all(axis=2)
    check(len(diff) > 0 and white.sum() >= 2 * 9, f"frame {i}: no markers drawn")
    check(np.array_equal(np.argwhere(white), np.argwhere(white & (a != b).any(axis=2)) ) or
          (a[white] == 255).all(), f"frame {i}: white pixels that are not markers")
    check(len(diff) <= 2 * (9 * 3 + 9 * 3), f"frame {i}: {len(diff)} pixels changed, more than two crosses")
t.fails("probe outside", "--probe", "outside the volume", "play", t.path("p"), "-q",
        "--size", "8x8", "--probe", "0,0,0")
t.cleanup()
fmtlib.done()
