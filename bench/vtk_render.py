#!/usr/bin/env python3
"""bench/vtk_render.py - the VTK side of bench/bench_render_vtk.sh.

Three subcommands:

  render    ray cast a raw u8/u16 volume with vtkFixedPointVolumeRayCastMapper
            (--mapper fixed, the CPU) or vtkOpenGLGPUVolumeRayCastMapper
            (--mapper gpu, on whatever GL the display has: llvmpipe under
            Xvfb) under trex's conventions (docs/RENDER.md, docs/TRANSFER.md),
            time N frames after a warm-up and write the last frame as a PNG.
  compare   RMSE / mean / max abs error of PNGs against a reference PNG (all
            in [0,1] RGB), plus an alignment check (silhouette overlap and
            the best integer shift / flip against the reference).
  nifti2raw the voxels of a NIfTI-1 file (.nii or .nii.gz, u8/i16/u16) as a
            raw file, x fastest; prints "dims X,Y,Z spacing X,Y,Z type T".

Needs python3-vtk9 and python3-numpy (Debian); `render` needs an X display
(run it under xvfb-run) or a VTK built for offscreen rendering.  See
bench/README.md.
"""

import argparse
import json
import math
import os
import statistics
import sys
import time


def die(msg):
    print("vtk_render: " + msg, file=sys.stderr)
    sys.exit(1)


def need_modules():
    missing = []
    try:
        import numpy  # noqa: F401
    except ImportError:
        missing.append("numpy (apt-get install python3-numpy)")
    try:
        import vtkmodules  # noqa: F401
    except ImportError:
        missing.append("vtk (apt-get install python3-vtk9)")
    if missing:
        die("missing python modules for %s: %s" % (sys.executable, ", ".join(missing)))


def triple(s, kind=float):
    p = s.split(",")
    if len(p) != 3:
        raise argparse.ArgumentTypeError("expected X,Y,Z, got '%s'" % s)
    return [kind(v) for v in p]


def size2(s):
    p = s.lower().split("x")
    if len(p) != 2:
        raise argparse.ArgumentTypeError("expected WxH, got '%s'" % s)
    return int(p[0]), int(p[1])


# ---- transfer function (docs/TRANSFER.md) ----------------------------------
def read_tf(path):
    """Returns (colour points [(x, r, g, b)], opacity points [(x, a)]), in file
    order, physical values."""
    with open(path, "r", encoding="utf-8") as f:
        text = f.read()
    color, opacity = [], []
    if text.lstrip()[:1] in ("{", "["):
        obj = json.loads(text)
        if isinstance(obj, list):
            obj = obj[0]
        rgb = obj.get("RGBPoints", [])
        for i in range(0, len(rgb) - 3, 4):
            color.append(tuple(float(v) for v in rgb[i:i + 4]))
        pts = obj.get("Points", [])
        for i in range(0, len(pts) - 1, 4):
            opacity.append((float(pts[i]), float(pts[i + 1])))
    else:
        for n, line in enumerate(text.splitlines(), 1):
            line = line.split("#", 1)[0].split()
            if not line or (line == ["trex-tf"]):
                continue
            if line[0] == "color" and len(line) == 5:
                color.append(tuple(float(v) for v in line[1:]))
            elif line[0] == "opacity" and len(line) == 3:
                opacity.append((float(line[1]), float(line[2])))
            else:
                die("%s:%d: cannot parse '%s'" % (path, n, " ".join(line)))
    if not color or not opacity:
        die("%s: needs at least one colour and one opacity point" % path)
    return color, opacity


def to_codes(points, lo, hi, qmax):
    """Physical x -> code x' = (x - lo) / (hi - lo) * qmax (the linear map of
    io/quant.c: value = lo + code / qmax * (hi - lo)).  Two points at the same
    x make a step in trex; VTK's AddPoint replaces a point at the same x, so
    the second one is moved by 1e-6 code (invisible: VTK samples the
    functions at integer codes)."""
    out, last = [], None
    for p in points:
        x = (p[0] - lo) / (hi - lo) * qmax
        if last is not None and x <= last:
            x = last + 1e-6
        out.append((x,) + tuple(p[1:]))
        last = x
    return out


