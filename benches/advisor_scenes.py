#!/usr/bin/env python3
"""The advisor's estimated error of each diffusion model against the measured bias of
its render, object by object, on an example scene (default
renderer/scenes/translucent_thin.json): issue 8's "within a factor of 2".

Run with the Mitsuba benchmark's environment (it reads the EXR files; run.sh makes it):
    cargo build --release -p microscatter-render
    benches/mitsuba/.venv/bin/python benches/advisor_scenes.py

Steps
1. `microscatter advise SCENE --tolerance T --json --walks N`: per medium, the advice
   and every model's signed per-channel error (`diffusion_models`). The advisor's
   error of a model is its channel-weighted RMS; it is quoted with the sign of the sum
   of its channel errors (as renderer/tests/advise.rs does).
2. Renders at --width x --height (CPU seconds: the child's user + sys, getrusage),
   each estimator in two halves with different seeds, whose mean is its image:
     reference   `volpath` at --reference-spp
     MODEL       each diffusion integrator at --diffusion-spp
     surface     (one image) `volpath` on a copy of the scene whose media are opaque absorbers
                 (albedo 0, sigma_t x 1e4): only what the dielectric boundaries reflect
                 (the same in every render), so that the light coming out of each
                 object can be separated from its surface reflection
3. Per object (each shape that has an `interior` medium: spheres and transformed
   cubes), the pixels whose centre ray hits it before any other such object (the floor
   and softbox occlude nothing here); a box also by the face hit, and its top face
   again without a margin of --margin scene units along its edges:
       bias       = mean(img) / mean(ref) - 1                 (over the region's pixels
                                                               and channels)
       bias_inner = (mean(img) - mean(ref)) / (mean(ref) - mean(surface))
                    (relative to the light that comes out of the object, the
                    advisor's quantity; the same numerator)
   and per channel. Standard errors of the region means from the two halves (pixels
   independent: the variance of a pixel of the mean image is (a - b)^2 / 4 in
   expectation, summed over the region's pixels over their number squared); the
   halves of the reference are also compared with each other, as a check.
4. OUT/STEM.json (STEM: the scene's file name, with the variant's options) and a table
   on standard output: object x model, advisor / render / ratio (advisor over render;
   within a factor of 2 with the sign: 0.5 to 2).

--reuse keeps every image of an earlier run with the same settings (delete OUT to
start again). --keep, --no-area-lights and --black measure a variant of the scene
(written to OUT), e.g. the sheet of translucent_thin.json alone under the sky over a
black floor, the conditions the advisor's slab walk assumes:
    benches/mitsuba/.venv/bin/python benches/advisor_scenes.py --keep skim_milk \
        --no-area-lights --black floor --reference-spp 2048
"""

import argparse
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(HERE, "mitsuba"))
from side_by_side import camera_rays, timed_run  # noqa: E402
MODELS = ["dipole", "better-dipole", "directional-dipole"]


def log(msg):
    print(msg, flush=True)


def rel(path):
    return os.path.relpath(path, REPO)


# ---------------------------------------------------------------------------------------
# Running microscatter


def run(cmd):
    """Run `cmd`; return (stdout, CPU seconds of the child, wall seconds)."""
    proc, cpu, wall = timed_run(cmd)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr.strip()}")
    return proc.stdout, cpu, wall


def render(exe, scene, integrator, spp, seed, size, out, threads, reuse, runs, key):
    """Render `scene` with `integrator` to `out` unless --reuse finds the image of the
    same settings; record the run in `runs`."""
    settings = {"scene": rel(scene), "integrator": integrator, "spp": spp, "seed": seed,
                "width": size[0], "height": size[1]}
    old = reuse.get(key)
    if old and all(old.get(k) == v for k, v in settings.items()) and os.path.exists(out):
        log(f"  {key:24} reused {rel(out)}")
        runs[key] = old
        return
    cmd = [exe, "render", scene, "--integrator", integrator, "--spp", str(spp), "--seed", str(seed),
           "--width", str(size[0]), "--height", str(size[1]), "--out", out, "--force", "--quiet"]
    if threads:
        cmd += ["--threads", str(threads)]
    _, cpu, wall = run(cmd)
    log(f"  {key:24} {integrator:20} {spp:5} spp  {cpu:8.1f} CPU s  {wall:7.1f} s wall")
    runs[key] = {**settings, "exr": rel(out), "cpu_s": cpu, "wall_s": wall}


