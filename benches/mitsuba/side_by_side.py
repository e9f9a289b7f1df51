#!/usr/bin/env python3
"""Mitsuba 3 and microscatter on the same scene: time, error, efficiency.

Run through run.sh (which makes the environment); see README.md beside this file.

Steps
1. Mitsuba: for every variant (one child process each, so a JIT abort only loses that
   variant), for every max_depth and spp: render twice with the same seed and time each
   render (wall and CPU seconds of the process). The first render of the llvm variant
   includes tracing and compiling its kernels; the second does not. Each second render
   is written as an EXR.
2. The reference: for every max_depth, two independent renders of half the reference
   spp (different seeds) with the reference variant; their mean is the reference EXR,
   and their difference estimates the reference's own noise.
3. microscatter (if `microscatter render` exists): the same depths and spp, timed from
   outside (wall, and CPU of the child from getrusage).
4. Error of every image against the reference of its depth:
       rel_rmse     = sqrt(mean((img - ref)^2)) / mean(ref)
       rel_mse_corr = (mean((img - ref)^2) - var_ref) / mean(ref)^2,
       var_ref      = mean((ref_a - ref_b)^2) / 4      (noise of the reference itself),
   means over all pixels and channels; and both again without the pixels around
   directly visible emitters (class Reference). For Monte Carlo, rel_mse is proportional to 1/spp
   and time to spp, so rel_mse * time is independent of spp: the time to reach an error
   e is rel_mse * time / e^2. The ratio of that product between two renderers is the
   ratio of their times to reach equal error (a bias, e.g. a renderer disagreeing with
   the reference, shows up as a ratio that grows with spp).
5. out/summary.json: every run, the machine, the versions, and the ratios.
"""

import argparse
import json
import math
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
REFERENCE_SEEDS = (1_000_003, 2_000_003)
TEST_SEED = 0


def log(msg):
    print(msg, flush=True)


def parse_list(text):
    return [int(x) for x in text.split(",") if x.strip()]


# ---------------------------------------------------------------------------------------
# Mitsuba worker (a child process: python side_by_side.py _worker JOB.json)


def worker(job_path):
    with open(job_path) as f:
        job = json.load(f)
    import numpy as np
    import mitsuba as mi

    mi.set_variant(job["variant"])
    scene = load_scene(mi, job["scene"], job.get("size"), job.get("sampler"))
    results = []
    for depth in job["depths"]:
        integrator = mi.load_dict({"type": job.get("integrator", "path"), "max_depth": depth})
        for spp, seeds, out in job["renders"][str(depth)]:
            timings = []
            for seed in seeds:
                wall0, cpu0 = time.perf_counter(), time.process_time()
                img = mi.render(scene, integrator=integrator, spp=spp, seed=seed)
                arr = np.array(img)  # forces evaluation of the JIT variants
                timings.append(
                    {
                        "seed": seed,
                        "wall_s": time.perf_counter() - wall0,
                        "cpu_s": time.process_time() - cpu0,
                    }
                )
                if len(out) > 1:  # one file per seed (the reference halves)
                    mi.util.write_bitmap(out[len(timings) - 1], arr[..., :3], write_async=False)
            if len(out) == 1:  # the last of the repeated renders
                mi.util.write_bitmap(out[0], arr[..., :3], write_async=False)
            results.append({"depth": depth, "spp": spp, "timings": timings, "exr": out})
            log(
                f"  {job['variant']} depth {depth} spp {spp}: "
                + ", ".join(f"{t['wall_s']:.2f} s wall / {t['cpu_s']:.2f} s CPU" for t in timings)
            )
    with open(job["result"], "w") as f:
        json.dump({"mitsuba_version": mi.__version__, "results": results}, f)