# ---- PNG via VTK --------------------------------------------------------------
def read_png(path):
    """RGB float array in [0, 1], shape (H, W, 3), row 0 at the top."""
    import numpy as np
    from vtkmodules.vtkIOImage import vtkPNGReader
    from vtkmodules.util.numpy_support import vtk_to_numpy
    if not os.path.exists(path):
        die("no such file: " + path)
    r = vtkPNGReader()
    r.SetFileName(path)
    r.Update()
    img = r.GetOutput()
    w, h, _ = img.GetDimensions()
    a = vtk_to_numpy(img.GetPointData().GetScalars())
    nc = a.shape[1] if a.ndim == 2 else 1
    a = a.reshape(h, w, nc)[::-1]  # VTK images start at the bottom row
    scale = 65535.0 if a.dtype == np.uint16 else 255.0
    if nc == 1:
        a = np.repeat(a, 3, axis=2)
    return a[:, :, :3].astype(np.float64) / scale


def gl_renderer(win):
    try:
        for line in win.ReportCapabilities().splitlines():
            if "renderer string" in line:
                return line.split(":", 1)[1].strip()
    except Exception:  # noqa: BLE001  (only for the report)
        pass
    return "?"


def nominal_samples(a):
    """Samples a caster without early termination or empty-space skipping
    takes: the sum over pixels of (path length inside the volume's box of
    voxel centres) / step, with trex's pinhole (docs/RENDER.md: rays
    through pixel centres, vertical field of view, up orthogonalised).  The
    same number for both renderers, so M samples/s on this basis compares
    work done per second for the same image, whatever each one skips."""
    import numpy as np
    eye, at, up = (np.array(v, dtype=np.float64) for v in (a.eye, a.at, a.up))
    fwd = at - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    upv = np.cross(right, fwd)
    w, h = a.size
    half_h = math.tan(math.radians(a.fov) / 2)
    half_w = half_h * w / h
    u = ((np.arange(w) + 0.5) / w * 2 - 1) * half_w
    v = (1 - (np.arange(h) + 0.5) / h * 2) * half_h
    d = fwd[None, None, :] + u[None, :, None] * right + v[:, None, None] * upv
    d /= np.linalg.norm(d, axis=2, keepdims=True)
    lo = np.array(a.origin, dtype=np.float64)
    hi = lo + (np.array(a.dims, dtype=np.float64) - 1) * np.array(a.spacing, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - eye) / d
        t1 = (hi - eye) / d
    tn = np.nanmax(np.minimum(t0, t1), axis=2)
    tf = np.nanmin(np.maximum(t0, t1), axis=2)
    length = np.clip(tf - np.maximum(tn, 0), 0, None)
    return float(np.sum(np.floor(length / a.step)))


