"""bench/scaling_model.py W - the scaling model of docs/SCALING.md, fitted to
the measurements bench/bench_scaling.sh left in W, checked against what
P = 1, 2, 4 ranks measured there, and its predictions for 64 and 1024 ranks.

Per frame, with P ranks each of t render threads, an image of N pixels and
a series of n^3 voxels per step:
  read     T_read = B(n) / (P b)          B(n): bytes read per step position
                                          (measured at 256^3, times (n/256)^3),
                                          b: one rank's read bandwidth
  render   T_render = lam k n N c / (P t) k n N: samples per frame (k fitted),
                                          c: thread-seconds per sample,
                                          lam: the ranks' imbalance (max/mean
                                          samples, measured at P = 4)
  composite T_comp = lam e (n/256) N / (P t)  e: the composite stage's
                                          thread-seconds per pixel at 256^3
                                          (as many tiles a pixel as bricks
                                          along a ray)
  network  T_net = (R(P) + 1) (a + L) + s(P) N (g + 16 / beta) + 16 N / beta
                                          R: radix-k rounds, +1 the gather;
                                          s(P) N: the pixels the busiest rank
                                          sends (fitted to playback's bytes
                                          at P = 2, 4), N: those rank 0
                                          gathers; a, g: fitted to
                                          composite_mpi here (a round's
                                          fixed cost, a sent pixel's cost
                                          with shared memory as the
                                          transport: packing, copies, OVER);
                                          L, beta: the network's latency and
                                          bandwidth (parameters; 16 bytes a
                                          float RGBA pixel)
Stages overlap (the pipeline), so on a cluster a frame takes the largest;
on this machine the ranks share 2 cores, so the render stage's time is
scaled by the oversubscription (threads / cores).
"""
import json
import math
import os
import re
import sys

W = sys.argv[1]


def load(name):
    with open(os.path.join(W, name)) as f:
        return json.load(f)


CORES = os.cpu_count() or 1
N0, VOX0 = 512 * 512, 256

io = load("io.json")
b_read = io["configurations"][0]["mbps_median"] * 1e6  # bytes/s, one rank

ren = load("render.json")
F = ren["frames"]
st = ren["stages"]
c_sample = st["render"]["busy_ms"] / 1e3 / ren["samples"]  # thread-seconds
samples_frame = ren["samples"] / F
k_s = samples_frame / (N0 * VOX0)
bytes_pos = ren["bytes_read"] / F  # every frame a new step position here
c_band = st["composite"]["busy_ms"] / 1e3 / F / N0  # thread-seconds a pixel

# compositing: T = a (R + 1) + g X (X: the pixels a rank sends), least squares in
# relative error over the points; a rank of P > cores gets cores / P of a
# core, so its times are scaled by that first
pts = []
for p in (2, 4):
    with open(os.path.join(W, "comp%d.txt" % p)) as f:
        for line in f:
            m = re.match(r"P (\d+)\s+(\d+)x(\d+)\s+trex\s+median\s+([\d.]+) ms.*?([\d.]+) MB sent", line)
            if m:
                P, w, h, ms, mb = int(m[1]), int(m[2]), int(m[3]), float(m[4]), float(m[5])
                # (per rank: the pixels it sent, gather included)
                pts.append((P, w * h, ms / 1e3 / max(1.0, P / CORES), mb * 1e6 / 16 / P))


def rounds(P):
    r, q, f = 0, P, 2
    while q > 1:
        if q % f == 0:
            q //= f
            r += 1
        else:
            f += 1
    return r


def lstsq(rows, y):
    """Weighted (1 / y) least squares, by the normal equations."""
    n = len(rows[0])
    A = [[sum(r[i] * r[j] / (t * t) for r, t in zip(rows, y)) for j in range(n)] for i in range(n)]
    b = [sum(r[i] / t for r, t in zip(rows, y)) for i in range(n)]
    for i in range(n):  # Gauss-Jordan
        piv = max(range(i, n), key=lambda k: abs(A[k][i]))
        A[i], A[piv], b[i], b[piv] = A[piv], A[i], b[piv], b[i]
        for k in range(n):
            if k != i:
                f = A[k][i] / A[i][i]
                A[k] = [x - f * z for x, z in zip(A[k], A[i])]
                b[k] -= f * b[i]
    return [b[i] / A[i][i] for i in range(n)]