def load_scene(mi, path, size=None, sampler=None):
    """Load a Mitsuba XML scene; with `size` = (width, height), at that film size; with
    `sampler`, with the sensor's sampler of that type (e.g. "ldsampler").

    The film's `width`/`height` and the sampler's type are replaced in a copy of the XML
    (the scene's directory is put on Mitsuba's file resolver, so relative paths still
    resolve)."""
    if not size and not sampler:
        return mi.load_file(path)
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    if size:
        films = root.findall("./sensor/film")
        if len(films) != 1:
            raise SystemExit(f"{path}: --width/--height need exactly one <sensor><film>, found {len(films)}")
        for name, value in zip(("width", "height"), size):
            prop = films[0].find(f"integer[@name='{name}']")
            if prop is None:
                prop = ET.SubElement(films[0], "integer", {"name": name})
            prop.set("value", str(value))
    if sampler:
        samplers = root.findall("./sensor/sampler")
        if len(samplers) != 1:
            raise SystemExit(f"{path}: --sampler needs exactly one <sensor><sampler>, found {len(samplers)}")
        samplers[0].set("type", sampler)
    mi.Thread.thread().file_resolver().prepend(os.path.dirname(os.path.abspath(path)))
    return mi.load_string(ET.tostring(root, encoding="unicode"))