# ---- render ----------------------------------------------------------------
def scene(a, connect):
    """The volume, its transfer function, mapper, renderer, window and
    camera of a render or loop run; connect(mapper) gives it its input."""
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (the OpenGL factory)
    import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401
    from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction
    from vtkmodules.vtkRenderingCore import (vtkColorTransferFunction, vtkRenderer,
                                             vtkRenderWindow, vtkVolume, vtkVolumeProperty)
    from vtkmodules.vtkRenderingVolume import vtkFixedPointVolumeRayCastMapper
    from vtkmodules.vtkRenderingVolumeOpenGL2 import vtkOpenGLGPUVolumeRayCastMapper
    from vtkmodules.vtkCommonCore import vtkMultiThreader
    qmax = a.qmax if a.qmax else (255 if a.type == "u8" else 65535)
    # VTK's threads: the mapper's own vtkMultiThreader plus the global caps.
    vtkMultiThreader.SetGlobalMaximumNumberOfThreads(a.threads)
    vtkMultiThreader.SetGlobalDefaultNumberOfThreads(a.threads)
    color, opacity = read_tf(a.tf)
    ctf = vtkColorTransferFunction()
    ctf.SetColorSpaceToRGB()
    ctf.ClampingOn()
    for x, r, g, b in to_codes(color, a.map[0], a.map[1], qmax):
        ctf.AddRGBPoint(x, r, g, b)
    otf = vtkPiecewiseFunction()
    otf.ClampingOn()
    for x, o in to_codes(opacity, a.map[0], a.map[1], qmax):
        otf.AddPoint(x, o)

    prop = vtkVolumeProperty()
    prop.SetColor(ctf)
    prop.SetScalarOpacity(otf)
    prop.SetScalarOpacityUnitDistance(a.opacity_unit)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOff()
    prop.IndependentComponentsOn()

    if a.mapper == "gpu":
        mapper = vtkOpenGLGPUVolumeRayCastMapper()
        mapper.SetUseJittering(0)
    else:
        mapper = vtkFixedPointVolumeRayCastMapper()
        mapper.SetInteractiveSampleDistance(a.step)
        mapper.SetMinimumImageSampleDistance(1.0)
        mapper.SetMaximumImageSampleDistance(1.0)
        mapper.SetNumberOfThreads(a.threads)
        # No geometry to intermix; on, it reads the z buffer back every frame.
        mapper.SetIntermixIntersectingGeometry(0 if a.no_intermix else 1)
    connect(mapper)
    mapper.SetBlendModeToComposite()
    mapper.AutoAdjustSampleDistancesOff()
    mapper.LockSampleDistanceToInputSpacingOff()
    mapper.SetSampleDistance(a.step)
    mapper.SetImageSampleDistance(1.0)

    vol = vtkVolume()
    vol.SetMapper(mapper)
    vol.SetProperty(prop)

    ren = vtkRenderer()
    ren.SetBackground(0, 0, 0)
    ren.AddVolume(vol)
    win = vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetMultiSamples(0)
    win.SetSize(a.size[0], a.size[1])
    win.AddRenderer(ren)

    cam = ren.GetActiveCamera()
    cam.SetPosition(*a.eye)
    cam.SetFocalPoint(*a.at)
    cam.SetViewUp(*a.up)
    cam.SetViewAngle(a.fov)  # vertical (UseHorizontalViewAngle is off)
    cam.OrthogonalizeViewUp()
    ren.ResetCameraClippingRange()
    return win, ren, vol, mapper, cam


def cmd_render(a):
    need_modules()
    import numpy as np
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkMultiThreader, vtkVersion
    from vtkmodules.vtkCommonDataModel import vtkImageData
    from vtkmodules.vtkIOImage import vtkPNGWriter
    from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter

    nx, ny, nz = a.dims
    dtype = {"u8": np.uint8, "u16": np.dtype("<u2")}[a.type]
    n = nx * ny * nz
    raw = np.fromfile(a.raw, dtype=dtype)
    if raw.size != n:
        die("%s: %d voxels, expected %d (%dx%dx%d)" % (a.raw, raw.size, n, nx, ny, nz))
    if a.type == "u16":
        raw = raw.astype(np.uint16)

    img = vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(*a.spacing)
    img.SetOrigin(*a.origin)
    arr = numpy_to_vtk(raw, deep=1)  # x fastest, as trex export writes it
    arr.SetName("codes")
    img.GetPointData().SetScalars(arr)
    rng = arr.GetRange()

    win, ren, vol, mapper, cam = scene(a, lambda m: m.SetInputData(img))

    def frame():
        vol.Modified()
        mapper.Modified()
        c0 = time.process_time()
        t0 = time.perf_counter()
        win.Render()
        win.WaitForCompletion()  # glFinish: the GPU mapper's frame is drawn
        t1 = time.perf_counter()
        c1 = time.process_time()
        return (t1 - t0) * 1e3, mapper.GetTimeToDraw() * 1e3, (c1 - c0) * 1e3

    for _ in range(a.warmup):
        frame()
    got = win.GetSize()
    if tuple(got) != tuple(a.size):
        die("render window is %dx%d, asked for %dx%d" % (got[0], got[1], a.size[0], a.size[1]))
    wall, draw, cpu = [], [], []
    for _ in range(a.repeat):
        w, d, c = frame()
        wall.append(w)
        draw.append(d)
        cpu.append(c)

    if a.output:
        grab = vtkWindowToImageFilter()
        grab.SetInput(win)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.Update()
        wr = vtkPNGWriter()
        wr.SetFileName(a.output)
        wr.SetInputConnection(grab.GetOutputPort())
        wr.Write()

    info = {
        "vtk": vtkVersion.GetVTKVersion(),
        "gl_renderer": gl_renderer(win),
        "mapper": mapper.GetClassName(),
        "threads": mapper.GetNumberOfThreads() if a.mapper == "fixed" else
        int(os.environ.get("LP_NUM_THREADS", "0") or 0),
        "global_max_threads": vtkMultiThreader.GetGlobalMaximumNumberOfThreads(),
        "scalar_range": list(rng),
        "sample_distance": mapper.GetSampleDistance(),
        "image_sample_distance": mapper.GetImageSampleDistance(),
        "clipping_range": list(cam.GetClippingRange()),
        "view_up": list(cam.GetViewUp()),
        "repeat": a.repeat,
        "wall_ms": wall,
        "draw_ms": draw,
        "wall_median_ms": statistics.median(wall),
        "draw_median_ms": statistics.median(draw),
        "nominal_samples": nominal_samples(a),
        "cpu_ms": cpu,
        "cpu_over_wall": sum(cpu) / sum(wall),
    }
    print("vtk repeat %d: median %.2f ms, min %.2f, max %.2f per frame (Render() wall clock); "
          "mapper TimeToDraw median %.2f ms; %d threads, CPU/wall %.2f"
          % (a.repeat, info["wall_median_ms"], min(wall), max(wall), info["draw_median_ms"],
             info["threads"], info["cpu_over_wall"]))
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump(info, f)


