#!/usr/bin/env python3
"""Mitsuba 3 and microscatter taking turns on one scene: image means with standard
errors, paths per CPU second, and the time each needs for equal noise.

Run with the benchmark's environment (run.sh makes it):
    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so \\
        benches/mitsuba/.venv/bin/python benches/mitsuba/alternate.py \\
        --scene renderer/scenes/translucent_hg.xml --width 192 --height 120 \\
        --rounds 4 --ours-spp 16 --mitsuba-spp 256

Steps
1. Mitsuba runs in this process (one variant, default llvm_ad_rgb); a 1-spp render
   first compiles its kernels and is not counted. microscatter runs as a child
   (`microscatter render`, built by `cargo build --release` unless --ours-exe names a
   binary).
2. `--rounds` K rounds; in round r each renderer renders one batch with seed r, in
   the order ours, Mitsuba in even rounds and Mitsuba, ours in odd ones, so that a
   change in the machine's load falls on both alike. CPU seconds: this process's
   around `mi.render` and the read-back of the image; the child's from getrusage
   (including its scene loading).
3. Per renderer, over its K batch images b_1..b_K (all pixels):
       mean_c   = mean over batches of the image mean of channel c
       se_c     = std(batch means of c, ddof 1) / sqrt(K)
       relvar   = mean over pixels and channels of var(b_k, ddof 1) / mean(b)^2
                  (the relative variance of one batch image: its noise)
       relvar x CPU s per batch: the time to reach a given noise is this product over
                  the squared noise (independent of spp, Monte Carlo), so the ratio
                  of the products is the ratio of the times to equal noise.
   The noise alone: a renderer whose rare paths carry most of the mean (fireflies)
   has a sample variance far below its true variance, and then its mean is low
   against its standard error too. Compare the means first.
4. With `--regions-from SCENE.json` (a scene in our format with the same camera): the
   means and standard errors again over the pixels whose centre ray hits each sphere
   of that scene (nearest sphere, other shapes ignored), and over the rest.
5. OUT/alternate.json: every batch (seed, CPU and wall seconds, channel means), the
   statistics, the machine's load average at the start and end.
"""

import argparse
import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
from side_by_side import build_ours, camera_rays, load_scene, read_exr, timed_run  # noqa: E402


def log(msg):
    print(msg, flush=True)