rows = [(rounds(P) + 1, X) for P, N, T, X in pts]
y = [T for P, N, T, X in pts]
a_round, g_pixel = lstsq(rows, y)
fit_err = max(abs(a_round * u + g_pixel * v - c) / c for (u, v), c in zip(rows, y))

plays = {p: load("play%d.json" % p) for p in (1, 2, 4)}
# the share of the frame the busiest rank sends per frame in playback (its
# region's active pixels, gather included): a power law through P = 2, 4
sig = {}
for P in (2, 4):
    r = plays[P]["ranks"]["bytes_sent_per_frame"]["max"]
    sig[P] = r / 16 / N0
s_exp = math.log(sig[4] / sig[2]) / math.log(2)
s_coef = sig[2] / 2 ** s_exp


def share(P):
    return min(1.0, s_coef * P ** s_exp) if P > 1 else 0.0

per4 = plays[4]["ranks"]["per_rank"]
s4 = [r["samples"] for r in per4]
lam = max(s4) / (sum(s4) / len(s4))


def t_net(P, N, L=0.0, beta=math.inf):
    if P == 1:
        return 0.0
    # its share of the frame out (pieces and its part of the gather), and
    # rank 0's gather of the whole frame in
    return ((rounds(P) + 1) * (a_round + L) + N * share(P) * (g_pixel + 16 / beta) +
            N * 16 / beta)


print("## Fitted on this machine")
print()
print("| parameter | value | from |")
print("|---|---|---|")
print("| b, one rank's read bandwidth | %.0f MB/s | trex iobench, 256^3 x 4, 32^3 bricks |" % (b_read / 1e6))
print("| c, render cost per sample | %.2f ns per thread | trex play 512^2, 2 threads: render busy / samples |" % (c_sample * 1e9))
print("| k, samples per pixel per voxel of extent | %.3f | %.1f M samples per 512^2 frame of 256^3 |" % (k_s, samples_frame / 1e6))
print("| B(256), bytes read per step position | %.1f MB | the same run |" % (bytes_pos / 1e6))
print("| the composite stage per pixel | %.2f ns per thread | the same run's composite stage (its bricks' tiles over each other) |" % (c_band * 1e9))
print("| a, compositing cost per round | %.1f us | composite_mpi, P = 2, 4, 512^2..2048^2 (fit within %.0f%%) |" % (a_round * 1e6, 100 * fit_err))
print("| g, compositing cost per pixel a rank sends | %.2f ns | the same fit (shared memory as the transport) |" % (g_pixel * 1e9))
print("| s(P), the share of the frame the busiest rank sends | %.2f P^%.2f (%.2f at P = 2, %.2f at 4) | trex play's bytes sent per frame, P = 2, 4 |" % (s_coef, s_exp, sig[2], sig[4]))
print("| lam, imbalance at P = 4 | %.2f | max / mean of the ranks' samples |" % lam)
print()

print("## The check: model against measured, P = 1, 2, 4 here")
print()
print("| P | threads per rank | render ms per frame, ranks' max: model / measured | network ms per frame, median: model / measured | frames/s: model / measured |")
print("|---|---|---|---|---|")
for P in (1, 2, 4):
    r = plays[P]
    t = 2 if P == 1 else 1
    over = max(1.0, P * t / CORES)
    if P == 1:
        smax = r["samples"] / r["frames"]
        ren_meas = r["stages"]["render"]["ms_per_frame_median"]
        net_meas = 0.0
    else:
        smax = max(x["samples"] for x in r["ranks"]["per_rank"]) / r["frames"]
        ren_meas = r["ranks"]["stages"]["render"]["ms_per_frame"]["max"]
        net_meas = r["ranks"]["stages"]["network"]["ms_per_frame"]["median"]
    ren_model = smax * c_sample / t * over * 1e3
    net_model = t_net(P, N0) * 1e3
    read_model = bytes_pos / P / b_read * 1e3
    frame_model = max(ren_model, net_model, read_model)
    fps_meas = r["frames"] / r["wall_s"]
    print("| %d | %d | %.1f / %.1f | %.2f / %.2f | %.2f / %.2f |" % (
        P, t, ren_model, ren_meas, net_model, net_meas, 1e3 / frame_model, fps_meas))