def absolute_paths(scene, scene_path):
    """Make the scene's relative file paths absolute, for a copy written elsewhere."""
    for s in scene["shapes"]:
        if "path" in s:
            s["path"] = os.path.join(os.path.dirname(os.path.abspath(scene_path)), s["path"])


def variant_scene(scene_path, out_dir, keep, no_area_lights, black):
    """The scene with only the objects whose interior is in `keep` (shapes without an
    interior stay), without area emitters, and with the materials in `black` at
    reflectance 0, written to OUT; (path, name) or the scene itself if nothing
    changes."""
    if not (keep or no_area_lights or black):
        return scene_path, os.path.splitext(os.path.basename(scene_path))[0]
    with open(scene_path) as f:
        scene = json.load(f)
    tags = []
    if keep:
        scene["shapes"] = [s for s in scene["shapes"] if s.get("interior") in (None, *keep)]
        scene["media"] = {k: v for k, v in scene["media"].items() if k in keep}
        tags.append("only_" + "_".join(keep))
    if no_area_lights:
        scene["shapes"] = [s for s in scene["shapes"] if "emitter" not in s]
        tags.append("no_area_lights")
    for name in black:
        if name not in scene["materials"] or "reflectance" not in scene["materials"][name]:
            raise SystemExit(f"--black: materials.{name} has no reflectance")
        scene["materials"][name]["reflectance"] = 0.0
        tags.append(f"black_{name}")
    absolute_paths(scene, scene_path)
    name = os.path.splitext(os.path.basename(scene_path))[0] + "_" + "_".join(tags)
    path = os.path.join(out_dir, f"{name}.json")
    with open(path, "w") as f:
        json.dump(scene, f, indent=1)
    return path, name


def surface_scene(scene_path, out_dir, stem):
    """A copy of the scene (in OUT) whose media are opaque absorbers: only the
    boundaries' reflections remain."""
    with open(scene_path) as f:
        scene = json.load(f)
    for name, m in scene["media"].items():
        if m["type"] != "homogeneous":
            raise SystemExit(f"media.{name}: type {m['type']!r}; only homogeneous media are handled")
        m["albedo"] = 0.0
        m["scale"] = m.get("scale", 1.0) * 1e4
    absolute_paths(scene, scene_path)
    path = os.path.join(out_dir, f"{stem}_surface.json")
    with open(path, "w") as f:
        json.dump(scene, f, indent=1)
    return path


def read_exr(path):
    """The image of one of our EXR files, H x W x 3 (its first part: Mitsuba's Bitmap
    does not read the `stderr` layer, a second part)."""
    import mitsuba as mi
    import numpy as np

    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


class Estimate:
    """An estimator's two halves: the mean image and the variance of each of its pixels,
    (a - b)^2 / 4 (unbiased for independent halves)."""

    def __init__(self, a, b):
        self.a, self.b = a, b
        self.image = 0.5 * (a + b)
        self.var = 0.25 * (a - b) ** 2


# ---------------------------------------------------------------------------------------
# Regions: which object each pixel's centre ray hits first


def matrix_of(steps):
    """The 4 x 4 object-to-world matrix of a transform (the first step applied first)."""
    import numpy as np

    m = np.eye(4)
    for step in steps:
        (kind, v), = step.items()
        t = np.eye(4)
        if kind == "scale":
            t[:3, :3] = np.diag(v)
        elif kind == "translate":
            t[:3, 3] = v
        elif kind == "rotate":
            axis = np.array(v["axis"], dtype=float)
            axis /= np.linalg.norm(axis)
            a = math.radians(v["angle_deg"])
            k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            t[:3, :3] = np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * k @ k
        elif kind == "matrix":
            t = np.array(v, dtype=float)
        else:
            raise SystemExit(f"transform step {kind!r} not handled")
        m = t @ m
    return m


