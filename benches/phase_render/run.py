#!/usr/bin/env python3
"""How much the rendered image changes when a medium's tabulated Mie phase function is
replaced by Henyey-Greenstein with the same g (per channel).

For each scene: render it as bundled (phase "tabulated") and with every table medium
switched to "hg", same seed and spp, then `microscatter diff` the two (HG against
tabulated) and write the difference picture to plots/:

    python3 benches/phase_render/run.py [--spp-fog 128] [--spp-milk 32] [--out DIR]

Outputs: plots/phase_<scene>_tabulated.png, plots/phase_<scene>_hg.png,
plots/phase_<scene>_difference.png (block luminance (HG - tab) / tab, full colour at
+-10 %, faint where within noise) and out/summary.json with the diff numbers.
Needs only cargo and the repository.
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
SCENES = os.path.join(REPO, "renderer", "scenes")


def absolute_paths(node, base):
    """Rewrite every relative "path" in a scene description to an absolute one."""
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "path" and isinstance(v, str) and not os.path.isabs(v):
                node[k] = os.path.normpath(os.path.join(base, v))
            else:
                absolute_paths(v, base)
    elif isinstance(node, list):
        for v in node:
            absolute_paths(v, base)


def variant(stem, phase, out_dir):
    with open(os.path.join(SCENES, stem + ".json")) as f:
        desc = json.load(f)
    absolute_paths(desc, SCENES)
    for medium in desc.get("media", {}).values():
        if medium.get("type") == "table":
            medium["phase"] = phase
    path = os.path.join(out_dir, f"{stem}_{phase}.json")
    with open(path, "w") as f:
        json.dump(desc, f, indent=1)
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spp-fog", type=int, default=128)
    ap.add_argument("--spp-milk", type=int, default=32)
    ap.add_argument("--out", default=os.path.join(HERE, "out"))
    ap.add_argument("--plots", default=os.path.join(REPO, "plots"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "microscatter-render"], cwd=REPO, check=True)
    exe = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target")), "release", "microscatter")
    jobs = [
        ("cornell_box_fog", args.spp_fog, ["--width", "256", "--height", "256"]),
        ("translucent", args.spp_milk, ["--width", "288", "--height", "180"]),
    ]
    summary = {"generator": "benches/phase_render/run.py", "scenes": {}}
    for stem, spp, size in jobs:
        images = {}
        for phase in ("tabulated", "hg"):
            scene = variant(stem, phase, args.out)
            exr = os.path.join(args.out, f"{stem}_{phase}.exr")
            png = os.path.join(args.plots, f"phase_{stem}_{phase}.png")
            cmd = [exe, "render", scene, "--spp", str(spp), "--seed", "1", "--out", exr, "--png", png,
                   "--force", "--json", "--quiet"] + size
            print(" ".join(os.path.relpath(c, REPO) if os.path.isabs(c) else c for c in cmd), flush=True)
            run = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
            images[phase] = exr
            summary["scenes"].setdefault(stem, {})[phase] = {"seconds": run["seconds"], "spp": spp}
        diff_png = os.path.join(args.plots, f"phase_{stem}_difference.png")
        if os.path.exists(diff_png):
            os.remove(diff_png)  # ours from the last run
        cmd = [exe, "diff", images["hg"], images["tabulated"], "--json", "--png", diff_png, "--png-range", "0.1"]
        report = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
        summary["scenes"][stem]["diff_hg_vs_tabulated"] = report
        for ch in report["channels"]:
            rel = ch["mean_a"] / ch["mean_b"] - 1 if ch["mean_b"] else float("nan")
            print(f"  {stem} {ch['channel']}: mean HG / tabulated - 1 = {rel:+.4f}, "
                  f"block z RMS {ch['z_rms']:.2f}, |z| > 3 in {100 * ch['z_beyond_3']:.1f} % of blocks")
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(f"wrote {os.path.join(args.out, 'summary.json')}")


if __name__ == "__main__":
    sys.exit(main())