print()

# a cluster: the parameters
T_CORES, L_NET, BETA = 32, 2e-6, 12.5e9
print("## Predictions for a cluster")
print()
print("Each rank a node of t = %d cores reading its own disks at b (as measured here), "
      "the network L = %.0f us, beta = %.1f GB/s (100 Gb/s InfiniBand); 8-bit series; "
      "frames not written (the sink's PNG encoding is rank 0's and left out)." % (T_CORES, L_NET * 1e6, BETA / 1e9))
print()


def stages(P, n, N):
    read = bytes_pos * (n / VOX0) ** 3 / (P * b_read)
    imb = lam if P > 1 else 1.0
    render = imb * k_s * n * N * c_sample / (P * T_CORES)
    # the bricks' tiles a rank composites: as many per pixel as bricks
    # along a ray (n / 32 of them), shared among the ranks
    comp = imb * c_band * (n / VOX0) * N / (P * T_CORES)
    net = t_net(P, N, L_NET, BETA)
    return {"read": read, "render": render, "composite": comp, "network": net}


def strong(n, N):
    print("### Strong scaling: %d^3 at %dx%d" % (n, int(math.sqrt(N)), int(math.sqrt(N))))
    print()
    ring = 3 * n ** 3 * 1.2  # K + 1 = 3 steps, ghosts
    print("| P | read ms | render ms | composite ms | network ms | frames/s | bottleneck | ring per rank |")
    print("|---|---|---|---|---|---|---|---|")
    last = None
    changes = []
    for e in range(0, 11):
        P = 2 ** e
        s = stages(P, n, N)
        bn = max(s, key=s.get)
        if bn != last and last is not None:
            changes.append((P, bn))
        last = bn
        if P in (1, 2, 4, 8, 16, 64, 256, 1024) or (changes and changes[-1][0] == P):
            print("| %d | %.2f | %.2f | %.2f | %.3f | %.1f | %s | %.2f GB |" % (
                P, s["read"] * 1e3, s["render"] * 1e3, s["composite"] * 1e3,
                s["network"] * 1e3, 1 / max(s.values()), bn, ring / P / 1e9))
    print()
    first = stages(1, n, N)
    print("Bottleneck at P = 1: %s; %s." % (
        max(first, key=first.get),
        "; ".join("from P = %d: %s" % c for c in changes) if changes else "the same up to 1024 ranks"))
    print()


def weak(N):
    print("### Weak scaling: 256^3 per rank (n = 256 P^(1/3)) at %dx%d" % (int(math.sqrt(N)), int(math.sqrt(N))))
    print()
    print("| P | n | read ms | render ms | composite ms | network ms | frames/s | bottleneck |")
    print("|---|---|---|---|---|---|---|---|")
    for P in (1, 8, 64, 512, 1024):
        n = 256 * P ** (1 / 3)
        s = stages(P, n, N)
        print("| %d | %.0f | %.2f | %.2f | %.2f | %.3f | %.1f | %s |" % (
            P, n, s["read"] * 1e3, s["render"] * 1e3, s["composite"] * 1e3,
            s["network"] * 1e3, 1 / max(s.values()), max(s, key=s.get)))
    print()


for n in (1024, 4096):
    for side in (1024, 4096):
        strong(n, side * side)
for side in (1024, 4096):
    weak(side * side)
