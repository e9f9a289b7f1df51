#!/usr/bin/env python3
"""Single scattering next to an area light: Mitsuba 3 volpath, microscatter volpath and
a quadrature of the integral, on near_light_box.xml (64 x 64, max_depth 2).

Run with the benchmark's environment (run.sh makes it):
    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so \
        benches/mitsuba/.venv/bin/python benches/mitsuba/near_light.py [--spp 1024]

For pixel (px, py) the camera ray o + t d crosses the fog between t0 and t1, and with
depth 2 (no emitter in these pixels) the pixel is the single-scattering integral
    L = int_t0^t1 e^{-sigma (t - t0)} sigma / (4 pi) int_light Le e^{-sigma s(x, y)} cos_y / |y - x|^2 dA dt
(s: the part of x -> y inside the fog), evaluated by midpoint rules (400 steps in t,
60 x 60 on the light). Printed: the quadrature, and each renderer's three pixels around
column 32 of that row.
"""
import argparse
import json
import math
import os
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
SCENE = os.path.join(HERE, "near_light_box.xml")
SIGMA, LE, W, FOV = 0.5, 10.0, 64, 40.0


def direction(px, py):
    t = math.tan(math.radians(FOV / 2))
    nx, ny = (px + 0.5) / W * 2 - 1, 1 - (py + 0.5) / W * 2
    d = (nx * t, ny * t, 1.0)
    n = math.sqrt(sum(c * c for c in d))
    return tuple(c / n for c in d)


def light_integral(x, n=60):
    s = 0.0
    for i in range(n):
        for j in range(n):
            y = (-0.5 + (i + 0.5) / n, 1.01, -0.5 + (j + 0.5) / n)
            v = [y[k] - x[k] for k in range(3)]
            d = math.sqrt(sum(c * c for c in v))
            inside = (1.0 - x[1]) / v[1]  # fraction of the segment below the fog's top
            s += LE * math.exp(-SIGMA * d * inside) * (v[1] / d) / (d * d) / (n * n)
    return s


def quadrature(px, py, m=400):
    o, d = (0.0, 0.0, -6.0), direction(px, py)
    t0 = (-1 - o[2]) / d[2]
    t1 = min((1 - o[2]) / d[2], (1 - o[1]) / d[1] if d[1] > 0 else 1e9)
    total = 0.0
    for k in range(m):
        t = t0 + (k + 0.5) / m * (t1 - t0)
        x = tuple(o[i] + t * d[i] for i in range(3))
        total += math.exp(-SIGMA * (t - t0)) * SIGMA / (4 * math.pi) * light_integral(x) * (t1 - t0) / m
    return total


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--spp", type=int, default=1024)
    args = ap.parse_args()
    import numpy as np
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    ours_exr = os.path.join(HERE, "out", "near_light_ours.exr")
    os.makedirs(os.path.dirname(ours_exr), exist_ok=True)
    mitsuba = np.array(mi.render(mi.load_file(SCENE), spp=args.spp, seed=3))[..., 0]
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "microscatter-render"], cwd=REPO, check=True)
    exe = os.path.join(REPO, "target", "release", "microscatter")
    subprocess.run([exe, "render", SCENE, "--spp", str(args.spp), "--out", ours_exr, "--force", "--quiet"],
                   check=True)
    ours = np.array(mi.Bitmap(ours_exr))[..., 0]
    rows = {}
    for py in (19, 20, 22, 26):
        q = quadrature(32, py)
        rows[py] = {"quadrature": q, "ours": ours[py, 31:34].tolist(), "mitsuba": mitsuba[py, 31:34].tolist()}
        print(f"row {py}: quadrature {q:.4f}; ours {np.round(ours[py, 31:34], 4)}; "
              f"Mitsuba {np.round(mitsuba[py, 31:34], 4)}")
    print(f"image means: ours {ours.mean():.5f}, Mitsuba {mitsuba.mean():.5f}")
    with open(os.path.join(HERE, "out", "near_light.json"), "w") as f:
        json.dump({"spp": args.spp, "rows": rows, "mean_ours": float(ours.mean()),
                   "mean_mitsuba": float(mitsuba.mean()), "mitsuba_version": mi.__version__}, f, indent=1)


if __name__ == "__main__":
    main()