def regions(scene_path, width, height, margin):
    """name -> boolean mask (H x W). Per object with an interior medium, named after the
    medium: the pixels whose centre ray hits it first; for a cube also `NAME:top` (the
    face whose outward normal is closest to world +y), `NAME:top_inner` (its pixels at
    least `margin` from its edges) and `NAME:sides`."""
    import numpy as np

    with open(scene_path) as f:
        scene = json.load(f)
    eye, d = camera_rays(scene["camera"], width, height)
    best = np.full((height, width), np.inf)
    owner = np.full((height, width), -1)
    face = np.full((height, width), -1)
    inner = np.zeros((height, width), dtype=bool)
    objects = []
    for s in scene["shapes"]:
        if "interior" not in s:
            continue
        i = len(objects)
        objects.append(s)
        if s["type"] == "sphere":
            m = matrix_of(s.get("transform", []))
            centre = (m @ np.append(np.array(s.get("center", [0, 0, 0]), dtype=float), 1.0))[:3]
            radius = s.get("radius", 1.0) * abs(np.linalg.det(m[:3, :3])) ** (1 / 3)
            oc = eye - centre
            b = d @ oc
            disc = b * b - (oc @ oc - radius**2)
            dist = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
            hit = (dist > 0) & (dist < best)
            best[hit], owner[hit], face[hit] = dist[hit], i, -1
        elif s["type"] == "cube":
            # Slabs in the cube's own frame: the ray o + t d maps to o' + t d'.
            m = matrix_of(s.get("transform", []))
            inv = np.linalg.inv(m)
            o = inv[:3, :3] @ eye + inv[:3, 3]
            dl = d @ inv[:3, :3].T
            with np.errstate(divide="ignore", invalid="ignore"):
                t0 = (-1 - o) / dl
                t1 = (1 - o) / dl
            near = np.minimum(t0, t1)
            far = np.maximum(t0, t1)
            t_near = near.max(axis=2)
            axis = near.argmax(axis=2)
            t_far = far.min(axis=2)
            hit = (t_near <= t_far) & (t_near > 0) & (t_near < best)
            # The face hit: its axis and side, as a world normal.
            p = o + t_near[..., None] * dl
            side = np.take_along_axis(p, axis[..., None], 2)[..., 0] > 0
            normal_local = np.zeros((height, width, 3))
            np.put_along_axis(normal_local, axis[..., None], np.where(side, 1.0, -1.0)[..., None], 2)
            normal_world = normal_local @ inv[:3, :3]  # inverse transpose for normals
            normal_world /= np.linalg.norm(normal_world, axis=2, keepdims=True)
            up = normal_world[..., 1] > 0.99
            # Distance from the top face's edges, in world units: along the other two
            # local axes, (1 - |p|) times that axis' world length.
            lengths = np.linalg.norm(m[:3, :3], axis=0)
            others = [np.where(axis == k, np.inf, (1 - np.abs(p[..., k])) * lengths[k]) for k in range(3)]
            edge = np.minimum(np.minimum(others[0], others[1]), others[2])
            best[hit], owner[hit] = t_near[hit], i
            face[hit] = np.where(up, 1, 0)[hit]
            inner[hit] = (up & (edge >= margin))[hit]
        else:
            raise SystemExit(f"shape type {s['type']!r} with an interior: not handled")
    masks = {}
    for i, s in enumerate(objects):
        name = s["interior"]
        masks[name] = owner == i
        if s["type"] == "cube":
            masks[f"{name}:top"] = (owner == i) & (face == 1)
            masks[f"{name}:top_inner"] = (owner == i) & inner
            masks[f"{name}:sides"] = (owner == i) & (face == 0)
    return masks


# ---------------------------------------------------------------------------------------
# Analysis


def region_stats(img, var, mask):
    """Pooled and per-channel means over the region, with standard errors of the means
    from the pixels' variances `var` (pixels independent; the channels of a pixel are
    summed before squaring in the pooled mean's, a bound when they are correlated)."""
    import numpy as np

    n = int(mask.sum())
    px = img[mask]
    out = {"mean": float(px.mean()), "channels": px.mean(axis=0).tolist()}
    if var is not None:
        v = var[mask]
        out["se"] = float(math.sqrt((np.sqrt(v).sum(axis=1) ** 2).sum()) / (3 * n))
        out["channels_se"] = (np.sqrt(v.sum(axis=0)) / n).tolist()
    return out


def signed_advisor(model):
    errors = model["channel_errors"]
    return math.copysign(model["error"], sum(errors)), errors


