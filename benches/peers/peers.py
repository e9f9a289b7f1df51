#!/usr/bin/env python3
"""Time the peer Mie codes (scatrs, miepython+numba) on microscatter's benchmark workloads.

Prints one JSON document to stdout (progress goes to stderr):

    {"peers": {"scatrs": {"version", "workloads": {name: {"seconds", "entry_point", ...}},
                          "values": {...}, "convention": {...}},
               "miepython": {...}},
     "agreement": {...}, "settings": {...}, "machine": {...}}

"seconds" is the median, over --repeats measurements taken after a warm-up, of the wall time
of one call (of one whole 10,000-sphere set for spheres_10k). Each measurement runs enough
calls back to back to last at least --min-time seconds.

Every workload uses m = 1.5 + 0.01i in the absorbing, Im m >= 0 convention (Bohren & Huffman,
time dependence e^(-i omega t)); the value is converted to each peer's own convention below.
See README.md for what is measured and the caveats.
"""

import os

# Single thread everywhere. These must be set before numpy, numba or scatrs is imported.
THREAD_ENV = {
    "RAYON_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
}
os.environ.update(THREAD_ENV)
# miepython 3.x uses its numba kernels only when this is "1" at import time
# (miepython/_backend.py: USE_JIT = os.environ.get("MIEPYTHON_USE_JIT", "0") == "1").
os.environ["MIEPYTHON_USE_JIT"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ThreadPoolExecutor  # noqa: E402

import numpy as np  # noqa: E402

# The refractive index of every workload, absorbing, in the Im m >= 0 convention.
M_BH = complex(1.5, 0.01)

WORKLOADS = ("q_x10", "q_x1e3", "q_x1e5", "s_1000_x1e3", "spheres_10k")
X_SPHERES = np.linspace(1.0, 100.0, 10_000)  # spheres_10k: x evenly spaced over [1, 100]
MU_1000 = np.linspace(-1.0, 1.0, 1000)  # s_1000_x1e3: cos(theta) evenly spaced in [-1, 1]
VALUE_XS = {"x10": 10.0, "x1e3": 1000.0, "x1e5": 1e5}


def log(*args):
    print(*args, file=sys.stderr, flush=True)


def measure(fn, min_time, repeats):
    """Median seconds per call of fn() after a warm-up; each of `repeats` measurements
    runs `n` calls back to back, n chosen so that one measurement takes >= min_time."""
    fn()  # warm-up: JIT compilation of lazily compiled kernels, caches, page faults
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_time:
            break
        # aim 20% above min_time so that timing noise does not drop a measurement below it
        n = max(n * 2, int(n * 1.2 * min_time / max(dt, 1e-9)) + 1)
    samples, cpu = [], []
    for _ in range(repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        cpu.append((time.process_time() - c0) / dt)
        samples.append(dt / n)
    return {
        "seconds": statistics.median(samples),
        "min_seconds": min(samples),
        "max_seconds": max(samples),
        "iterations_per_measurement": n,
        "repeats": repeats,
        # process CPU time / wall time: ~1.0 means one busy core (a check of single-threadedness)
        "cpu_per_wall": round(statistics.median(cpu), 3),
    }


def rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def cpu_busy_seconds():
    """Seconds of CPU time spent busy by the whole machine so far (from /proc/stat)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    busy = sum(fields[:8]) - idle  # user nice system idle iowait irq softirq steal
    return busy / os.sysconf("SC_CLK_TCK")


def check_absorbing(name, values):
    for key, v in values.items():
        if not v["q_abs"] > 0:
            raise SystemExit(
                f"{name}: Q_abs = {v['q_abs']} <= 0 at {key}: wrong sign of Im m for this peer"
            )


def complex_list(z):
    return [float(np.real(z)), float(np.imag(z))]


# --------------------------------------------------------------------------------------------
# scatrs


def bench_scatrs(args):
    t0 = time.perf_counter()
    import scatrs
    import scatrs.mie as sm
    from scatrs.errors import InvalidInputError

    import_s = time.perf_counter() - t0
    m = M_BH  # scatrs follows Bohren & Huffman: absorbing is Im m >= 0, Im m < 0 is rejected

    # Sign convention check: the other sign must be rejected as a gain medium.
    try:
        sm.efficiencies(10.0, m.conjugate())
        rejects_negative = False
    except InvalidInputError:
        rejects_negative = True

    def q(x, **kw):
        e = sm.efficiencies(x, m, **kw)
        return {
            "q_ext": float(e.q_ext), "q_sca": float(e.q_sca), "q_abs": float(e.q_abs),
            "q_back": float(e.q_back), "g": float(e.g),
        }

    # x = 1e5 is above scatrs' validated domain (x <= 2e4): it raises OutsideValidatedDomainError
    # unless allow_unvalidated=True.
    big = {"allow_unvalidated": True}
    values = {"x10": q(10.0), "x1e3": q(1000.0), "x1e5": q(1e5, **big)}
    check_absorbing("scatrs", values)

    amp = sm.amplitudes(1000.0, m, MU_1000)
    effs = sm.efficiencies(X_SPHERES, m)

    calls = {
        "q_x10": (lambda: sm.efficiencies(10.0, m), "scatrs.mie.efficiencies(10.0, 1.5+0.01j)"),
        "q_x1e3": (lambda: sm.efficiencies(1000.0, m),
                   "scatrs.mie.efficiencies(1000.0, 1.5+0.01j)"),
        "q_x1e5": (lambda: sm.efficiencies(1e5, m, allow_unvalidated=True),
                   "scatrs.mie.efficiencies(1e5, 1.5+0.01j, allow_unvalidated=True)"),
        "s_1000_x1e3": (lambda: sm.amplitudes(1000.0, m, MU_1000),
                        "scatrs.mie.amplitudes(1000.0, 1.5+0.01j, mu) (mu: 1000 float64)"),
        "spheres_10k": (lambda: sm.efficiencies(X_SPHERES, m),
                        "scatrs.mie.efficiencies(x, 1.5+0.01j) with x a float64 array of "
                        "10,000 (vectorised: one call, looped in Rust)"),
    }
    workloads = {}
    for name in args.workloads:
        fn, entry = calls[name]
        log(f"scatrs {name} ...")
        r = measure(fn, args.min_time, args.repeats)
        r["entry_point"] = entry
        r["vectorised"] = True
        workloads[name] = r
        log(f"  {r['seconds']:.3e} s")

    log("scatrs call overhead probe (x = 0.2) ...")
    overhead = measure(lambda: sm.efficiencies(0.2, m), args.min_time, args.repeats)
    overhead["entry_point"] = "scatrs.mie.efficiencies(0.2, 1.5+0.01j) (7 terms)"

    if args.parallel and "spheres_10k" in args.workloads:
        # scatrs.mie.efficiencies runs its elements in turn on one core (with or without
        # RAYON_NUM_THREADS) but releases the GIL, so Python threads over chunks run in parallel.
        # Interleaved chunks (x[0::n], x[1::n], ...) balance the load: the cost per sphere grows
        # with x, so contiguous chunks would leave one thread with most of the work.
        nthreads = os.cpu_count() or 1
        chunks = [np.ascontiguousarray(X_SPHERES[i::nthreads]) for i in range(nthreads)]
        pool = ThreadPoolExecutor(max_workers=nthreads)

        def par():
            list(pool.map(lambda c: sm.efficiencies(c, m), chunks))

        log("scatrs spheres_10k_parallel ...")
        r = measure(par, args.min_time, args.repeats)
        pool.shutdown()
        r["entry_point"] = (
            f"scatrs.mie.efficiencies(chunk, 1.5+0.01j) on {nthreads} Python threads "
            f"(ThreadPoolExecutor, {nthreads} interleaved chunks; the call releases the GIL)"
        )
        r["threads"] = nthreads
        r["vectorised"] = True
        workloads["spheres_10k_parallel"] = r
        log(f"  {r['seconds']:.3e} s")

    return {
        "version": scatrs.__version__,
        "import_seconds": import_s,
        "convention": {
            "absorbing_sign": "Im m >= 0 (Bohren & Huffman, e^(-i omega t))",
            "m_passed": complex_list(m),
            "rejects_im_m_negative": rejects_negative,
            "amplitudes": "S1, S2 of Bohren & Huffman (1983) Eq. 4.74",
            "n_terms": "ceil(x + 6 x^(1/3) + 3)",
            "validated_domain": "x <= 2e4: q_x1e5 needs allow_unvalidated=True",
        },
        "workloads": workloads,
        "call_overhead": overhead,
        "values": values,
        "_arrays": {"s1": amp.s1, "s2": amp.s2, "q_ext": effs.q_ext, "q_sca": effs.q_sca,
                    "g": effs.g},
    }


# --------------------------------------------------------------------------------------------
# miepython


def bench_miepython(args):
    t0 = time.perf_counter()
    import miepython as mp
    import numba

    import_s = time.perf_counter() - t0  # includes numba compiling or loading its cache
    if not mp.USE_JIT:
        raise SystemExit("miepython: MIEPYTHON_USE_JIT=1 did not enable the numba backend")

    # miepython uses m = n - ik: absorbing spheres have Im m < 0. Its efficiencies_mx and
    # S1_S2 silently conjugate an Im m > 0 input, so both signs give the same numbers; we pass
    # its own convention. Its amplitudes are then the complex conjugates of Bohren & Huffman's.
    m = M_BH.conjugate()
    same_both_signs = mp.efficiencies_mx(m, 10.0) == mp.efficiencies_mx(M_BH, 10.0)

    def q(x):
        qext, qsca, qback, g = mp.efficiencies_mx(m, x)
        return {"q_ext": float(qext), "q_sca": float(qsca), "q_abs": float(qext - qsca),
                "q_back": float(qback), "g": float(g)}

    values = {k: q(x) for k, x in VALUE_XS.items()}
    check_absorbing("miepython", values)

    s1, s2 = mp.S1_S2(m, 1000.0, MU_1000, norm="wiscombe")
    qext, qsca, _, g = mp.efficiencies_mx(m, X_SPHERES)

    calls = {
        "q_x10": (lambda: mp.efficiencies_mx(m, 10.0), "miepython.efficiencies_mx(1.5-0.01j, 10.0)"),
        "q_x1e3": (lambda: mp.efficiencies_mx(m, 1000.0),
                   "miepython.efficiencies_mx(1.5-0.01j, 1000.0)"),
        "q_x1e5": (lambda: mp.efficiencies_mx(m, 1e5), "miepython.efficiencies_mx(1.5-0.01j, 1e5)"),
        "s_1000_x1e3": (lambda: mp.S1_S2(m, 1000.0, MU_1000, norm="wiscombe"),
                        "miepython.S1_S2(1.5-0.01j, 1000.0, mu, norm='wiscombe') "
                        "(unnormalized amplitudes; the default norm='albedo' also computes "
                        "the efficiencies)"),
        "spheres_10k": (lambda: mp.efficiencies_mx(m, X_SPHERES),
                        "miepython.efficiencies_mx(1.5-0.01j, x) with x a float64 array of "
                        "10,000 (array API, but internally a Python for-loop calling the "
                        "numba-jitted single_sphere once per sphere)"),
    }
    workloads = {}
    for name in args.workloads:
        fn, entry = calls[name]
        log(f"miepython {name} ...")
        r = measure(fn, args.min_time, args.repeats)
        r["entry_point"] = entry
        r["vectorised"] = name != "spheres_10k"
        workloads[name] = r
        log(f"  {r['seconds']:.3e} s")
    log("miepython call overhead probe (x = 0.2) ...")
    overhead = measure(lambda: mp.efficiencies_mx(m, 0.2), args.min_time, args.repeats)
    overhead["entry_point"] = "miepython.efficiencies_mx(1.5-0.01j, 0.2) (4 terms)"
    if args.parallel and "spheres_10k" in args.workloads:
        workloads["spheres_10k_parallel"] = {
            "seconds": None,
            "entry_point": "none: miepython's numba kernels are compiled without nogil or "
                           "prange and efficiencies_mx loops in Python, so threads do not help",
        }

    return {
        "version": mp.__version__,
        "numba_version": numba.__version__,
        "use_jit": bool(mp.USE_JIT),
        "import_seconds": import_s,
        "convention": {
            "absorbing_sign": "Im m < 0 (m = n - ik, e^(+i omega t))",
            "m_passed": complex_list(m),
            "conjugates_im_m_positive": bool(same_both_signs),
            "amplitudes": "S1_S2(norm='wiscombe') returns conj(S1), conj(S2) of Bohren & Huffman",
            "n_terms": "int(x + 4.05 x^(1/3) + 2) (Wiscombe)",
        },
        "workloads": workloads,
        "call_overhead": overhead,
        "values": values,
        # conjugated to Bohren & Huffman's convention for the comparison with scatrs
        "_arrays": {"s1": np.conjugate(s1), "s2": np.conjugate(s2), "q_ext": qext,
                    "q_sca": qsca, "g": g},
    }


# --------------------------------------------------------------------------------------------


def agreement(peers):
    """Relative differences between the two peers (neither is taken as the reference)."""
    if "scatrs" not in peers or "miepython" not in peers:
        return {}
    a, b = peers["scatrs"], peers["miepython"]
    out = {}
    for key in VALUE_XS:
        out[key] = {q: rel(b["values"][key][q], a["values"][key][q])
                    for q in ("q_ext", "q_sca", "q_abs", "q_back", "g")}
    aa, ba = a["_arrays"], b["_arrays"]
    out["s_1000_x1e3"] = {
        "max_rel_s1": rel(ba["s1"], aa["s1"]),
        "max_rel_s2": rel(ba["s2"], aa["s2"]),
        "note": "miepython amplitudes conjugated to the Bohren & Huffman convention",
    }
    out["spheres_10k"] = {f"max_rel_{q}": rel(ba[q], aa[q]) for q in ("q_ext", "q_sca", "g")}
    out["description"] = "max |miepython - scatrs| / |scatrs| over the elements"
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=int(os.environ.get("PEERS_REPEATS", 7)))
    ap.add_argument("--min-time", type=float,
                    default=float(os.environ.get("PEERS_MIN_TIME", 0.2)),
                    help="seconds that one measurement lasts at least (default 0.2)")
    ap.add_argument("--peers", default="scatrs,miepython")
    ap.add_argument("--workloads", default=",".join(WORKLOADS))
    ap.add_argument("--no-parallel", dest="parallel", action="store_false",
                    help="skip the multi-threaded spheres_10k_parallel measurement")
    args = ap.parse_args()
    args.workloads = [w for w in args.workloads.split(",") if w]
    unknown = set(args.workloads) - set(WORKLOADS)
    if unknown:
        ap.error(f"unknown workloads: {sorted(unknown)}")

    load_before = list(os.getloadavg())
    busy0, wall0, own0 = cpu_busy_seconds(), time.perf_counter(), sum(os.times()[:4])
    benches = {"scatrs": bench_scatrs, "miepython": bench_miepython}
    peers = {}
    for name in args.peers.split(","):
        peers[name] = benches[name](args)

    # S1, S2 at a few angles, Bohren & Huffman convention, for a glance at the amplitudes
    for p in peers.values():
        arr = p["_arrays"]
        p["values"]["s_x1e3"] = {
            f"mu={MU_1000[i]:+.0f}": {"s1": complex_list(arr["s1"][i]),
                                     "s2": complex_list(arr["s2"][i])}
            for i in (0, len(MU_1000) // 2, len(MU_1000) - 1)
        }
        p["values"]["s_x1e3"]["convention"] = "Bohren & Huffman (Im m >= 0)"
    busy1, wall1, own1 = cpu_busy_seconds(), time.perf_counter(), sum(os.times()[:4])
    other_cores = None
    if busy0 is not None and busy1 is not None:
        other_cores = round(max(0.0, (busy1 - busy0) - (own1 - own0)) / (wall1 - wall0), 3)
    result = {
        "peers": peers,
        "agreement": agreement(peers),
        "settings": {
            "m": "1.5 + 0.01i (absorbing, Im m >= 0 convention)",
            "repeats": args.repeats,
            "min_time_per_measurement_s": args.min_time,
            "statistic": "median over repeats of seconds per call, after one warm-up call",
            "thread_env": THREAD_ENV,
            "mu": "numpy.linspace(-1, 1, 1000)",
            "x_spheres": "numpy.linspace(1, 100, 10000)",
        },
        "machine": {
            "cpu_model": cpu_model(),
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "implementation": platform.python_implementation(),
            "platform": platform.platform(),
            "numpy": np.__version__,
            # 1/5/15-minute load averages: other work on the machine distorts the timings
            "load_average": {"before": load_before, "after": list(os.getloadavg())},
            # CPU time that other processes used while the peers ran, in cores (0 = quiet)
            "other_processes_busy_cores": other_cores,
        },
        "timestamp_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    for p in peers.values():
        del p["_arrays"]
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