def run_worker(job, out_dir, fresh_kernel_cache):
    """Run one variant's renders in a child process; None (and the reason) if it died.

    Dr.Jit keeps compiled kernels in $HOME/.drjit; with `fresh_kernel_cache` the child
    gets an empty temporary HOME, so its first render really compiles."""
    name = f"job_{job['variant']}_{job['tag']}"
    job_path = os.path.join(out_dir, name + ".json")
    job["result"] = os.path.join(out_dir, name + "_result.json")
    with open(job_path, "w") as f:
        json.dump(job, f)
    if os.path.exists(job["result"]):
        os.remove(job["result"])
    env = dict(os.environ)
    home = tempfile.mkdtemp(prefix="drjit_home_") if fresh_kernel_cache else None
    if home:
        env["HOME"] = home
    try:
        proc = subprocess.run(
            [sys.executable, os.path.abspath(__file__), "_worker", job_path],
            stdout=None,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
    finally:
        if home:
            shutil.rmtree(home, ignore_errors=True)
    if proc.returncode != 0 or not os.path.exists(job["result"]):
        lines = [l for l in proc.stderr.splitlines() if l.strip() and not l.startswith(" ")]
        reason = f"exit status {proc.returncode}: " + " | ".join(lines[-3:])
        return None, reason
    with open(job["result"]) as f:
        return json.load(f), None


# ---------------------------------------------------------------------------------------
# Images and errors (in the parent, with the scalar variant's Bitmap)


def read_exr(path):
    import numpy as np
    import mitsuba as mi

    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def channel_means(img):
    return [float(img[..., c].mean()) for c in range(3)]


class Reference:
    """A reference image, its two halves, and the pixels that see an emitter.

    `mask` is True away from emitters: a pixel is dropped if the channel mean of the
    reference exceeds EMITTER_THRESHOLD there or at one of its 8 neighbours. The error
    of the pixels around a visible light is mostly the pixel filter's (how much of a
    bright edge each sample covers), so the metric "without the light" measures light
    transport alone."""

    EMITTER_THRESHOLD = 1.0

    def __init__(self, info):
        import numpy as np

        self.image = read_exr(os.path.join(REPO, info["exr"]))
        a, b = (read_exr(os.path.join(REPO, p)) for p in info["halves"])
        bright = self.image.mean(axis=2) > self.EMITTER_THRESHOLD
        grown = bright.copy()
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                grown |= np.roll(np.roll(bright, dy, axis=0), dx, axis=1)
        self.mask = ~grown
        diff2 = (a - b) ** 2
        self.var_all = float(diff2.mean()) / 4.0
        self.var_masked = float(diff2[self.mask].mean()) / 4.0
        self.mean_all = float(self.image.mean())
        self.mean_masked = float(self.image[self.mask].mean())


def errors(img, ref):
    """The error measures of `img` against `ref` (a Reference)."""
    sq = (img - ref.image) ** 2
    mse = float(sq.mean())
    mse_masked = float(sq[ref.mask].mean())
    return {
        "rel_rmse": math.sqrt(mse) / ref.mean_all,
        "rel_mse": mse / ref.mean_all**2,
        "rel_mse_corrected": (mse - ref.var_all) / ref.mean_all**2,
        "rel_mse_corrected_without_light": (mse_masked - ref.var_masked) / ref.mean_masked**2,
    }


# ---------------------------------------------------------------------------------------
# microscatter


def build_ours(exe=None):
    """Build the release binary (or take `exe`, built earlier); its path, or None with a
    message."""
    if exe:
        help_ = subprocess.run([exe, "render", "--help"], capture_output=True, text=True)
        return (exe, None) if help_.returncode == 0 else (None, f"`{exe} render --help` failed")
    cmd = ["cargo", "build", "--release", "-q", "-p", "microscatter-render", "--bin", "microscatter"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = " | ".join(proc.stderr.strip().splitlines()[-3:])
        return None, f"`{' '.join(cmd)}` failed: {tail}"
    exe = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target")), "release", "microscatter")
    help_ = subprocess.run([exe, "render", "--help"], capture_output=True, text=True)
    if help_.returncode != 0:
        return None, "`microscatter render` does not exist yet: " + (help_.stderr.strip().splitlines() or [""])[0]
    return exe, None


def ours_sampler(mitsuba_sampler):
    """Our sampler for a Mitsuba sampler type (as the XML import maps them), or None."""
    if mitsuba_sampler is None:
        return None
    return "independent" if mitsuba_sampler == "independent" else "sobol"


def run_ours(exe, scene, spp, depth, out, threads, seed, integrator="path", size=None, sampler=None):
    cmd = [exe, "render", scene, "--spp", str(spp), "--out", out, "--max-depth", str(depth), "--seed", str(seed),
           "--integrator", integrator, "--quiet"]
    if sampler:
        cmd += ["--sampler", sampler]
    if size:
        cmd += ["--width", str(size[0]), "--height", str(size[1])]
    if threads:
        cmd += ["--threads", str(threads)]
    proc, cpu, wall = timed_run(cmd)
    if proc.returncode != 0:
        return None, " | ".join((proc.stderr or proc.stdout).strip().splitlines()[-3:])
    return {"seed": seed, "wall_s": wall, "cpu_s": cpu}, None


def timed_run(cmd):
    """Run `cmd` with its output captured; return (the completed process, CPU seconds of
    the child: user + sys from getrusage, wall seconds)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - wall0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return proc, cpu, wall


def camera_rays(cam, width, height):
    """Eye and unit directions (H x W x 3) of the pixel centres of a scene's camera
    (our JSON `camera`); image right = dir x up, as ours and Mitsuba's lookat."""
    import numpy as np

    eye, target, up = (np.array(cam[k], dtype=float) for k in ("eye", "look_at", "up"))
    fwd = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, fwd)
    t = math.tan(math.radians(cam.get("fov_deg", 40.0)) / 2)
    axis = cam.get("fov_axis", "y")
    if axis not in ("x", "y"):
        raise SystemExit(f"camera.fov_axis {axis!r}: only x and y are handled")
    tx, ty = (t, t * height / width) if axis == "x" else (t * width / height, t)
    xs = ((np.arange(width) + 0.5) / width * 2 - 1) * tx
    ys = (1 - (np.arange(height) + 0.5) / height * 2) * ty
    d = fwd[None, None, :] + xs[None, :, None] * right + ys[:, None, None] * true_up
    return eye, d / np.linalg.norm(d, axis=2, keepdims=True)


# ---------------------------------------------------------------------------------------


def machine():
    model = ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem_gib = None
    try:
        with open("/proc/meminfo") as f:
            mem_gib = round(int(f.readline().split()[1]) / 2**20, 1)
    except (OSError, ValueError, IndexError):
        pass
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "memory_gib": mem_gib,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "load_average_at_start": list(os.getloadavg()),
        "drjit_libllvm_path": os.environ.get("DRJIT_LIBLLVM_PATH"),
    }