def sphere_masks(scene_json, width, height):
    """name -> boolean mask (height x width) of the pixels whose centre ray hits that
    sphere first; the camera as ours and Mitsuba's lookat (image right = dir x up)."""
    import numpy as np

    with open(scene_json) as f:
        scene = json.load(f)
    eye, d = camera_rays(scene["camera"], width, height)
    best = np.full((height, width), np.inf)
    owner = np.full((height, width), -1)
    names = []
    for i, s in enumerate(x for x in scene["shapes"] if x["type"] == "sphere"):
        names.append(s.get("interior") or s.get("material") or f"sphere{i}")
        oc = eye - np.array(s["center"], dtype=float)
        b = d @ oc
        disc = b * b - (oc @ oc - s["radius"] ** 2)
        hit = disc > 0
        dist = np.where(hit, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
        closer = hit & (dist > 0) & (dist < best)
        best[closer], owner[closer] = dist[closer], i
    masks = {name: owner == i for i, name in enumerate(names)}
    masks["rest"] = owner == -1
    return masks


def stats(images, cpu, masks):
    import numpy as np

    stack = np.stack(images)  # K x H x W x 3
    k = len(images)
    out = {}
    for name, mask in masks.items():
        batch = np.array([img[mask].mean(axis=0) for img in stack])  # K x 3
        out[name] = {
            "pixels": int(mask.sum()),
            "mean": batch.mean(axis=0).tolist(),
            "standard_error": (batch.std(axis=0, ddof=1) / math.sqrt(k)).tolist(),
        }
    relvar = float(stack.var(axis=0, ddof=1).mean() / stack.mean() ** 2)
    cpu_mean = sum(cpu) / len(cpu)
    out["relative_variance_per_batch"] = relvar
    out["cpu_s_per_batch"] = cpu_mean
    out["relvar_x_cpu_s"] = relvar * cpu_mean
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", required=True, help="Mitsuba 3 XML scene (microscatter reads it too)")
    ap.add_argument("--ours-scene", default=None, help="scene for microscatter (default: --scene)")
    ap.add_argument("--width", type=int, required=True, help="film width in both programs")
    ap.add_argument("--height", type=int, required=True, help="film height in both programs")
    ap.add_argument("--rounds", type=int, default=4, help="batches per renderer, taken in turns (>= 2)")
    ap.add_argument("--ours-spp", type=int, default=16, help="spp of each microscatter batch")
    ap.add_argument("--mitsuba-spp", type=int, default=256, help="spp of each Mitsuba batch")
    ap.add_argument("--integrator", default="volpath", choices=("path", "volpath", "volpathmis"))
    ap.add_argument("--max-depth", type=int, default=-1, help="max_depth in both (Mitsuba's meaning)")
    ap.add_argument("--mitsuba-rr-depth", type=int, default=None,
                    help="Mitsuba's rr_depth (default: its own, 5); a large value turns its roulette off")
    ap.add_argument("--variant", default="llvm_ad_rgb", help="Mitsuba variant")
    ap.add_argument("--ours-exe", default=None, help="a microscatter binary built earlier")
    ap.add_argument("--threads", type=int, default=0, help="--threads for microscatter (0: its default)")
    ap.add_argument("--skip-ours", action="store_true", help="only Mitsuba")
    ap.add_argument("--regions-from", default=None, help="our JSON scene whose spheres define regions")
    ap.add_argument("--out", default=os.path.join(HERE, "out", "alternate"), help="output directory")
    args = ap.parse_args()
    if args.rounds < 2:
        ap.error("--rounds must be at least 2 (the standard errors need two batches)")

    import numpy as np
    import mitsuba as mi

    mi.set_variant(args.variant)
    os.makedirs(args.out, exist_ok=True)
    size = (args.width, args.height)
    scene_path = os.path.abspath(args.scene)
    scene = load_scene(mi, scene_path, size)
    integrator = {"type": args.integrator, "max_depth": args.max_depth}
    if args.mitsuba_rr_depth is not None:
        integrator["rr_depth"] = args.mitsuba_rr_depth
    integrator = mi.load_dict(integrator)
    mi.render(scene, integrator=integrator, spp=1, seed=10**6)  # compile the kernels
    exe = None
    if not args.skip_ours:
        exe, reason = build_ours(args.ours_exe)
        if exe is None:
            raise SystemExit(f"microscatter: {reason}")
    ours_scene = os.path.abspath(args.ours_scene or args.scene)

    load_start = list(os.getloadavg())
    batches = {"mitsuba": [], "microscatter": []}

    def run_mitsuba(seed):
        out = os.path.join(args.out, f"mitsuba_seed{seed}.exr")
        wall0, cpu0 = time.perf_counter(), time.process_time()
        img = np.array(mi.render(scene, integrator=integrator, spp=args.mitsuba_spp, seed=seed))
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        mi.util.write_bitmap(out, img[..., :3], write_async=False)
        return out, wall, cpu

    def run_microscatter(seed):
        out = os.path.join(args.out, f"microscatter_seed{seed}.exr")
        cmd = [exe, "render", ours_scene, "--spp", str(args.ours_spp), "--seed", str(seed),
               "--max-depth", str(args.max_depth), "--integrator", args.integrator,
               "--width", str(args.width), "--height", str(args.height), "--out", out, "--quiet"]
        if args.threads:
            cmd += ["--threads", str(args.threads)]
        proc, cpu, wall = timed_run(cmd)
        if proc.returncode != 0:
            raise SystemExit(f"`{' '.join(cmd)}` failed: {proc.stderr.strip()}")
        return out, wall, cpu

    runners = {"mitsuba": run_mitsuba, "microscatter": run_microscatter}
    for seed in range(args.rounds):
        order = ["microscatter", "mitsuba"] if seed % 2 == 0 else ["mitsuba", "microscatter"]
        for name in order:
            if name == "microscatter" and args.skip_ours:
                continue
            out, wall, cpu = runners[name](seed)
            img = read_exr(out)
            spp = args.ours_spp if name == "microscatter" else args.mitsuba_spp
            batches[name].append({
                "seed": seed, "spp": spp, "wall_s": wall, "cpu_s": cpu, "exr": os.path.relpath(out, REPO),
                "channel_means": img.mean(axis=(0, 1)).tolist(),
                "paths_per_cpu_second": args.width * args.height * spp / cpu,
            })
            log(f"round {seed}: {name:12} {spp:5} spp  {wall:7.2f} s wall {cpu:7.2f} s CPU  "
                f"{args.width * args.height * spp / cpu / 1e3:8.2f} k paths/CPU s  means "
                + ", ".join(f"{m:.5f}" for m in img.mean(axis=(0, 1))))

    masks = {"image": np.ones((args.height, args.width), dtype=bool)}
    if args.regions_from:
        masks.update(sphere_masks(args.regions_from, args.width, args.height))
    summary = {
        "generator": "benches/mitsuba/alternate.py",
        "arguments": vars(args),
        "mitsuba_version": mi.__version__,
        "cpu_count": os.cpu_count(),
        "load_average_at_start": load_start,
        "load_average_at_end": list(os.getloadavg()),
        "batches": batches,
        "statistics": {},
    }
    for name, runs in batches.items():
        if not runs:
            continue
        images = [read_exr(os.path.join(REPO, r["exr"])) for r in runs]
        s = stats(images, [r["cpu_s"] for r in runs], masks)
        spp = runs[0]["spp"]
        s["paths_per_cpu_second"] = args.width * args.height * spp * len(runs) / sum(r["cpu_s"] for r in runs)
        summary["statistics"][name] = s
    with open(os.path.join(args.out, "alternate.json"), "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")

    log("")
    for name, s in summary["statistics"].items():
        log(f"{name}: {s['paths_per_cpu_second'] / 1e3:.2f} k paths per CPU s; relative variance per batch "
            f"{s['relative_variance_per_batch']:.4g} x {s['cpu_s_per_batch']:.1f} CPU s = {s['relvar_x_cpu_s']:.4g}")
        for region in masks:
            r = s[region]
            log(f"  {region:12} ({r['pixels']:6} px) R G B = "
                + ", ".join(f"{m:.5f} +- {e:.5f}" for m, e in zip(r["mean"], r["standard_error"])))
    st = summary["statistics"]
    if "microscatter" in st and "mitsuba" in st:
        log(f"time to equal noise, ours / Mitsuba {args.variant}: "
            f"{st['microscatter']['relvar_x_cpu_s'] / st['mitsuba']['relvar_x_cpu_s']:.3g}")
    log(f"summary: {os.path.relpath(os.path.join(args.out, 'alternate.json'), REPO)}")


if __name__ == "__main__":
    main()