def cmd_loop(a):
    """A plain VTK playback loop: for each raw step file, vtkImageReader2
    reads it, the mapper renders one frame, vtkPNGWriter writes it."""
    need_modules()
    from vtkmodules.vtkIOImage import vtkImageReader2, vtkPNGWriter
    from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter

    nx, ny, nz = a.dims
    rd = vtkImageReader2()
    rd.SetFileDimensionality(3)
    rd.SetDataExtent(0, nx - 1, 0, ny - 1, 0, nz - 1)
    rd.SetDataSpacing(*a.spacing)
    rd.SetDataOrigin(*a.origin)
    rd.SetDataByteOrderToLittleEndian()
    rd.FileLowerLeftOn()  # the rows as written, y up (not flipped as for images)
    rd.SetFileName(a.raws[0])
    if a.type == "u8":
        rd.SetDataScalarTypeToUnsignedChar()
    else:
        rd.SetDataScalarTypeToUnsignedShort()
    win, ren, vol, mapper, cam = scene(a, lambda m: m.SetInputConnection(rd.GetOutputPort()))
    grab = vtkWindowToImageFilter()
    grab.SetInput(win)
    grab.SetInputBufferTypeToRGB()
    grab.ReadFrontBufferOff()
    wr = vtkPNGWriter()
    wr.SetInputConnection(grab.GetOutputPort())
    os.makedirs(a.outdir, exist_ok=True)
    for i, raw in enumerate(a.raws):
        rd.SetFileName(raw)
        rd.Modified()
        win.Render()
        grab.Modified()
        wr.SetFileName(os.path.join(a.outdir, "frame_%06d.png" % i))
        wr.Write()
    print("vtk loop: %d steps" % len(a.raws))


# ---- compare -----------------------------------------------------------------
def silhouette(img, thr):
    return img.max(axis=2) > thr


def alignment(ref, img, thr, maxshift):
    """Best (rmse, flip, dx, dy) over flips and integer shifts of img; the
    overlap is compared on the common window only."""
    import numpy as np
    h, w, _ = ref.shape
    best = None
    m = maxshift
    core = (slice(m, h - m), slice(m, w - m))
    for flip in ("none", "x", "y", "xy"):
        im = img
        if "x" in flip:
            im = im[:, ::-1]
        if "y" in flip:
            im = im[::-1]
        for dy in range(-m, m + 1):
            for dx in range(-m, m + 1):
                sh = np.roll(np.roll(im, dy, axis=0), dx, axis=1)
                e = math.sqrt(float(np.mean((sh[core] - ref[core]) ** 2)))
                if best is None or e < best[0]:
                    best = (e, flip, dx, dy)
    return best


