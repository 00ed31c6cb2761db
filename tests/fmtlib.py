"""Helpers of the users'-format tests (tests/test_fmt_*.py): run trex, read
its JSON and exports, compare rendered PNGs.  Each test exits 0 pass, 1 fail,
77 skip (a reference writer missing)."""
import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

failures = 0


def skip_unless(*modules):
    """Import the reference writers or exit 77 naming what is missing."""
    out = []
    for m in modules:
        try:
            out.append(__import__(m))
        except ImportError:
            print(f"skip: python module {m} is not installed", file=sys.stderr)
            sys.exit(77)
    return out


def check(cond, msg):
    global failures
    if not cond:
        failures += 1
        print(f"FAIL: {msg}", file=sys.stderr)
    return cond


def done():
    if failures:
        print(f"{failures} check(s) failed", file=sys.stderr)
    sys.exit(1 if failures else 0)


class Trex:
    def __init__(self, exe, name):
        self.exe = exe
        self.dir = tempfile.mkdtemp(prefix=f"trex-{name}-")

    def path(self, *p):
        return os.path.join(self.dir, *p)

    def run(self, *args):
        """(exit status, stdout, stderr)"""
        p = subprocess.run([self.exe, *map(str, args)], capture_output=True, text=True)
        return p.returncode, p.stdout, p.stderr

    def ok(self, *args):
        rc, out, err = self.run(*args)
        if rc != 0:
            print(f"FATAL: trex {' '.join(map(str, args))} -> {rc}\n{err}", file=sys.stderr)
            sys.exit(1)
        return out, err

    def fails(self, what, must_name, must_say, *args):
        """A refused input: non-zero exit, one line naming the file and the problem,
        and no store left behind."""
        rc, out, err = self.run(*args)
        lines = [l for l in err.splitlines() if l.strip()]
        check(rc != 0, f"{what}: exit 0")
        check(len(lines) == 1, f"{what}: {len(lines)} lines of error: {err!r}")
        check(must_name in err, f"{what}: the message does not name {must_name}: {err!r}")
        check(must_say in err, f"{what}: the message does not say '{must_say}': {err!r}")
        return err

    def info(self, store):
        out, _ = self.ok("info", "--json", store)
        return json.loads(out)

    def export_values(self, store, step, box=None):
        """Step `step` as float64 values, indexed [x, y, z]."""
        out = self.path(f"export-{os.path.basename(store)}-{step}.nrrd")
        args = ["export", store, "-t", step, "-o", out, "--type", "f64", "--values", "--force"]
        if box:
            args += ["--box", box]
        self.ok(*args)
        raw = open(out, "rb").read()
        i = raw.index(b"\n\n") + 2
        sizes = [l for l in raw[:i].decode().splitlines() if l.startswith("sizes:")][0]
        nx, ny, nz = map(int, sizes.split()[1:4])
        return np.frombuffer(raw[i:], dtype="<f8").reshape(nz, ny, nx).transpose(2, 1, 0)

    def render(self, store, name, view, renderer="raycast"):
        out = self.path(name + ".png")
        self.ok("render", store, "-t", 0, "-o", out, "--size", "96x80", "--ert", "1",
                "--renderer", renderer, *view.split())
        return out

    def cleanup(self):
        if not os.environ.get("TREX_KEEP_TMP"):
            shutil.rmtree(self.dir, ignore_errors=True)


def affine(info):
    """The store's 4x4 index-to-world matrix from info --json."""
    d = np.array(info["direction"], float).T  # rows of the JSON are axis vectors
    m = np.eye(4)
    m[:3, :3] = d * np.array(info["spacing"], float)
    m[:3, 3] = info["origin"]
    return m


# the renderers to compare in (TREX_TEST_NO_SLICER: the ray caster only,
# for the TSan build, tests/CMakeLists.txt)
RENDERERS = ("raycast",) if os.environ.get("TREX_TEST_NO_SLICER") else ("raycast", "slicer")


def same_picture(a, b, what, renderer="raycast"):
    """The ray caster within 3/255 everywhere; the slicer too, but for a few
    pixels on the volume's outer faces (docs/SLICER.md)."""
    from PIL import Image
    pa = np.asarray(Image.open(a).convert("RGB"), dtype=int)
    pb = np.asarray(Image.open(b).convert("RGB"), dtype=int)
    d = np.abs(pa - pb).max(axis=2)
    lit = (pa > 0).any(axis=2).mean()
    check(lit > 0.05, f"{what}: {a} is nearly black (the view misses the data)")
    off = (d > 3).mean()
    ok = d.max() <= 3 or (renderer == "slicer" and off <= 0.002 and d.max() <= 24)
    check(ok and d.mean() < 0.05 * 3,
          f"{what} ({renderer}): differs by up to {d.max()} ({100 * off:.2f} % of pixels by > 3)")