def analyse(summary):
    w, h = summary["width"], summary["height"]
    masks = regions(os.path.join(REPO, summary["scene"]), w, h, summary["margin"])
    runs = summary["runs"]
    image = {k: read_exr(os.path.join(REPO, r["exr"])) for k, r in runs.items()}
    estimates = {k[: -len("_a")]: Estimate(image[k], image[k[:-1] + "b"]) for k in runs if k.endswith("_a")}
    reference = estimates.pop("reference")
    ref = reference.image
    surf = image["surface"]
    advice = {r["medium"]: r for r in summary["advice"] if "medium" in r}
    table = {}
    for region, mask in masks.items():
        medium = region.split(":")[0]
        n = int(mask.sum())
        if n == 0:
            continue
        r_ref = region_stats(ref, reference.var, mask)
        # Each half's standard error is sqrt(2) times the mean's.
        r_a, r_b = region_stats(reference.a, None, mask), region_stats(reference.b, None, mask)
        r_surf = region_stats(surf, None, mask)
        inner = r_ref["mean"] - r_surf["mean"]
        inner_c = [x - y for x, y in zip(r_ref["channels"], r_surf["channels"])]
        entry = {"pixels": n, "reference": r_ref, "surface": r_surf,
                 "halves_difference_in_se": (r_a["mean"] - r_b["mean"]) / (2 * r_ref["se"]),
                 "surface_share": r_surf["mean"] / r_ref["mean"], "models": {}}
        for model in MODELS:
            if model not in estimates:
                continue
            r = region_stats(estimates[model].image, estimates[model].var, mask)
            se = math.hypot(r["se"], r_ref["se"])
            adv = advice.get(medium, {}).get("diffusion_models", {}).get(model.replace("-", "_"))
            m = {
                "mean": r["mean"],
                "bias": r["mean"] / r_ref["mean"] - 1,
                "bias_se": se / r_ref["mean"],
                "bias_inner": (r["mean"] - r_ref["mean"]) / inner,
                "bias_inner_se": se / inner,
                "channel_bias": [x / y - 1 for x, y in zip(r["channels"], r_ref["channels"])],
                "channel_bias_inner": [(x - y) / z for x, y, z in zip(r["channels"], r_ref["channels"], inner_c)],
            }
            if adv:
                signed, channels = signed_advisor(adv)
                m.update({"advisor": signed, "advisor_channels": channels,
                          "ratio": signed / m["bias"], "ratio_inner": signed / m["bias_inner"]})
            entry["models"][model] = m
        table[region] = entry
    summary["regions"] = table


def pct(x, digits=1):
    return f"{100 * x:+.{digits}f} %"