def cmd_compare(a):
    need_modules()
    import numpy as np
    ref = read_png(a.ref)
    rows = []
    ok = True
    for name, path in (p.split("=", 1) if "=" in p else (p, p) for p in a.images):
        img = read_png(path)
        if img.shape != ref.shape:
            die("%s is %dx%d, the reference %dx%d" % (path, img.shape[1], img.shape[0],
                                                        ref.shape[1], ref.shape[0]))
        d = img - ref
        rmse = math.sqrt(float(np.mean(d * d)))
        mad = float(np.mean(np.abs(d)))
        mx = float(np.max(np.abs(d)))
        p99 = float(np.percentile(np.abs(d).max(axis=2), 99))
        sr, si = silhouette(ref, a.threshold), silhouette(img, a.threshold)
        iou = float((sr & si).sum()) / max(1, int((sr | si).sum()))
        best = alignment(ref, img, a.threshold, a.max_shift)
        aligned = best[1] == "none" and best[2] == 0 and best[3] == 0
        ok = ok and aligned
        rows.append({"name": name, "rmse": rmse, "mad": mad, "max": mx, "p99": p99, "iou": iou,
                     "best_rmse": best[0], "best_flip": best[1], "best_dx": best[2],
                     "best_dy": best[3], "aligned": aligned})
        print("%-5s vs reference: RMSE %.5f, mean abs %.5f (%.2f/255), max abs %.4f, 99th pct "
              "%.4f (RGB in [0,1]); silhouette IoU %.4f; best of flips x shifts +-%d px: flip %s, "
              "dx %+d, dy %+d (RMSE %.5f) -> %s"
              % (name, rmse, mad, mad * 255, mx, p99, iou, a.max_shift, best[1], best[2], best[3],
                 best[0],
                 "aligned" if aligned else "NOT ALIGNED"))
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump(rows, f)
    return 0 if ok or not a.strict else 2


# ---- NIfTI-1 to raw ------------------------------------------------------------
def cmd_nifti2raw(a):
    """The header fields trex needs (NIfTI-1: sizeof_hdr 348, dim at 40,
    datatype at 70, pixdim at 76, vox_offset at 108); no orientation (both
    renderers are given the same voxels, x fastest as stored)."""
    import gzip
    import struct
    opener = gzip.open if a.nifti.endswith(".gz") else open
    with opener(a.nifti, "rb") as f:
        data = f.read()
    if len(data) < 352:
        die("%s: %d bytes, too short for a NIfTI-1 header" % (a.nifti, len(data)))
    end = "<" if struct.unpack("<i", data[:4])[0] == 348 else ">"
    if struct.unpack(end + "i", data[:4])[0] != 348:
        die("%s: not a NIfTI-1 file (sizeof_hdr is not 348)" % a.nifti)
    dim = struct.unpack(end + "8h", data[40:56])
    dtype = struct.unpack(end + "h", data[70:72])[0]
    pixdim = struct.unpack(end + "8f", data[76:108])
    off = int(struct.unpack(end + "f", data[108:112])[0])
    types = {2: ("u8", 1), 4: ("i16", 2), 512: ("u16", 2)}
    if dtype not in types:
        die("%s: datatype %d (only u8, i16, u16)" % (a.nifti, dtype))
    if dim[0] < 3 or any(d < 1 for d in dim[1:4]) or (dim[0] > 3 and dim[4] > 1):
        die("%s: dims %s (one 3-D volume only)" % (a.nifti, dim))
    t, nb = types[dtype]
    n = dim[1] * dim[2] * dim[3] * nb
    if len(data) < off + n:
        die("%s: truncated (%d bytes of voxels, %d needed)" % (a.nifti, len(data) - off, n))
    vox = data[off:off + n]
    if nb == 2 and end == ">":
        import numpy as np
        vox = np.frombuffer(vox, dtype=">u2").astype("<u2").tobytes()
    with open(a.raw, "wb") as f:
        f.write(vox)
    print("dims %d,%d,%d spacing %g,%g,%g type %s"
          % (dim[1], dim[2], dim[3], abs(pixdim[1]), abs(pixdim[2]), abs(pixdim[3]), t))
    return 0


