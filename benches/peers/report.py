#!/usr/bin/env python3
"""Merge the peers' timings (peers.py) with microscatter's (`microscatter bench mie --json`),
print a Markdown table and write results/<stamp>.{md,json} and results/latest.{md,json}.

Standard library only: it runs with any python3.

    report.py --peers PEERS.json [--ours OURS.json | --ours-error MESSAGE] [--out-dir DIR]

If OURS.json is missing, empty, not JSON or has no "workloads" object, the microscatter
column is "n/a" and the reason is printed (to stderr and under the table).
"""

import argparse
import json
import math
import os
import sys
import time

ROWS = ("q_x10", "q_x1e3", "q_x1e5", "s_1000_x1e3", "spheres_10k", "spheres_10k_parallel")
ROW_TEXT = {
    "q_x10": "Q_ext, Q_sca, Q_back, g at x = 10",
    "q_x1e3": "Q_ext, Q_sca, Q_back, g at x = 1000",
    "q_x1e5": "Q_ext, Q_sca, Q_back, g at x = 1e5",
    "s_1000_x1e3": "S1, S2 at 1000 angles, x = 1000",
    "spheres_10k": "Q_ext, Q_sca, g of 10,000 spheres, x in [1, 100] (per set)",
    "spheres_10k_parallel": "spheres_10k on all cores (per set)",
}
PEERS = (("scatrs", "scatrs"), ("miepython", "miepython+numba"))


def fmt_time(s):
    if s is None or not isinstance(s, (int, float)) or not math.isfinite(s) or s <= 0:
        return "n/a"
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s / 1e-9:.3g} ns"


def seconds(workloads, name):
    w = (workloads or {}).get(name)
    if isinstance(w, dict):
        s = w.get("seconds")
        if isinstance(s, (int, float)) and math.isfinite(s) and s > 0:
            return float(s)
    return None


def load_ours(path, error):
    """Return (ours_json_or_None, error_message_or_None)."""
    if error:
        return None, error
    if not path:
        return None, "no microscatter result given"
    try:
        with open(path) as f:
            text = f.read()
    except OSError as e:
        return None, f"cannot read {path}: {e}"
    if not text.strip():
        return None, "`microscatter bench mie --json` printed nothing"
    try:
        ours = json.loads(text)
    except json.JSONDecodeError as e:
        return None, f"`microscatter bench mie --json` did not print JSON ({e})"
    if not isinstance(ours, dict) or not isinstance(ours.get("workloads"), dict):
        return None, 'the JSON of `microscatter bench mie --json` has no "workloads" object'
    return ours, None