def print_table(summary):
    log("")
    log(f"{summary['scene']}, {summary['width']} x {summary['height']}; reference volpath "
        f"{summary['reference_spp']} spp, diffusion {summary['diffusion_spp']} spp; advisor "
        f"{summary['walks']} walks, tolerance {summary['tolerance']}")
    for r in summary["advice"]:
        if "medium" in r:
            mfp = ", ".join(f"{x:.3g}" for x in r["thickness_mfp"])
            alb = ", ".join(f"{x:.3g}" for x in r["albedo_reduced"])
            log(f"  {r['medium']:14} {r['transport']:10} {r['model'] or '':18} est. {100 * r['estimated_error']:.1f} %"
                f"  ({mfp} mfp; albedo' {alb})")
    log("")
    log(f"{'region':24} {'px':>5} {'surf':>5} {'model':20} {'advisor':>9} {'render':>9} {'(se)':>7} "
        f"{'ratio':>6} | {'inner':>9} {'ratio':>6} | advisor channels / render channels (inner)")
    for region, e in summary["regions"].items():
        for model, m in e["models"].items():
            adv = m.get("advisor")
            log(f"{region:24} {e['pixels']:5} {e['surface_share']:5.2f} {model:20} "
                f"{pct(adv) if adv is not None else '-':>9} {pct(m['bias']):>9} {100 * m['bias_se']:6.2f}% "
                f"{m.get('ratio', float('nan')):6.2f} | {pct(m['bias_inner']):>9} {m.get('ratio_inner', float('nan')):6.2f}"
                f" | {' '.join(pct(x, 0) for x in m.get('advisor_channels', []))} / "
                f"{' '.join(pct(x, 0) for x in m['channel_bias_inner'])}")
        log(f"{'':24} reference halves differ by {e['halves_difference_in_se']:+.2f} standard errors")
    log("")
    cpu = sum(r["cpu_s"] for r in summary["runs"].values())
    log(f"render CPU seconds: {cpu:.0f} ("
        + ", ".join(f"{k} {r['cpu_s']:.0f}" for k, r in summary["runs"].items()) + f"); advise {summary['advise_cpu_s']:.0f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default=os.path.join(REPO, "renderer", "scenes", "translucent_thin.json"))
    ap.add_argument("--exe", default=os.path.join(REPO, "target", "release", "microscatter"))
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=100)
    ap.add_argument("--reference-spp", type=int, default=256, help="volpath spp, in two halves")
    ap.add_argument("--diffusion-spp", type=int, default=2048, help="per model, in two halves")
    ap.add_argument("--surface-spp", type=int, default=64)
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--tolerance", type=float, default=0.05)
    ap.add_argument("--walks", type=int, default=50000)
    ap.add_argument("--margin", type=float, default=10.0, help="scene units: a box's top face without its edges")
    ap.add_argument("--keep", default="", help="comma-separated media: only the objects filled with them")
    ap.add_argument("--no-area-lights", action="store_true", help="without the shapes that emit (the scene's "
                    "`lights` stay)")
    ap.add_argument("--black", default="", help="comma-separated materials whose reflectance is set to 0")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--reuse", action="store_true", help="keep the images of an earlier run with the same settings")
    ap.add_argument("--out", default=os.path.join(HERE, "mitsuba", "out", "advisor_scenes"))
    args = ap.parse_args()

    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    out_dir = os.path.abspath(args.out)
    os.makedirs(out_dir, exist_ok=True)
    scene, stem = variant_scene(os.path.abspath(args.scene), out_dir, [k for k in args.keep.split(",") if k],
                                args.no_area_lights, [k for k in args.black.split(",") if k])
    summary_path = os.path.join(out_dir, f"{stem}.json")
    old = {}
    if args.reuse and os.path.exists(summary_path):
        with open(summary_path) as f:
            old = json.load(f).get("runs", {})
    if not os.path.exists(args.exe):
        raise SystemExit(f"{args.exe}: no such binary (cargo build --release -p microscatter-render)")

    stdout, advise_cpu, _ = run([args.exe, "advise", scene, "--tolerance", str(args.tolerance), "--json",
                                 "--walks", str(args.walks), "--quiet"])
    summary = {
        "generator": "benches/advisor_scenes.py",
        "arguments": vars(args),
        "scene": rel(scene),
        "width": args.width,
        "height": args.height,
        "reference_spp": 2 * (args.reference_spp // 2),
        "diffusion_spp": 2 * (args.diffusion_spp // 2),
        "tolerance": args.tolerance,
        "walks": args.walks,
        "margin": args.margin,
        "advice": json.loads(stdout),
        "advise_cpu_s": advise_cpu,
        "definitions": {
            "bias": "mean(img) / mean(ref) - 1 over the region's pixels and channels",
            "bias_inner": "(mean(img) - mean(ref)) / (mean(ref) - mean(surface)): relative to the light "
                          "coming out of the object (surface: the media made opaque absorbers)",
            "advisor": "the model's channel-weighted RMS error with the sign of the sum of its channel errors",
            "ratio": "advisor / bias",
        },
        "runs": {},
    }
    size = (args.width, args.height)
    runs = summary["runs"]
    half = args.reference_spp // 2
    for key, seed in (("reference_a", 101), ("reference_b", 202)):
        render(args.exe, scene, "volpath", half, seed, size, os.path.join(out_dir, f"{stem}_{key}.exr"),
               args.threads, old, runs, key)
    surface = surface_scene(scene, out_dir, stem)
    render(args.exe, surface, "volpath", args.surface_spp, 303, size, os.path.join(out_dir, f"{stem}_surface.exr"),
           args.threads, old, runs, "surface")
    for i, model in enumerate(m for m in args.models.split(",") if m):
        if model not in MODELS:
            raise SystemExit(f"--models: unknown {model!r}; known: {', '.join(MODELS)}")
        for key, seed in ((f"{model}_a", 404 + i), (f"{model}_b", 505 + i)):
            render(args.exe, scene, model, args.diffusion_spp // 2, seed, size,
                   os.path.join(out_dir, f"{stem}_{key}.exr"), args.threads, old, runs, key)
    summary["machine_load_average_at_end"] = list(os.getloadavg())
    analyse(summary)
    with open(summary_path, "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")
    print_table(summary)
    log(f"summary: {rel(summary_path)}")


if __name__ == "__main__":
    main()