def entry(renderer, variant, depth, spp, timings, exr, width, height):
    second = timings[-1]
    paths = width * height * spp
    return {
        "renderer": renderer,
        "variant": variant,
        "max_depth": depth,
        "spp": spp,
        "first": timings[0],
        "second": timings[1] if len(timings) > 1 else None,
        "paths": paths,
        "paths_per_cpu_second": paths / second["cpu_s"],
        "paths_per_wall_second": paths / second["wall_s"],
        "exr": os.path.relpath(exr, REPO),
    }


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "_worker":
        worker(sys.argv[2])
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default=os.path.join(REPO, "renderer", "scenes", "cornell_box.xml"),
                    help="Mitsuba 3 XML scene (default: renderer/scenes/cornell_box.xml)")
    ap.add_argument("--ours-scene", default=None,
                    help="scene for microscatter (default: --scene; if that fails, the .json beside it)")
    ap.add_argument("--spp", default="16,64,256", help="comma-separated spp of the timed renders")
    ap.add_argument("--integrator", default="path", choices=("path", "volpath", "volpathmis"),
                    help="integrator, in both programs (default: path)")
    ap.add_argument("--depths", default="8,2", help="comma-separated max_depth values (Mitsuba's meaning)")
    ap.add_argument("--variants", default="scalar_rgb,llvm_ad_rgb", help="Mitsuba variants to time")
    ap.add_argument("--reference-spp", type=int, default=1024, help="total spp of each reference, rendered as two independent halves")
    ap.add_argument("--reference-variant", default="llvm_ad_rgb",
                    help="variant of the references (falls back to scalar_rgb if it fails)")
    ap.add_argument("--repeat", type=int, default=2, choices=(1, 2),
                    help="Mitsuba renders per setting: 2 = first (with JIT compilation) and second")
    ap.add_argument("--ours-repeat", type=int, default=1, choices=(1, 2), help="microscatter renders per setting")
    ap.add_argument("--keep-kernel-cache", action="store_true",
                    help="let Mitsuba's llvm variant reuse kernels compiled by earlier runs ($HOME/.drjit); "
                         "by default each variant starts with an empty cache, so its first render compiles")
    ap.add_argument("--width", type=int, default=0,
                    help="film width in both programs (default: the scene's; with only --height, keeps the aspect)")
    ap.add_argument("--height", type=int, default=0,
                    help="film height in both programs (default: the scene's; with only --width, keeps the aspect)")
    ap.add_argument("--threads", type=int, default=0, help="--threads for microscatter (0: its default)")
    ap.add_argument("--ours-exe", default=None,
                    help="a microscatter binary built earlier, instead of `cargo build --release` now")
    ap.add_argument("--skip-mitsuba", action="store_true",
                    help="reuse the Mitsuba results and references of out/summary.json")
    ap.add_argument("--skip-ours", action="store_true", help="do not run microscatter")
    ap.add_argument("--reanalyse", action="store_true",
                    help="render nothing: recompute errors and ratios from the images in out/summary.json")
    ap.add_argument("--sampler", default=None,
                    choices=("independent", "stratified", "multijitter", "orthogonal", "ldsampler"),
                    help="Mitsuba sampler of the timed renders (default: the scene's); microscatter gets "
                         "`independent` for `independent` and `sobol` for the others (the references keep the scene's)")
    ap.add_argument("--reuse-reference", default=None, metavar="DIR",
                    help="take the references of DIR/summary.json (same scene, size, depths) instead of rendering them")
    ap.add_argument("--out", default=os.path.join(HERE, "out"), help="output directory (default: out/)")
    args = ap.parse_args()

    import numpy as np
    import mitsuba as mi

    mi.set_variant("scalar_rgb")  # for reading and writing EXR in this process
    scene = os.path.abspath(args.scene)
    out_dir = os.path.abspath(args.out)
    os.makedirs(out_dir, exist_ok=True)
    spps, depths = parse_list(args.spp), parse_list(args.depths)
    summary_path = os.path.join(out_dir, "summary.json")

    probe = mi.load_file(scene)
    film = probe.sensors()[0].film()
    width, height = (int(v) for v in film.size())
    del probe
    size = None
    if args.width or args.height:
        w = args.width or max(1, round(args.height * width / height))
        h = args.height or max(1, round(args.width * height / width))
        width, height, size = w, h, (w, h)

    summary = {
        "generator": "benches/mitsuba/side_by_side.py",
        "scene": os.path.relpath(scene, REPO),
        "integrator": args.integrator,
        "sampler_mitsuba": args.sampler or "the scene's",
        "sampler_ours": ours_sampler(args.sampler) or "the scene's",
        "ours_exe": args.ours_exe,
        "width": width,
        "height": height,
        "machine": machine(),
        "mitsuba_version": mi.__version__,
        "error_definitions": {
            "rel_rmse": "sqrt(mean((img - ref)^2)) / mean(ref), over all pixels and channels",
            "rel_mse_corrected": "(mean((img - ref)^2) - var_ref) / mean(ref)^2, var_ref = mean((ref_a - ref_b)^2) / 4",
            "efficiency": "rel_mse_corrected * cpu seconds of the second render (independent of spp)",
        },
        "kernel_cache": "kept ($HOME/.drjit)" if args.keep_kernel_cache else "empty at the start of each variant",
        "variants_failed": {},
        "references": {},
        "runs": [],
    }
    if args.reanalyse:
        with open(summary_path) as f:
            old = json.load(f)
        for k in ("references", "runs", "variants_failed", "ours", "machine", "kernel_cache", "mitsuba_version"):
            if k in old:
                summary[k] = old[k]
        args.skip_ours = True
    elif args.skip_mitsuba:
        with open(summary_path) as f:
            old = json.load(f)
        summary["references"] = old["references"]
        summary["runs"] = [r for r in old["runs"] if r["renderer"] == "mitsuba"]
        summary["variants_failed"] = old.get("variants_failed", {})
    else:
        # 1. The timed Mitsuba renders, one child process per variant.
        for variant in args.variants.split(","):
            log(f"Mitsuba {variant}: depths {depths}, spp {spps}, {args.repeat} render(s) each")
            seeds = [TEST_SEED] * args.repeat
            renders = {
                str(d): [(s, seeds, [os.path.join(out_dir, f"mitsuba_{variant}_d{d}_spp{s}.exr")]) for s in spps]
                for d in depths
            }
            job = {"variant": variant, "tag": "timed", "scene": scene, "depths": depths, "renders": renders,
                   "integrator": args.integrator, "size": size, "sampler": args.sampler}
            result, reason = run_worker(job, out_dir, not args.keep_kernel_cache)
            if result is None:
                log(f"  {variant} FAILED ({reason}); continuing without it")
                summary["variants_failed"][variant] = reason
                continue
            for r in result["results"]:
                summary["runs"].append(
                    entry("mitsuba", variant, r["depth"], r["spp"], r["timings"], r["exr"][0], width, height)
                )
        # 2. The references.
        half = args.reference_spp // 2
        if args.reuse_reference:
            with open(os.path.join(args.reuse_reference, "summary.json")) as f:
                old = json.load(f)
            if (old["scene"], old["width"], old["height"]) != (summary["scene"], width, height):
                raise SystemExit(f"--reuse-reference {args.reuse_reference}: another scene or size")
            missing = [d for d in depths if str(d) not in old["references"]]
            if missing:
                raise SystemExit(f"--reuse-reference {args.reuse_reference}: no reference at depth {missing}")
            summary["references"] = {str(d): old["references"][str(d)] for d in depths}
            log(f"Reference: reused from {args.reuse_reference}")
        for variant in dict.fromkeys([args.reference_variant, "scalar_rgb"]):
            if args.reuse_reference:
                break
            log(f"Reference: {variant}, 2 x {half} spp per depth")
            renders = {
                str(d): [(half, list(REFERENCE_SEEDS),
                          [os.path.join(out_dir, f"reference_d{d}_{k}.exr") for k in "ab"])]
                for d in depths
            }
            job = {"variant": variant, "tag": "reference", "scene": scene, "depths": depths, "renders": renders,
                   "integrator": args.integrator, "size": size}
            result, reason = run_worker(job, out_dir, not args.keep_kernel_cache)
            if result is None:
                log(f"  reference with {variant} FAILED ({reason})")
                summary["variants_failed"][variant + " (reference)"] = reason
                continue
            for r in result["results"]:
                d = r["depth"]
                a, b = (read_exr(p) for p in r["exr"])
                ref = 0.5 * (a + b)
                path = os.path.join(out_dir, f"reference_d{d}.exr")
                mi.util.write_bitmap(path, ref.astype(np.float32), write_async=False)
                summary["references"][str(d)] = {
                    "variant": variant,
                    "spp": 2 * half,
                    "seeds": list(REFERENCE_SEEDS),
                    "exr": os.path.relpath(path, REPO),
                    "halves": [os.path.relpath(p, REPO) for p in r["exr"]],
                    "channel_means": channel_means(ref),
                    "mean": float(ref.mean()),
                    "var_ref": float(np.mean((a - b) ** 2)) / 4.0,
                    "rel_rmse_of_reference": math.sqrt(float(np.mean((a - b) ** 2)) / 4.0) / float(ref.mean()),
                    "timings": r["timings"],
                }
            break

    # 3. microscatter.
    if args.reanalyse:
        pass
    elif args.skip_ours:
        summary["ours"] = "skipped (--skip-ours)"
    else:
        exe, reason = build_ours(args.ours_exe)
        ours_scene = os.path.abspath(args.ours_scene) if args.ours_scene else scene
        if exe is None:
            log(f"microscatter: SKIPPED: {reason}")
            summary["ours"] = f"skipped: {reason}"
        else:
            candidates = [ours_scene]
            if not args.ours_scene and scene.endswith(".xml"):
                candidates.append(scene[: -len(".xml")] + ".json")
            summary["ours"] = "ran"
            for d in depths:
                for s in spps:
                    out = os.path.join(out_dir, f"microscatter_d{d}_spp{s}.exr")
                    timings = []
                    for _ in range(args.ours_repeat):
                        t, err = None, None
                        for cand in list(candidates):
                            t, err = run_ours(exe, cand, s, d, out, args.threads, TEST_SEED, args.integrator, size,
                                             ours_sampler(args.sampler))
                            if t is not None:
                                candidates = [cand]  # keep the scene that works
                                break
                            log(f"  microscatter on {os.path.relpath(cand, REPO)} failed: {err}")
                        if t is None:
                            break
                        timings.append(t)
                    if not timings:
                        summary["ours"] = f"failed: {err}"
                        break
                    log(f"  microscatter depth {d} spp {s}: "
                        + ", ".join(f"{t['wall_s']:.2f} s wall / {t['cpu_s']:.2f} s CPU" for t in timings))
                    e = entry("microscatter", os.path.relpath(candidates[0], REPO), d, s, timings, out, width, height)
                    summary["runs"].append(e)
                if summary["ours"] != "ran":
                    break

    # 4. Errors and ratios.
    refs = {}
    for d, info in summary["references"].items():
        refs[d] = Reference(info)
        info["pixels_without_light"] = int(refs[d].mask.sum())
        info["var_ref_without_light"] = refs[d].var_masked
    for run in summary["runs"]:
        ref = refs.get(str(run["max_depth"]))
        img = read_exr(os.path.join(REPO, run["exr"]))
        run["channel_means"] = channel_means(img)
        if ref is None:
            continue
        run.update(errors(img, ref))
        cpu = (run["second"] or run["first"])["cpu_s"]
        run["efficiency_rel_mse_x_cpu_s"] = run["rel_mse_corrected"] * cpu
        run["efficiency_without_light"] = run["rel_mse_corrected_without_light"] * cpu
    ratios = []
    ours = [r for r in summary["runs"] if r["renderer"] == "microscatter" and "efficiency_rel_mse_x_cpu_s" in r]
    for o in ours:
        for m in summary["runs"]:
            if m["renderer"] == "mitsuba" and m["max_depth"] == o["max_depth"] and m["spp"] == o["spp"] \
                    and "efficiency_rel_mse_x_cpu_s" in m:
                ratios.append({
                    "max_depth": o["max_depth"],
                    "spp": o["spp"],
                    "mitsuba_variant": m["variant"],
                    "time_to_equal_error_ours_over_mitsuba":
                        o["efficiency_rel_mse_x_cpu_s"] / m["efficiency_rel_mse_x_cpu_s"],
                    "time_to_equal_error_without_light_ours_over_mitsuba":
                        o["efficiency_without_light"] / m["efficiency_without_light"],
                    "paths_per_cpu_second_ours_over_mitsuba":
                        o["paths_per_cpu_second"] / m["paths_per_cpu_second"],
                    "rel_mse_ours_over_mitsuba": o["rel_mse_corrected"] / m["rel_mse_corrected"],
                })
    summary["ratios"] = ratios
    summary["ratio_geometric_means"] = []
    for key in sorted({(x["mitsuba_variant"], x["max_depth"]) for x in ratios}):
        xs = [x for x in ratios if (x["mitsuba_variant"], x["max_depth"]) == key]
        gm = lambda k: math.exp(sum(math.log(x[k]) for x in xs) / len(xs)) if all(x[k] > 0 for x in xs) else None
        summary["ratio_geometric_means"].append({
            "mitsuba_variant": key[0],
            "max_depth": key[1],
            "spp": [x["spp"] for x in xs],
            "time_to_equal_error_ours_over_mitsuba": gm("time_to_equal_error_ours_over_mitsuba"),
            "time_to_equal_error_without_light_ours_over_mitsuba":
                gm("time_to_equal_error_without_light_ours_over_mitsuba"),
            "paths_per_cpu_second_ours_over_mitsuba": gm("paths_per_cpu_second_ours_over_mitsuba"),
        })
    if not args.reanalyse:
        summary["machine"]["load_average_at_end"] = list(os.getloadavg())
    with open(summary_path, "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")

    # 5. The table.
    log("")
    log(f"{'renderer':13} {'variant':16} {'depth':>5} {'spp':>5} {'1st wall':>9} {'2nd wall':>9} "
        f"{'2nd CPU':>8} {'Mpaths/CPUs':>11} {'rel RMSE':>9} {'relMSE*CPUs':>11} {'(no light)':>10}")
    for r in summary["runs"]:
        second = r["second"] or r["first"]
        log(f"{r['renderer']:13} {os.path.basename(r['variant']):16} {r['max_depth']:5} {r['spp']:5} "
            f"{r['first']['wall_s']:9.2f} {(r['second'] or {}).get('wall_s', float('nan')):9.2f} "
            f"{second['cpu_s']:8.2f} {r['paths_per_cpu_second'] / 1e6:11.3f} "
            f"{r.get('rel_rmse', float('nan')):9.4f} {r.get('efficiency_rel_mse_x_cpu_s', float('nan')):11.3e} "
            f"{r.get('efficiency_without_light', float('nan')):10.3e}")
    for d, ref in sorted(summary["references"].items()):
        log(f"reference depth {d}: {ref['exr']} ({ref['variant']}, {ref['spp']} spp), channel means "
            + ", ".join(f"{m:.5f}" for m in ref["channel_means"])
            + f", own rel RMSE {ref['rel_rmse_of_reference']:.4f}")
    for x in ratios:
        log(f"depth {x['max_depth']} spp {x['spp']}: time to equal error, ours / {x['mitsuba_variant']} = "
            f"{x['time_to_equal_error_ours_over_mitsuba']:.3f} (without the light: "
            f"{x['time_to_equal_error_without_light_ours_over_mitsuba']:.3f}); paths per CPU second "
            f"{x['paths_per_cpu_second_ours_over_mitsuba']:.3f}")
    for g in summary["ratio_geometric_means"]:
        fmt = lambda v: "n/a" if v is None else f"{v:.3f}"
        log(f"geometric mean over spp {g['spp']}, depth {g['max_depth']}, ours / {g['mitsuba_variant']}: "
            f"time to equal error {fmt(g['time_to_equal_error_ours_over_mitsuba'])}, without the light "
            f"{fmt(g['time_to_equal_error_without_light_ours_over_mitsuba'])}, paths per CPU second "
            f"{fmt(g['paths_per_cpu_second_ours_over_mitsuba'])}")
    for v, why in summary["variants_failed"].items():
        log(f"failed: {v}: {why}")
    log(f"summary: {os.path.relpath(summary_path, REPO)}")


if __name__ == "__main__":
    main()