def build_table(peers, ours):
    ow = ours["workloads"] if ours else {}
    lines = [
        "| workload | microscatter | scatrs | miepython+numba | ratio (fastest peer / ours) |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for row in ROWS:
        ours_s = seconds(ow, row)
        cells = [fmt_time(ours_s)]
        best = None
        for key, label in PEERS:
            s = seconds(peers.get(key, {}).get("workloads"), row)
            cells.append(fmt_time(s))
            if s is not None and (best is None or s < best[0]):
                best = (s, label)
        if best is not None and ours_s is not None:
            ratio = f"{best[0] / ours_s:.2f}× (vs {best[1]})"
        else:
            ratio = "n/a"
        lines.append(f"| {row} | " + " | ".join(cells) + f" | {ratio} |")
    return "\n".join(lines)


def values_table(peers, ours):
    cols = [(label, peers.get(key, {}).get("values", {})) for key, label in PEERS]
    if ours and isinstance(ours.get("values"), dict):
        cols.insert(0, ("microscatter", ours["values"]))
    head = "| x | quantity | " + " | ".join(c[0] for c in cols) + " |"
    lines = [head, "| --- | --- |" + " ---: |" * len(cols)]
    for key, x in (("x10", "10"), ("x1e3", "1000"), ("x1e5", "1e5")):
        for q in ("q_ext", "q_sca", "q_abs", "q_back", "g"):
            cells = []
            for _, vals in cols:
                v = (vals.get(key) or {}).get(q)
                cells.append(f"{v:.12g}" if isinstance(v, (int, float)) else "n/a")
            lines.append(f"| {x} | {q} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def build_markdown(merged, ours_error):
    peers = merged["peers"]
    ours = merged.get("microscatter")
    m = merged.get("machine", {})
    out = [
        "# Mie speed: microscatter vs scatrs vs miepython+numba",
        "",
        f"Run {merged['timestamp_utc']} on {m.get('cpu_model', '?')} "
        f"({m.get('cpu_count', '?')} cores), Python {m.get('python', '?')}; "
        f"scatrs {peers.get('scatrs', {}).get('version', 'n/a')}, "
        f"miepython {peers.get('miepython', {}).get('version', 'n/a')} with numba "
        f"{peers.get('miepython', {}).get('numba_version', 'n/a')}. "
        f"m = 1.5 + 0.01i. Seconds per call: median of {merged['settings']['repeats']} "
        f"measurement(s) of >= {merged['settings']['min_time_per_measurement_s']} s each, "
        "after a warm-up; peers single-threaded except spheres_10k_parallel.",
        "",
        build_table(peers, ours),
        "",
    ]
    if ours_error:
        out += [f"**microscatter: n/a** — {ours_error.strip().rstrip('.')}.", ""]
    other = m.get("other_processes_busy_cores")
    if isinstance(other, (int, float)):
        out += [f"While the peers ran, other processes kept {other:.2f} cores busy on average"
                + (" — they competed for the CPU: treat these numbers as noisy and rerun on a "
                   "quiet machine." if other > 0.1 else " (quiet machine)."), ""]
    out += ["## Entry points", ""]
    for key, label in PEERS:
        for row, w in peers.get(key, {}).get("workloads", {}).items():
            out.append(f"- {label} `{row}`: {w.get('entry_point', '?')}")
    if ours:
        for row, w in ours["workloads"].items():
            desc = isinstance(w, dict) and (w.get("entry_point") or w.get("what"))
            if desc:
                out.append(f"- microscatter `{row}`: {desc}")
    probes = [(label, peers.get(key, {}).get("call_overhead")) for key, label in PEERS]
    probes = [(label, p) for label, p in probes if isinstance(p, dict)]
    if probes:
        out += ["", "Fixed cost of one call, probed at x = 0.2 (a handful of terms): " + "; ".join(
            f"{label} {fmt_time(p.get('seconds'))} (`{p.get('entry_point', '?')}`)"
            for label, p in probes) + ". It is most of the q_x10 time."]
    out += ["", "## Sign conventions", ""]
    for key, label in PEERS:
        c = peers.get(key, {}).get("convention")
        if c:
            out.append(f"- {label}: " + "; ".join(f"{k}: {v}" for k, v in c.items()))
    out += ["", "## Values (accuracy)", "", values_table(peers, ours), ""]
    ag = merged.get("agreement") or {}
    if ag:
        out += ["Peer agreement, " + ag.get("description", "") + ":", ""]
        for k, v in ag.items():
            if isinstance(v, dict):
                out.append(f"- {k}: " + ", ".join(
                    f"{q} {d:.1e}" for q, d in v.items() if isinstance(d, (int, float))))
        out.append("")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--peers", required=True, help="JSON written by peers.py")
    ap.add_argument("--ours", help="stdout of `microscatter bench mie --json`")
    ap.add_argument("--ours-error", help="why there is no microscatter result")
    ap.add_argument("--out-dir", default=os.path.join(os.path.dirname(__file__), "results"))
    args = ap.parse_args()

    with open(args.peers) as f:
        merged = json.load(f)
    ours, ours_error = load_ours(args.ours, args.ours_error)
    merged["microscatter"] = ours
    if ours_error:
        merged["microscatter_error"] = ours_error
        print(f"report.py: microscatter column is n/a: {ours_error}", file=sys.stderr)

    md = build_markdown(merged, ours_error)
    os.makedirs(args.out_dir, exist_ok=True)
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    for name in (f"{stamp}.md", "latest.md"):
        with open(os.path.join(args.out_dir, name), "w") as f:
            f.write(md)
    for name in (f"{stamp}.json", "latest.json"):
        with open(os.path.join(args.out_dir, name), "w") as f:
            json.dump(merged, f, indent=2)
            f.write("\n")
    print(md)
    print(f"(written to {args.out_dir}/{stamp}.{{md,json}} and latest.{{md,json}})",
          file=sys.stderr)


if __name__ == "__main__":
    main()