def view_args(r):
    """The volume, view and sampling arguments render and loop share."""
    r.add_argument("--type", choices=("u8", "u16"), default="u8")
    r.add_argument("--dims", type=lambda s: triple(s, int), required=True, help="NX,NY,NZ")
    r.add_argument("--spacing", type=triple, default=[1.0, 1.0, 1.0])
    r.add_argument("--origin", type=triple, default=[0.0, 0.0, 0.0])
    r.add_argument("--map", type=lambda s: [float(v) for v in s.split(",")], required=True,
                   help="LO,HI: physical value of code 0 and of code QMAX (linear)")
    r.add_argument("--qmax", type=int, default=0, help="largest code (default 255 / 65535)")
    r.add_argument("--tf", required=True, help="transfer function, trex text or ParaView JSON")
    r.add_argument("--eye", type=triple, required=True)
    r.add_argument("--at", type=triple, required=True)
    r.add_argument("--up", type=triple, default=[0.0, 1.0, 0.0])
    r.add_argument("--fov", type=float, default=30.0, help="vertical view angle, degrees")
    r.add_argument("--size", type=size2, default=(512, 512))
    r.add_argument("--step", type=float, required=True, help="SampleDistance, world units")
    r.add_argument("--opacity-unit", type=float, default=1.0,
                   help="ScalarOpacityUnitDistance")
    r.add_argument("--threads", type=int, default=2)
    r.add_argument("--mapper", choices=("fixed", "gpu"), default="fixed",
                   help="vtkFixedPointVolumeRayCastMapper (CPU) or "
                        "vtkOpenGLGPUVolumeRayCastMapper (GL; llvmpipe under Xvfb)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)

    r = sub.add_parser("render", help="time vtkFixedPointVolumeRayCastMapper on a raw volume")
    r.add_argument("raw", help="raw volume, x fastest, little-endian")
    lp = sub.add_parser("loop", help="play raw steps: read, render, write a PNG, each in turn")
    lp.add_argument("raws", nargs="+", help="raw volumes, one per step, x fastest")
    lp.add_argument("--outdir", required=True, help="frame_NNNNNN.png here")
    view_args(r)
    view_args(lp)
    r.add_argument("--warmup", type=int, default=2)
    r.add_argument("--repeat", type=int, default=5)
    r.add_argument("--intermix", dest="no_intermix", action="store_false",
                   help="leave IntermixIntersectingGeometry on (VTK's default)")
    lp.set_defaults(no_intermix=True)
    r.add_argument("-o", "--output", help="PNG of the last frame")
    r.add_argument("--json", help="write timings and settings as JSON here")


    c = sub.add_parser("compare", help="error of PNGs against a reference PNG")
    c.add_argument("ref")
    c.add_argument("images", nargs="+", help="NAME=FILE.png or FILE.png")
    c.add_argument("--threshold", type=float, default=8 / 255,
                   help="silhouette: max(R,G,B) above this (default 8/255)")
    c.add_argument("--max-shift", type=int, default=3)
    c.add_argument("--strict", action="store_true", help="exit 2 if an image is not aligned")
    c.add_argument("--json")

    n = sub.add_parser("nifti2raw", help="the voxels of a NIfTI-1 file as raw")
    n.add_argument("nifti")
    n.add_argument("raw")

    a = ap.parse_args()
    if a.cmd == "nifti2raw":
        return cmd_nifti2raw(a)
    if a.cmd == "loop":
        if a.threads < 1 or a.step <= 0 or a.opacity_unit <= 0 or not a.map[1] > a.map[0]:
            die("--threads, --step, --opacity-unit must be positive, --map LO,HI with HI > LO")
        cmd_loop(a)
        return 0
    if a.cmd == "render":
        if a.repeat < 1 or a.warmup < 0 or a.threads < 1 or a.step <= 0 or a.opacity_unit <= 0:
            die("--repeat, --threads, --step, --opacity-unit must be positive")
        if not a.map[1] > a.map[0]:
            die("--map LO,HI needs HI > LO")
        cmd_render(a)
        return 0
    return cmd_compare(a)


if __name__ == "__main__":
    sys.exit(main())
