#!/usr/bin/env python3
"""High-precision Lorenz-Mie reference values for a homogeneous sphere.

This script is an independent reference generator for microscatter's Rust Mie
code.  It uses nothing but Python 3.11 and mpmath (optionally with gmpy2 as
mpmath's backend, for speed only) and writes tests/data/mie_reference.json
(next to this file).

What it computes
    For each case (relative refractive index m, size parameter x) it computes,
    with at least 40 correct significant digits (working precision 50 decimal
    digits plus guard digits, more for large x):
      Q_ext, Q_sca, Q_abs = Q_ext - Q_sca, Q_back, the asymmetry parameter g,
      the amplitude functions S1(theta), S2(theta) at a list of angles, and
      the number of series terms used.
    Every number is written as the correctly rounded IEEE double, printed with
    17 significant digits, so a correct decimal-to-double parser recovers
    exactly the nearest double.  The inputs m and x are themselves doubles and
    the series is evaluated at exactly those binary values.

Conventions (Bohren & Huffman 1983, "Absorption and Scattering of Light by
Small Particles", chapter 4)
    * m = n + i k relative to the host medium, k >= 0 absorbs; time dependence
      exp(-i w t).  Codes using m = n - i k (Wiscombe's MIEV0, miepython)
      produce amplitudes that are the complex conjugates of these.
    * a_n = (m psi_n(mx) psi_n'(x) - psi_n(x) psi_n'(mx))
            / (m psi_n(mx) xi_n'(x) - xi_n(x) psi_n'(mx)),
      b_n = (psi_n(mx) psi_n'(x) - m psi_n(x) psi_n'(mx))
            / (psi_n(mx) xi_n'(x) - m xi_n(x) psi_n'(mx)),
      psi_n(r) = r j_n(r), chi_n(r) = -r y_n(r), xi_n = psi_n - i chi_n,
      evaluated in the equivalent logarithmic-derivative form (B&H eq. 4.88)
      with D_n(mx) = psi_n'(mx)/psi_n(mx).
    * Q_ext = 2/x^2 sum (2n+1) Re(a_n + b_n)
      Q_sca = 2/x^2 sum (2n+1) (|a_n|^2 + |b_n|^2)
      Q_back = |sum (2n+1) (-1)^n (a_n - b_n)|^2 / x^2   (= 4 |S1(180)|^2 / x^2)
      g Q_sca = 4/x^2 [ sum n(n+2)/(n+1) Re(a_n a*_{n+1} + b_n b*_{n+1})
                        + sum (2n+1)/(n(n+1)) Re(a_n b*_n) ]
    * S1 = sum (2n+1)/(n(n+1)) (a_n pi_n + b_n tau_n),
      S2 = sum (2n+1)/(n(n+1)) (a_n tau_n + b_n pi_n), unnormalised, so that
      S1(0) = S2(0) = sum (2n+1)/2 (a_n + b_n) and Re S(0) = x^2 Q_ext / 4.
      Angles are in degrees; mu = cos(theta) is formed at working precision
      (mpmath.cospi) from the angle's double value, so 0, 90 and 180 degrees
      give mu = 1, 0, -1 exactly.

Method
    * chi_n(x): upward recurrence (dominant solution, stable).
    * psi_n(x): Miller's downward recurrence started where chi_N^2 exceeds
      max chi_n^2 (n <= n_max) by 10^(working digits + 5), so the admixture of
      chi is negligible, normalised with the Wronskian
      psi_n chi_{n-1} - psi_{n-1} chi_n = -1.
    * D_n(mx): downward recurrence D_{n-1} = n/z - 1/(D_n + n/z) from
      n_start = max(n_max, |mx|) + 2 M, M = 60 + 10 |mx|^(1/3); a second run
      from max(n_max, |mx|) + M must agree with it at every n <= n_max to
      within 10^-(working digits - 8), otherwise M is doubled.
    * pi_n, tau_n: upward recurrence (B&H eq. 4.47).
    * Terms: the series is cut at n_max, the last n with
      |a_n| + |b_n| >= 10^-(50+15) max_k(|a_k| + |b_k|); at least six
      further computed terms must lie below that threshold.  (The cut is
      relative and 10 digits tighter than 10^-(dps+5) so that quantities that
      are small compared with the largest term, such as g ~ x^2 or S2(90 deg)
      for tiny spheres, still get >= 40 digits.)
    * Working precision: 50 + 30 + 3 log10(max(n_max, |mx|)) decimal digits,
      plus -log10|m - 1| when m is close to 1 (cancellation in a_n, b_n).

Checks (results are stored in the JSON under "self_checks")
    * a_n, b_n against direct evaluation of the Riccati-Bessel form with
      mpmath.besselj / bessely of half-integer order: every order for eleven
      cases with x <= 50, spot orders (1, 2, n/4, n/2, 3n/4, x, n-20, n) for
      five cases with x = 1000 and 10000;
    * Q_sca and g against Gauss-Legendre quadrature of |S1|^2 + |S2|^2
      (and mu times it) over mu = cos(theta), for three cases;
    * Q_ext = Q_sca for real m, and Re S(0) = x^2 Q_ext / 4;
    * published values (Bohren & Huffman appendix A, Wiscombe 1979 MIEV0 test
      cases, Du 2004 table 1, ...): per case under "published_check".
    * the x = 1e6 cases (top of the toolkit's stated range, about 1e6
      orders) are computed twice, the second time with 15 more working
      digits (hence later psi and D starting points) and a series cut 10
      digits tighter; the agreement per quantity, whether the stored doubles
      are identical, and the digits lost to cancellation in the Q_back sum
      are stored under "precision_recheck".  The first run's values are
      written.
    Running with --verify recomputes every case with 25 more working digits
    (hence also later recurrence starting points) and a series cut 20 digits
    tighter, and reports the number of significant digits on which the two
    runs agree (not written to the JSON).

How to run
    pip install mpmath          # only dependency; tested with mpmath 1.3.0
    pip install gmpy2           # optional, strongly advised: mpmath then uses
                                # GMP integers (tested with gmpy2 2.3.2).
                                # The results are identical either way
                                # (mpmath rounds correctly in both backends);
                                # only the run time differs.
    python3 tests/data/mie_reference.py            # writes mie_reference.json
    python3 tests/data/mie_reference.py --jobs 2   # worker processes (default 2)
    python3 tests/data/mie_reference.py --verify   # precision self-test only
    python3 tests/data/mie_reference.py --only NAME_SUBSTRING --stdout
    Progress goes to stderr.  Output is deterministic: rerunning regenerates
    the file byte for byte.
    Run time with gmpy2 on 2 cores: 6 to 9 minutes, almost all of it the
    two x = 1e6 cases, which run side by side, one per worker (each 2.5 to 4
    minutes per run, two runs each, up to 3.4 GB of memory per worker); the
    other 108 cases take about 20 s and the self checks about 30 s more.
    Without gmpy2 (pure-Python mpmath backend) the arithmetic is about 1.6
    times slower (measured on an x = 1e5 case), so expect about 10 to 15
    minutes.
"""

import argparse
import json
import math
import multiprocessing
import os
import sys
import time

import mpmath
from mpmath import mp, mpc, mpf

OUT_DPS = 50  # nominal precision of the reference values, decimal digits
TERM_DIGITS = OUT_DPS + 15  # series cut: terms below 10^-TERM_DIGITS (relative)
HERE = os.path.dirname(os.path.abspath(__file__))
OUT_PATH = os.path.join(HERE, "mie_reference.json")

STD_ANGLES = [0, 1, 5, 10, 30, 45, 60, 90, 120, 150, 170, 179, 180]
# Cases with x >= RECHECK_MIN_X (the x = 1e6 cases) are computed a second
# time with RECHECK_EXTRA_DIGITS more working digits (hence also later
# recurrence starting points) and a series cut RECHECK_EXTRA_TERMS digits
# tighter; the agreement is written to self_checks.precision_recheck.
RECHECK_MIN_X = 1e6
RECHECK_EXTRA_DIGITS = 15
RECHECK_EXTRA_TERMS = 10
EXTRA_LARGE_ANGLES = [0.1, 0.5, 179.5]


# ---------------------------------------------------------------------------
# Core series
# ---------------------------------------------------------------------------


def _log10_abs(v):
    """log10 |v| for mpf/mpc v (-inf for 0), as a Python float."""
    a = abs(v)
    if a == 0:
        return -math.inf
    return float(mpmath.log10(a))


def working_digits(m, x, n_hint):
    """Working precision (decimal digits) for a case."""
    size = max(n_hint, abs(complex(m)) * x, 10.0)
    guard = 30 + 3 * math.log10(size)
    dm = abs(complex(m) - 1)
    if 0 < dm < 0.1:
        guard += -math.log10(dm)
    return int(math.ceil(OUT_DPS + guard))


def _chi_upward(x, n_to, chi=None):
    """chi_n(x), n = 0..n_to, by upward recurrence (extends list chi)."""
    if chi is None:
        chi = [mpmath.cos(x), mpmath.cos(x) / x + mpmath.sin(x)]
    while len(chi) <= n_to:
        n = len(chi) - 1
        chi.append((2 * n + 1) / x * chi[n] - chi[n - 1])
    return chi


def _psi_downward(x, n_need, chi):
    """psi_n(x) for n = 0..n_need by Miller's downward recurrence.

    The start N is chosen with chi_N^2 >= max(1, max_{n<=n_need} chi_n^2) *
    10^(dps+5): the computed sequence is psi + c chi with
    |c| ~ |psi_N / chi_N| ~ x / ((2N+1) chi_N^2), so the relative error
    |c chi_n / psi_n| at n <= n_need is below 10^-(dps+5).  chi is extended
    as needed.  Normalised with the Wronskian psi_1 chi_0 - psi_0 chi_1 = -1.
    """
    big = max([mpf(1)] + [c * c for c in chi[: n_need + 1]])
    target = big * mpf(10) ** (mp.dps + 5)
    N = max(n_need + 2, int(float(x)) + 2)
    _chi_upward(x, N, chi)
    while chi[N] ** 2 < target:
        N += 1
        _chi_upward(x, N, chi)
    p = [mpf(0)] * (N + 2)
    p[N] = mpf(1)
    for n in range(N, 0, -1):
        p[n - 1] = (2 * n + 1) / x * p[n] - p[n + 1]
    s = -1 / (p[1] * chi[0] - p[0] * chi[1])
    return [s * p[n] for n in range(n_need + 1)], N


def _d_downward(z, n_start, n_keep):
    """D_n(z) for n = 0..n_keep by downward recurrence from D_{n_start} = 0."""
    d = mpc(0)
    out = [None] * (n_keep + 1)
    for n in range(n_start, 0, -1):
        nz = n / z
        d_new = nz - 1 / (d + nz)  # D_{n-1}
        d = d_new
        if n - 1 <= n_keep:
            out[n - 1] = d
    return out


def log_derivative(z, n_keep):
    """D_n(z), n = 0..n_keep, with a verified-negligible start error."""
    base = max(n_keep, int(math.ceil(abs(complex(z)))))
    margin = int(60 + 10 * abs(complex(z)) ** (1.0 / 3.0))
    tol = mpf(10) ** (-(mp.dps - 8))
    prev = None  # (start, D) of the last main run: after a doubling of M
    # it is exactly the new check run, so it is reused rather than redone.
    while True:
        main = _d_downward(z, base + 2 * margin, n_keep)
        if prev is not None and prev[0] == base + margin:
            check = prev[1]
        else:
            check = _d_downward(z, base + margin, n_keep)
        prev = (base + 2 * margin, main)
        worst = mpf(0)
        for n in range(1, n_keep + 1):
            den = abs(main[n])
            diff = abs(main[n] - check[n])
            if den > 0:
                diff = diff / den
            if diff > worst:
                worst = diff
        if worst <= tol:
            return main, base + 2 * margin, worst
        margin *= 2


def _n_estimate(x, term_digits):
    """First n beyond which psi_n/chi_n is negligible, from chi alone."""
    chi = _chi_upward(x, 2)
    xf = float(x)
    lim = mpf(10) ** (-(term_digits + 4))
    pref = min(mpf(1), x / (3 * chi[1] ** 2))
    n = 1
    while True:
        if n > xf:
            proxy = x / ((2 * n + 1) * chi[n] ** 2)
            if proxy < lim * pref:
                return n, chi
        n += 1
        _chi_upward(x, n, chi)


def mie_coefficients(m, x, term_digits=TERM_DIGITS):
    """Return (a, b, n_terms, info); a[n], b[n] for n = 1..n_terms (a[0] unused).

    Must be called inside a context with the desired working precision.
    """
    z = m * x
    n_est, chi = _n_estimate(x, term_digits)
    n_try = n_est + 8
    thr = mpf(10) ** (-term_digits)
    while True:
        _chi_upward(x, n_try, chi)
        psi, n_psi = _psi_downward(x, n_try, chi)
        D, n_d, d_err = log_derivative(z, n_try)
        a = [mpc(0)] * (n_try + 1)
        b = [mpc(0)] * (n_try + 1)
        for n in range(1, n_try + 1):
            xi_n = mpc(psi[n], -chi[n])
            xi_m = mpc(psi[n - 1], -chi[n - 1])
            nx = n / x
            da = D[n] / m + nx
            db = m * D[n] + nx
            a[n] = (da * psi[n] - psi[n - 1]) / (da * xi_n - xi_m)
            b[n] = (db * psi[n] - psi[n - 1]) / (db * xi_n - xi_m)
        mags = [abs(a[n]) + abs(b[n]) for n in range(n_try + 1)]
        big = max(mags[1:])
        cut = big * thr
        n_terms = 1
        for n in range(1, n_try + 1):
            if mags[n] >= cut:
                n_terms = n
        if n_try - n_terms >= 6:
            info = {
                "n_psi_start": n_psi,
                "n_d_start": n_d,
                "d_start_check": float(d_err),
                "largest_dropped_rel": float(max(mags[n_terms + 1:]) / big),
            }
            return a[: n_terms + 1], b[: n_terms + 1], n_terms, info
        n_try = int(n_try * 1.25) + 20


def efficiencies(a, b, x):
    n_terms = len(a) - 1
    sext = mpf(0)
    ssca = mpf(0)
    sback = mpc(0)
    sg = mpf(0)
    for n in range(1, n_terms + 1):
        an, bn = a[n], b[n]
        c = 2 * n + 1
        sext += c * (an.real + bn.real)
        ssca += c * (an.real ** 2 + an.imag ** 2 + bn.real ** 2 + bn.imag ** 2)
        sign = 1 if n % 2 == 0 else -1
        sback += (c * sign) * (an - bn)
        sg += mpf(c) / (n * (n + 1)) * (an.real * bn.real + an.imag * bn.imag)
        if n < n_terms:
            a1, b1 = a[n + 1], b[n + 1]
            sg += mpf(n * (n + 2)) / (n + 1) * (
                an.real * a1.real + an.imag * a1.imag
                + bn.real * b1.real + bn.imag * b1.imag)
    x2 = x * x
    qext = 2 * sext / x2
    qsca = 2 * ssca / x2
    qback = abs(sback) ** 2 / x2
    g = 4 * sg / (x2 * qsca)
    return qext, qsca, qback, g


def amplitudes_mu(a, b, mu):
    """S1, S2 at mu = cos(theta) (mpf), B&H units."""
    n_terms = len(a) - 1
    s1 = mpc(0)
    s2 = mpc(0)
    if mu == 1 or mu == -1:
        for n in range(1, n_terms + 1):
            c = mpf(2 * n + 1) / 2
            if mu == 1:
                s1 += c * (a[n] + b[n])
            else:
                sign = 1 if n % 2 == 0 else -1
                s1 += (c * sign) * (b[n] - a[n])
        return s1, (s1 if mu == 1 else -s1)
    pi_prev = mpf(0)  # pi_0
    pi_n = mpf(1)  # pi_1
    for n in range(1, n_terms + 1):
        if n > 1:
            pi_new = ((2 * n - 1) * mu * pi_n - n * pi_prev) / (n - 1)
            pi_prev, pi_n = pi_n, pi_new
        tau_n = n * mu * pi_n - (n + 1) * pi_prev
        c = mpf(2 * n + 1) / (n * (n + 1))
        an, bn = a[n], b[n]
        s1 += c * (an * pi_n + bn * tau_n)
        s2 += c * (an * tau_n + bn * pi_n)
    return s1, s2


def mu_of_degrees(deg):
    return mpmath.cospi(mpf(deg) / 180)


# ---------------------------------------------------------------------------
# Output helpers
# ---------------------------------------------------------------------------


def to_double(v):
    """Correctly rounded (nearest, ties to even) double of an mpf."""
    v = mpf(v)
    t = mpmath.libmp.mpf_pos(v._mpf_, 53, "n")
    return mpmath.libmp.to_float(t, strict=True)


def fmt_float(f):
    """17 significant digits, JSON-compatible."""
    if f == 0:
        return "0.0"
    s = "%.17g" % f
    if "." not in s and "e" not in s and "n" not in s:
        s += ".0"
    return s


class Raw(str):
    """A pre-formatted JSON number."""


def dumps(obj, indent=0):
    """Small deterministic JSON writer that keeps 17-digit floats."""
    sp = "  " * indent
    if isinstance(obj, Raw):
        return str(obj)
    if isinstance(obj, bool) or obj is None:
        return json.dumps(obj)
    if isinstance(obj, float):
        return fmt_float(obj)
    if isinstance(obj, int):
        return str(obj)
    if isinstance(obj, str):
        return json.dumps(obj)
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [sp + "  " + json.dumps(k) + ": " + dumps(v, indent + 1)
                 for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + sp + "}"
    if isinstance(obj, (list, tuple)):
        if all(isinstance(v, (float, int, Raw)) and not isinstance(v, bool)
               for v in obj):
            return "[" + ", ".join(dumps(v) for v in obj) + "]"
        if not obj:
            return "[]"
        items = [sp + "  " + dumps(v, indent + 1) for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + sp + "]"
    raise TypeError(type(obj))


def input_float(v):
    """Inputs (m, x, angles) are written as the shortest round-trip repr."""
    r = repr(float(v))
    return Raw(r)


# ---------------------------------------------------------------------------
# Published values
# ---------------------------------------------------------------------------

CITE_WISCOMBE = (
    "W. J. Wiscombe, 'Mie scattering calculations: advances in technique and "
    "fast, vector-speed computer codes', NCAR/TN-140+STR (1979, rev. 1996), "
    "MIEV0 test case {case}; values as tabulated in the MIEV0 test driver "
    "MVTstNew.f (TestQE, TestQS, TestGQ = g*Q_sca), quoted from a MATLAB "
    "port (mieQvalsTest.m) found with the code search tool")
CITE_WISCOMBE_BACK = (
    "Wiscombe (1979) MIEV0 test case {case}: backscatter amplitude S1(180 deg) "
    "as quoted in S. Prahl's Mie code tests (mie_test CWEB, 'Test "
    "Backscattering'); quoted as Re^2 and Im^2, so only |Re|, |Im| compared")
CITE_WISCOMBE_BACK_SIGNED = (
    "Wiscombe (1979) MIEV0 test case {case}: S1(180 deg) = {val} as quoted in "
    "miepython tests/test_nojit.py (test_05_wiscombe_non_absorbing); "
    "Wiscombe's m = n - ik convention, so compared with conj(S1)")
CITE_WISCOMBE_ANG = (
    "Wiscombe (1979) MIEV0 test case 14 (m = 1.5 - 1i, x = 1): S1, S2 at "
    "theta = 0, 30, ..., 180 deg as quoted in S. Prahl's Mie tests ('Sixth "
    "Mie Test -- Wiscombe') and miepython tests/test_nojit.py "
    "(test_12_scatter_function); m = n - ik convention, compared with conj(S)")
CITE_DU = (
    "H. Du, 'Mie-scattering calculation', Appl. Opt. 43, 1951-1956 (2004), "
    "table 1, case ({case}); values as quoted in scattnlay "
    "tests/test_bulk_sphere.cc")
CITE_BH = (
    "C. F. Bohren and D. R. Huffman, 'Absorption and Scattering of Light by "
    "Small Particles' (Wiley 1983), appendix A, BHMIE sample output for "
    "m = 1.55, radius 0.525 um, wavelength 0.6328 um; Q values as quoted in "
    "miepython tests/test_nojit.py (test_03_bh_dielectric)")
CITE_BH_TABLE = (
    "Bohren & Huffman (1983) appendix A, BHMIE sample output table (S11 "
    "normalised to 1 at 0 deg, POL = -S12/S11, S33/S11, S34/S11, every 9 "
    "deg), as quoted in miepython tests/test_nojit.py "
    "(test_mie_phase_matrix_bohren)")
CITE_MIEPYTHON_G = (
    "miepython tests/test_nojit.py (test_03_bh_dielectric); g is not printed "
    "by BHMIE, so this is miepython's own double-precision value")
CITE_MIEPYTHON = (
    "miepython (S. Prahl) tests/test_nojit.py ({test}): values computed by "
    "miepython in double precision, not a literature table")

# Wiscombe MVTstNew.f: case -> (qext, qsca, gqsc); m in m = n - ik.
WISCOMBE = {
    5: ("7.417859E-06", "7.417859E-06", "1.074279E-08"),
    6: ("8.033542E-06", "8.033542E-06", "1.211000E-08"),
    7: ("2.232265E+00", "2.232265E+00", "2.001164E+00"),
    8: ("1.997908E+00", "1.997908E+00", "1.688121E+00"),
    9: ("9.395198E-02", "9.392330E-02", "1.733048E-02"),
    10: ("2.101321E+00", "2.096594E+00", "1.821854E+00"),
    11: ("2.004089E+00", "1.723857E+00", "1.564987E+00"),
    12: ("1.014910E-01", "1.131687E-05", "5.558541E-09"),
    13: ("1.033467E-01", "1.216311E-05", "6.193255E-09"),
    14: ("2.336321E+00", "6.634538E-01", "1.274736E-01"),
    15: ("2.097502E+00", "1.283697E+00", "1.091466E+00"),
    16: ("2.004368E+00", "1.236574E+00", "1.046525E+00"),
    17: ("2.532993E+00", "2.049405E+00", "-2.267961E-01"),
    18: ("2.071124E+00", "1.836785E+00", "1.021648E+00"),
    19: ("2.005914E+00", "1.795393E+00", "9.842238E-01"),
}
# Du (2004) table 1: case letter -> (qext, qsca)
DU = {
    "a": ("7.417859e-06", "7.417859e-06"),
    "b": ("8.033538e-06", "8.033538e-06"),
    "c": ("2.232265", "2.232265"),
    "d": ("1.997908", "1.997908"),
    "e": ("2.101321", "2.096594"),
    "f": ("2.004089", "1.723857"),
    "g": ("0.10149104", "1.131687e-05"),
    "h": ("0.1033467", "1.216311e-05"),
    "i": ("2.097502", "1.283697"),
    "j": ("2.004368", "1.236574"),
    "k": ("2.532993", "2.049405"),
    "l": ("2.071124", "1.836785"),
    "m": ("2.005914", "1.795393"),
}
# Wiscombe S1(180) in m = n - ik convention; (re, im) strings, signed
WISCOMBE_BACK_SIGNED = {
    5: ("1.81756E-08", "-1.64810E-04"),
    6: ("2.04875E-08", "-1.74965E-04"),
    7: ("-1.07857E+00", "-3.60881E-02"),
    8: ("1.70578E+01", "4.84251E+02"),
}
# Wiscombe S1(180), magnitudes of (re, im) only
WISCOMBE_BACK_ABS = {
    9: ("2.24362E-02", "1.43711E-01"),
    10: ("5.65921E+01", "4.65097E+01"),
    12: ("7.66140E-05", "8.33814E-05"),
    13: ("8.08721E-05", "8.80098E-05"),
    14: ("3.48844E-01", "1.46829E-01"),
    15: ("2.02936E+01", "4.38444E+00"),
}
# Wiscombe case 14 (m = 1.5 - i, x = 1): angle -> (S1 re, im, S2 re, im)
WISCOMBE_ANG = {
    0: ("5.84080E-01", "1.90515E-01", "5.84080E-01", "1.90515E-01"),
    30: ("5.65702E-01", "1.87200E-01", "5.00161E-01", "1.45611E-01"),
    60: ("5.17525E-01", "1.78443E-01", "2.87964E-01", "4.10540E-02"),
    90: ("4.56340E-01", "1.67167E-01", "3.62285E-02", "-6.18265E-02"),
    120: ("4.00212E-01", "1.56643E-01", "-1.74875E-01", "-1.22959E-01"),
    150: ("3.62157E-01", "1.49391E-01", "-3.05682E-01", "-1.43846E-01"),
    180: ("3.48844E-01", "1.46829E-01", "-3.48844E-01", "-1.46829E-01"),
}
# Bohren & Huffman appendix A table: angle, S11/S11(0), POL, S33/S11, S34/S11
BH_TABLE = [
    (0, "0.100000E+01", "0.000000E+00", "0.100000E+01", "0.000000E+00"),
    (9, "0.785390E+00", "-0.459811E-02", "0.999400E+00", "0.343261E-01"),
    (18, "0.356897E+00", "-0.458541E-01", "0.986022E+00", "0.160184E+00"),
    (27, "0.766119E-01", "-0.364744E+00", "0.843603E+00", "0.394076E+00"),
    (36, "0.355355E-01", "-0.534997E+00", "0.686967E+00", "-0.491787E+00"),
    (45, "0.701845E-01", "0.959953E-02", "0.959825E+00", "-0.280434E+00"),
    (54, "0.574313E-01", "0.477927E-01", "0.985371E+00", "0.163584E+00"),
    (63, "0.219660E-01", "-0.440604E+00", "0.648043E+00", "0.621216E+00"),
    (72, "0.125959E-01", "-0.831996E+00", "0.203255E+00", "-0.516208E+00"),
    (81, "0.173750E-01", "0.341670E-01", "0.795354E+00", "-0.605182E+00"),
    (90, "0.124601E-01", "0.230462E+00", "0.937497E+00", "0.260742E+00"),
    (99, "0.679093E-02", "-0.713472E+00", "-0.717397E-02", "0.700647E+00"),
    (108, "0.954239E-02", "-0.756255E+00", "-0.394748E-01", "-0.653085E+00"),
    (117, "0.863419E-02", "-0.281215E+00", "0.536251E+00", "-0.795835E+00"),
    (126, "0.227421E-02", "-0.239612E+00", "0.967602E+00", "0.795798E-01"),
    (135, "0.543998E-02", "-0.850804E+00", "0.187531E+00", "-0.490882E+00"),
    (144, "0.160243E-01", "-0.706334E+00", "0.495254E+00", "-0.505781E+00"),
    (153, "0.188852E-01", "-0.891081E+00", "0.453277E+00", "-0.226817E-01"),
    (162, "0.195254E-01", "-0.783319E+00", "-0.391613E+00", "0.482752E+00"),
    (171, "0.301676E-01", "-0.196194E+00", "-0.962069E+00", "0.189556E+00"),
    (180, "0.383189E-01", "0.000000E+00", "-0.100000E+01", "0.000000E+00"),
]


def sig_digits(text):
    """Number of significant digits in a printed decimal."""
    mant = text.lower().split("e")[0].lstrip("+-")
    digits = mant.replace(".", "").lstrip("0")
    if not digits:  # a printed zero: count the digits after the point
        return max(1, len(mant.split(".")[-1]) if "." in mant else 1)
    return len(digits)


def compare(quantity, published_text, computed, citation):
    """One published_check entry."""
    pub = mpf(published_text)
    nd = sig_digits(published_text)
    if pub != 0:
        e = int(mpmath.floor(mpmath.log10(abs(pub))))
        ulp = mpf(10) ** (e - nd + 1)
    else:  # e.g. '0.000000E+00': absolute, last printed place
        mant = published_text.lower().split("e")
        exp = int(mant[1]) if len(mant) > 1 else 0
        places = len(mant[0].split(".")[-1]) if "." in mant[0] else 0
        ulp = mpf(10) ** (exp - places)
    diff_units = (computed - pub) / ulp
    rel = abs(computed - pub) / abs(pub) if pub != 0 else abs(computed - pub)
    return {
        "quantity": quantity,
        "published": published_text,
        "computed": to_double(computed),
        "diff_in_last_published_digit": round(float(diff_units), 3),
        "rel_diff": float("%.3g" % float(rel)),
        "agrees_to_published_digits": bool(abs(diff_units) <= mpf("0.5")),
        "citation": citation,
    }


# ---------------------------------------------------------------------------
# Case list
# ---------------------------------------------------------------------------


def fmt_num(v):
    r = repr(float(v))
    if r.endswith(".0"):
        r = r[:-2]
    return r


def m_name(mre, mim):
    s = fmt_num(mre)
    if mim:
        s += "+" + fmt_num(mim) + "i"
    return s


def build_cases():
    cases = []

    def add(name, source, regime, mre, mim, x, angles=None, pub=None,
            s_angles="std"):
        if angles is None:
            if s_angles == "edges":
                angles = [0, 180]
            else:
                angles = list(STD_ANGLES)
                if x >= 1000:
                    angles = sorted(set(angles) | set(EXTRA_LARGE_ANGLES))
        cases.append({
            "name": name, "source": source, "regime": regime,
            "m": (float(mre), float(mim)), "x": float(x),
            "angles": angles, "pub": pub or {},
        })

    # Bohren & Huffman appendix A example.  x = 2 pi 0.525 / 0.6328 rounded
    # to the nearest double (the book prints x = 5.213).
    with mp.workdps(60):
        x_bh = to_double(2 * mp.pi * mpf("0.525") / mpf("0.6328"))
    bh_angles = sorted(set(range(0, 181, 9)) | set(STD_ANGLES))
    add("bohren_huffman_appendix_a", "Bohren & Huffman (1983) appendix A "
        "(BHMIE example: m = 1.55, radius 0.525 um, wavelength 0.6328 um, "
        "x = 2 pi 0.525/0.6328)", "nonabsorbing", 1.55, 0.0, x_bh,
        angles=bh_angles, pub={"bh": True})
    add("bohren_huffman_x5.213", "Bohren & Huffman (1983) appendix A "
        "example with the printed rounded size parameter x = 5.213",
        "nonabsorbing", 1.55, 0.0, 5.213)

    # Wiscombe 1979 MIEV0 test cases and Du 2004 table 1.
    wd = [
        (0.75, 0.0, 0.099, "small", 5, "a"),
        (0.75, 0.0, 0.101, "small", 6, "b"),
        (0.75, 0.0, 10, "below_one", 7, "c"),
        (0.75, 0.0, 100, "below_one", None, None),
        (0.75, 0.0, 1000, "large", 8, "d"),
        (0.75, 0.0, 10000, "large", None, None),
        (1.33, 1e-5, 1, "absorbing", 9, None),
        (1.33, 1e-5, 100, "absorbing", 10, "e"),
        (1.33, 1e-5, 1000, "large", None, None),
        (1.33, 1e-5, 10000, "large", 11, "f"),
        (1.5, 1.0, 0.055, "small", 12, "g"),
        (1.5, 1.0, 0.056, "small", 13, "h"),
        (1.5, 1.0, 1, "absorbing", 14, None),
        (1.5, 1.0, 100, "absorbing", 15, "i"),
        (1.5, 1.0, 1000, "large", None, None),
        (1.5, 1.0, 10000, "large", 16, "j"),
        (10.0, 10.0, 1, "strong_absorption", 17, "k"),
        (10.0, 10.0, 100, "strong_absorption", 18, "l"),
        (10.0, 10.0, 1000, "large", None, None),
        (10.0, 10.0, 10000, "large", 19, "m"),
    ]
    for mre, mim, x, regime, wcase, dcase in wd:
        parts = []
        if wcase:
            parts.append("Wiscombe 1979 MIEV0 test case %d" % wcase)
        if dcase:
            parts.append("Du 2004 table 1 case (%s)" % dcase)
        if not parts:
            parts.append("Wiscombe 1979 / Du 2004 test index, size not in "
                         "their tables")
        name = "wiscombe_du_m%s_x%s" % (m_name(mre, mim), fmt_num(x))
        add(name, "; ".join(parts), regime, mre, mim, x,
            pub={"wiscombe": wcase, "du": dcase})
    for x in (10, 1000):
        add("benchmark_m1.5+0.01i_x%s" % fmt_num(x),
            "microscatter benchmark index m = 1.5 + 0.01i",
            "large" if x >= 1000 else "absorbing", 1.5, 0.01, x)

    # Extra cases with many-digit values from miepython's tests.
    add("miepython_bh_absorbing_m1.55+0.1i", "Bohren & Huffman geometry with "
        "m = 1.55 + 0.1i (miepython test_04_non_dielectric)", "absorbing",
        1.55, 0.1, x_bh, pub={"miepython04": True})
    add("miepython_m1.5+0.5i_x2.5", "m = 1.5 + 0.5i, x = 2.5 (miepython "
        "test_09_single_nonmagnetic)", "absorbing", 1.5, 0.5, 2.5,
        pub={"miepython09": True})

    # Small / Rayleigh regime.
    for mre, mim in ((1.5, 0.0), (1.5, 0.01), (1.33, 1e-8), (10.0, 10.0),
                     (0.1, 3.0)):
        for x in (1e-6, 1e-4, 1e-3, 1e-2, 0.05, 0.1):
            add("small_m%s_x%s" % (m_name(mre, mim), fmt_num(x)),
                "Rayleigh-regime grid", "small", mre, mim, x)
    # m near 1.
    for mre, mim in ((1.0001, 0.0), (1.0, 1e-6), (1.000001, 1e-7),
                     (1.01, 0.0)):
        for x in (0.5, 10, 200):
            add("near_one_m%s_x%s" % (m_name(mre, mim), fmt_num(x)),
                "m close to 1 grid", "near_one", mre, mim, x)
    # m within 1e-8 ... 1e-12 of 1: every coefficient is proportional to m - 1, so
    # these test that no relative precision is lost to it.
    for mre, mim in ((1.00000001, 0.0), (1.0000000001, 0.0), (1.000000000001, 0.0),
                     (1.0, 1e-9), (1.000000001, 1e-10)):
        for x in (0.5, 10, 1000):
            add("near_one_m%s_x%s" % (m_name(mre, mim), fmt_num(x)),
                "m within 1e-8 of 1", "near_one", mre, mim, x)
    # m near 1 with x at zeros of psi_1(x) = sin x / x - cos x (tan x = x): where
    # R_1(x) has a pole, so a near-one method that divides by psi_n(x) fails.
    for mre, mim, x in ((1.0005, 0.0, 4.493409457909064), (1.0, 1e-9, 4.493409457909064),
                        (1.0000001, 0.0, 7.72525183693771), (1.0, 1e-7, 10.904121659428899)):
        add("near_one_m%s_x%s_psi1_zero" % (m_name(mre, mim), fmt_num(x)),
            "m near 1 at a zero of psi_1(x)", "near_one", mre, mim, x)
    # m below 1.
    for mre, mim in ((0.01, 0.0), (0.01, 0.5), (0.5, 0.0), (0.9, 0.0),
                     (0.75, 0.2)):
        for x in (0.3, 5, 50, 500):
            add("below_one_m%s_x%s" % (m_name(mre, mim), fmt_num(x)),
                "Re m < 1 grid", "below_one", mre, mim, x)
    # Strong absorption.
    for mre, mim in ((2.0, 10.0), (1.5, 5.0), (10.0, 10.0), (0.2, 10.0)):
        for x in (0.5, 5, 50, 500):
            add("strong_m%s_x%s" % (m_name(mre, mim), fmt_num(x)),
                "strong absorption grid", "strong_absorption", mre, mim, x)
    # Larger x: Q's, g, Q_back and S at 0 and 180 degrees only.  The
    # x = 1e6 cases (the top of the toolkit's stated range) are computed a
    # second time with more working digits (see PRECISION_RECHECK).
    for mre, mim in ((1.5, 0.01), (1.33, 0.0)):
        for x in (3e4, 1e5, 1e6):
            add("large_m%s_x%s" % (m_name(mre, mim), fmt_num(x)),
                "large size parameter" if x < 1e6 else
                "large size parameter, top of the stated range x <= 1e6",
                "large", mre, mim, x, s_angles="edges")
    return cases


# ---------------------------------------------------------------------------
# Per-case work
# ---------------------------------------------------------------------------


def compute(mre, mim, x, angles, extra_digits=0, extra_terms=0):
    """Compute one case; returns dict of mp values (at working precision)."""
    m_c = complex(mre, mim)
    n_hint = x + 4.05 * x ** (1.0 / 3.0) + 2
    wp = working_digits(m_c, x, n_hint) + extra_digits
    while True:
        with mp.workdps(wp):
            xm = mpf(x)
            mm = mpc(mpf(mre), mpf(mim))
            a, b, n_terms, info = mie_coefficients(
                mm, xm, TERM_DIGITS + extra_terms)
            # The precision rule depends on n_terms; if the series turned
            # out longer than the hint, redo with the larger precision.
            need = working_digits(m_c, x, n_terms) + extra_digits
            if need <= wp:
                qext, qsca, qback, g = efficiencies(a, b, xm)
                s = [amplitudes_mu(a, b, mu_of_degrees(deg)) for deg in angles]
                return {"wp": wp, "a": a, "b": b, "n_terms": n_terms,
                        "info": info, "qext": qext, "qsca": qsca,
                        "qback": qback, "g": g, "s": s}
        wp = need


def published_checks(case, r):
    """Build the published_check list for a case (may be empty)."""
    pub = case["pub"]
    out = []
    qext, qsca, g = r["qext"], r["qsca"], r["g"]
    angles = case["angles"]

    def s_at(deg):
        return r["s"][angles.index(deg)]

    w = pub.get("wiscombe")
    if w:
        qe, qs, gq = WISCOMBE[w]
        cite = CITE_WISCOMBE.format(case=w)
        out.append(compare("qext", qe, qext, cite))
        out.append(compare("qsca", qs, qsca, cite))
        out.append(compare("g*qsca", gq, g * qsca, cite))
        s1b = mpmath.conj(s_at(180)[0])
        if w in WISCOMBE_BACK_SIGNED:
            re_t, im_t = WISCOMBE_BACK_SIGNED[w]
            cite = CITE_WISCOMBE_BACK_SIGNED.format(
                case=w, val="%s %s i" % (re_t, im_t))
            out.append(compare("conj(s1[180]).re", re_t, s1b.real, cite))
            out.append(compare("conj(s1[180]).im", im_t, s1b.imag, cite))
        if w in WISCOMBE_BACK_ABS:
            re_t, im_t = WISCOMBE_BACK_ABS[w]
            cite = CITE_WISCOMBE_BACK.format(case=w)
            out.append(compare("|s1[180].re|", re_t, abs(s1b.real), cite))
            out.append(compare("|s1[180].im|", im_t, abs(s1b.imag), cite))
        if w == 14:
            for deg, vals in WISCOMBE_ANG.items():
                s1, s2 = s_at(deg)
                s1, s2 = mpmath.conj(s1), mpmath.conj(s2)
                for q, t, v in (("re", vals[0], s1.real),
                                ("im", vals[1], s1.imag)):
                    out.append(compare("conj(s1[%d]).%s" % (deg, q), t, v,
                                       CITE_WISCOMBE_ANG))
                for q, t, v in (("re", vals[2], s2.real),
                                ("im", vals[3], s2.imag)):
                    out.append(compare("conj(s2[%d]).%s" % (deg, q), t, v,
                                       CITE_WISCOMBE_ANG))
    d = pub.get("du")
    if d:
        qe, qs = DU[d]
        cite = CITE_DU.format(case=d)
        out.append(compare("qext", qe, qext, cite))
        out.append(compare("qsca", qs, qsca, cite))
    if pub.get("bh"):
        out.append(compare("qext", "3.10543", qext, CITE_BH))
        out.append(compare("qsca", "3.10543", qsca, CITE_BH))
        out.append(compare("qback", "2.92534", r["qback"], CITE_BH))
        out.append(compare("g", "0.63314", g, CITE_MIEPYTHON_G))
        s11_0 = None
        for deg, t11, tpol, t33, t34 in BH_TABLE:
            s1, s2 = s_at(deg)
            a1 = abs(s1) ** 2
            a2 = abs(s2) ** 2
            s11 = (a1 + a2) / 2
            s12 = (a2 - a1) / 2
            cross = s2 * mpmath.conj(s1)
            s33 = cross.real
            s34 = cross.imag
            if s11_0 is None:
                s11_0 = s11
            out.append(compare("s11/s11(0)[%d]" % deg, t11, s11 / s11_0,
                               CITE_BH_TABLE))
            out.append(compare("pol[%d]" % deg, tpol, -s12 / s11,
                               CITE_BH_TABLE))
            out.append(compare("s33/s11[%d]" % deg, t33, s33 / s11,
                               CITE_BH_TABLE))
            out.append(compare("s34/s11[%d]" % deg, t34, s34 / s11,
                               CITE_BH_TABLE))
    if pub.get("miepython04"):
        cite = CITE_MIEPYTHON.format(test="test_04_non_dielectric")
        out.append(compare("qext", "2.86165188243", qext, cite))
        out.append(compare("qsca", "1.66424911991", qsca, cite))
        out.append(compare("qback", "0.20599534080", r["qback"], cite))
        out.append(compare("g", "0.80128972639", g, cite))
    if pub.get("miepython09"):
        cite = CITE_MIEPYTHON.format(test="test_09_single_nonmagnetic")
        out.append(compare("qext", "2.562873497454734", qext, cite))
        out.append(compare("qsca", "1.097071819088392", qsca, cite))
        out.append(compare("qback", "0.123586468179818", r["qback"], cite))
        out.append(compare("g", "0.748905978948507", g, cite))
    return out


def run_case(case):
    t0 = time.time()
    mre, mim = case["m"]
    x = case["x"]
    r = compute(mre, mim, x, case["angles"])
    recheck = None
    if x >= RECHECK_MIN_X:
        recheck = precision_recheck(case, r)
    with mp.workdps(r["wp"]):
        qabs = r["qext"] - r["qsca"]
        real_m = (mim == 0)
        rel_ext_sca = abs(qabs) / r["qext"]
        out = {
            "name": case["name"],
            "source": case["source"],
            "regime": case["regime"],
            "m": [input_float(mre), input_float(mim)],
            "x": input_float(x),
            "n_terms": r["n_terms"],
            "qext": to_double(r["qext"]),
            "qsca": to_double(r["qsca"]),
            # For real m, Q_ext = Q_sca exactly (Re a_n = |a_n|^2); the
            # computed difference is rounding noise ~10^-wp and is written 0.
            "qabs": 0.0 if real_m else to_double(qabs),
            "qback": to_double(r["qback"]),
            "g": to_double(r["g"]),
            "angles_deg": [input_float(v) for v in case["angles"]],
            "s1": [[to_double(s1.real), to_double(s1.imag)]
                   for s1, _ in r["s"]],
            "s2": [[to_double(s2.real), to_double(s2.imag)]
                   for _, s2 in r["s"]],
        }
        pc = published_checks(case, r)
        if pc:
            out["published_check"] = pc
        diag = {
            "working_digits": r["wp"],
            "n_psi_start": r["info"]["n_psi_start"],
            "n_d_start": r["info"]["n_d_start"],
            "real_m_ext_minus_sca_rel": float(rel_ext_sca) if real_m else None,
            "s0_check_rel": float(abs(r["s"][0][0].real - r["qext"] * mpf(x) ** 2 / 4)
                                  / (r["qext"] * mpf(x) ** 2 / 4))
            if case["angles"][0] == 0 else None,
            "recheck": recheck,
        }
    return case["name"], out, diag, time.time() - t0


def _agree_digits(u, v):
    """Significant digits on which u and v (mpf/mpc) agree, relative to v."""
    if u == v:
        return 99.0
    return float(-mpmath.log10(abs(u - v) / abs(v)))


def precision_recheck(case, r1):
    """Recompute a case with more digits and compare with the run r1.

    Drops r1's coefficient lists (only the summed results are needed
    afterwards) so that both runs are never held in memory at once.
    """
    mre, mim = case["m"]
    x = case["x"]
    a, b = r1.pop("a"), r1.pop("b")
    with mp.workdps(r1["wp"]):
        # Cancellation in Q_back: sum |terms| against |sum| = x sqrt(Q_back).
        tot = mpf(0)
        for n in range(1, len(a)):
            tot += (2 * n + 1) * abs(a[n] - b[n])
        back_cancel = float(mpmath.log10(tot / (mpf(x) * mpmath.sqrt(r1["qback"]))))
    del a, b
    r2 = compute(mre, mim, x, case["angles"],
                 extra_digits=RECHECK_EXTRA_DIGITS,
                 extra_terms=RECHECK_EXTRA_TERMS)
    r2.pop("a")
    r2.pop("b")
    with mp.workdps(r2["wp"]):
        q = {k: (r1[k], r2[k]) for k in ("qext", "qsca", "qback", "g")}
        if mim != 0:
            q["qabs"] = (r1["qext"] - r1["qsca"], r2["qext"] - r2["qsca"])
        for i, deg in enumerate(case["angles"]):
            for j, sname in enumerate(("s1", "s2")):
                q["%s[%s]" % (sname, fmt_num(deg))] = (r1["s"][i][j],
                                                      r2["s"][i][j])
        digits = {k: round(_agree_digits(u, v), 1) for k, (u, v) in q.items()}
        same_doubles = True
        for u, v in q.values():
            for cu, cv in ((mpmath.re(u), mpmath.re(v)),
                           (mpmath.im(u), mpmath.im(v))):
                if to_double(cu) != to_double(cv):
                    same_doubles = False
    return {
        "name": case["name"],
        "m": [input_float(mre), input_float(mim)], "x": input_float(x),
        "working_digits": [r1["wp"], r2["wp"]],
        "term_cut_digits": [TERM_DIGITS, TERM_DIGITS + RECHECK_EXTRA_TERMS],
        "n_terms": [r1["n_terms"], r2["n_terms"]],
        "n_psi_start": [r1["info"]["n_psi_start"], r2["info"]["n_psi_start"]],
        "n_d_start": [r1["info"]["n_d_start"], r2["info"]["n_d_start"]],
        "qback_cancellation_digits": round(back_cancel, 1),
        "min_agreeing_digits": min(digits.values()),
        "agreeing_digits": digits,
        "same_doubles": same_doubles,
    }


# ---------------------------------------------------------------------------
# Self checks
# ---------------------------------------------------------------------------


def ab_direct(m, x, n):
    """a_n, b_n from mpmath besselj/bessely of half-integer order."""
    z = m * x
    kw = {"maxprec": 400000, "maxterms": 10 ** 7}

    def psi(nn, r):
        return (mpmath.sqrt(mp.pi * r / 2)
                * mpmath.besselj(nn + mpf(1) / 2, r, **kw))

    def chi(nn, r):
        return (-mpmath.sqrt(mp.pi * r / 2)
                * mpmath.bessely(nn + mpf(1) / 2, r, **kw))

    px, px1 = psi(n, x), psi(n - 1, x)
    cx, cx1 = chi(n, x), chi(n - 1, x)
    pz, pz1 = psi(n, z), psi(n - 1, z)
    dpx = px1 - n * px / x  # psi_n' = psi_{n-1} - n psi_n / r
    dpz = pz1 - n * pz / z
    xi = mpc(px, -cx)
    dxi = mpc(px1, -cx1) - n * xi / x
    a = (m * pz * dpx - px * dpz) / (m * pz * dxi - xi * dpz)
    b = (pz * dpx - m * px * dpz) / (pz * dxi - m * xi * dpz)
    return a, b


# (m re, m im, x, orders): orders None = every n used; otherwise spot
# checks at fractions of n_terms (for the large cases).
BESSEL_CHECKS = [
    (1.5, 0.0, 0.1, None), (1.33, 1e-8, 1.0, None), (1.5, 1.0, 1.0, None),
    (10.0, 10.0, 1.0, None), (0.75, 0.2, 5.0, None), (1.55, 0.0, 5.213, None),
    (1.5, 0.01, 10.0, None), (0.1, 3.0, 0.05, None), (1.0001, 0.0, 0.5, None),
    (1e-2, 0.5, 50.0, None), (0.2, 10.0, 50.0, None),
    (0.75, 0.0, 1000.0, "spot"), (1.5, 1.0, 1000.0, "spot"),
    (10.0, 10.0, 1000.0, "spot"), (1.5, 0.01, 1000.0, "spot"),
    (1.33, 1e-5, 10000.0, "spot"),
]


def check_bessel():
    out = []
    for mre, mim, x, orders in BESSEL_CHECKS:
        r = compute(mre, mim, x, [])
        nt = r["n_terms"]
        if orders is None:
            ns = list(range(1, nt + 1))
        else:
            ns = sorted({1, 2, nt // 4, nt // 2, (3 * nt) // 4,
                         int(x), nt - 20, nt})
        with mp.workdps(r["wp"] + 20):
            mm = mpc(mpf(mre), mpf(mim))
            xm = mpf(x)
            worst = mpf(0)
            for n in ns:
                ad, bd = ab_direct(mm, xm, n)
                for v, d in ((r["a"][n], ad), (r["b"][n], bd)):
                    e = abs(v - d) / abs(d)
                    worst = max(worst, e)
        out.append({
            "m": [input_float(mre), input_float(mim)], "x": input_float(x),
            "n_terms": nt,
            "orders_checked": "all" if orders is None else ns,
            "max_rel_diff_an_bn": float("%.3g" % float(worst)),
        })
        print("  bessel check m=%s x=%s: max rel diff %.2e" %
              (complex(mre, mim), x, float(worst)), file=sys.stderr)
    return out


def check_quadrature():
    cases = [(1.55, 0.0, 5.213), (1.5, 1.0, 1.0), (1.5, 0.01, 10.0)]
    out = []
    for mre, mim, x in cases:
        r = compute(mre, mim, x, [])
        a, b = r["a"], r["b"]
        with mp.workdps(r["wp"]):
            xm = mpf(x)

            def f(mu):
                s1, s2 = amplitudes_mu(a, b, mu)
                return abs(s1) ** 2 + abs(s2) ** 2

            # The integrand is a polynomial in mu of degree 2 n_terms, so
            # Gauss-Legendre is exact once it has n_terms + 1 nodes.
            i0 = mp.quad(f, [-1, 1], method="gauss-legendre")
            i1 = mp.quad(lambda mu: mu * f(mu), [-1, 1],
                         method="gauss-legendre")
            qsca_q = i0 / xm ** 2
            g_q = i1 / i0
            e_q = abs(qsca_q - r["qsca"]) / r["qsca"]
            e_g = abs(g_q - r["g"]) / abs(r["g"])
        out.append({
            "m": [input_float(mre), input_float(mim)], "x": input_float(x),
            "qsca_series": to_double(r["qsca"]),
            "qsca_quadrature": to_double(qsca_q),
            "qsca_rel_diff": float("%.3g" % float(e_q)),
            "g_series": to_double(r["g"]), "g_quadrature": to_double(g_q),
            "g_rel_diff": float("%.3g" % float(e_g)),
        })
        print("  quadrature check m=%s x=%s: qsca %.2e g %.2e" %
              (complex(mre, mim), x, float(e_q), float(e_g)), file=sys.stderr)
    return out


def verify_case(case):
    """Recompute a case with 25 more digits and 20 more digits of series
    truncation; return the number of digits on which the runs agree."""
    mre, mim = case["m"]
    x = case["x"]
    r1 = compute(mre, mim, x, case["angles"])
    r2 = compute(mre, mim, x, case["angles"], extra_digits=25, extra_terms=20)
    with mp.workdps(r2["wp"]):
        pairs = [(r1[k], r2[k]) for k in ("qext", "qsca", "qback", "g")]
        if mim != 0:
            pairs.append((r1["qext"] - r1["qsca"], r2["qext"] - r2["qsca"]))
        for (s1a, s2a), (s1b, s2b) in zip(r1["s"], r2["s"]):
            pairs += [(s1a, s1b), (s2a, s2b)]
        worst = mpf(0)
        for u, v in pairs:
            if v == 0:
                continue
            worst = max(worst, abs(u - v) / abs(v))
        digits = float(-mpmath.log10(worst)) if worst > 0 else 99.0
    return case["name"], digits, r1["n_terms"], r2["n_terms"]


# ---------------------------------------------------------------------------
# Main
# ---------------------------------------------------------------------------


def cost_estimate(case):
    x = case["x"]
    mre, mim = case["m"]
    n = x + 4 * x ** (1 / 3) + 10
    nz = abs(complex(mre, mim)) * x
    cost = (3 * n + max(n, nz)) * (1 + 0.1 * len(case["angles"]))
    return 2 * cost if x >= RECHECK_MIN_X else cost


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", default=None,
                    help="only cases whose name contains this string")
    ap.add_argument("--stdout", action="store_true",
                    help="write JSON to stdout instead of the file")
    ap.add_argument("--verify", action="store_true",
                    help="recompute every case at higher precision and "
                    "report agreeing digits (does not write JSON)")
    ap.add_argument("--no-checks", action="store_true",
                    help="skip the Bessel / quadrature self checks")
    args = ap.parse_args()

    cases = build_cases()
    if args.only:
        cases = [c for c in cases if args.only in c["name"]]
    order = sorted(range(len(cases)), key=lambda i: -cost_estimate(cases[i]))
    t0 = time.time()
    pool = multiprocessing.Pool(args.jobs) if args.jobs > 1 else None
    imap = pool.imap_unordered if pool else map

    if args.verify:
        worst = 99.0
        for k, (name, digits, n1, n2) in enumerate(
                imap(verify_case, [cases[i] for i in order])):
            worst = min(worst, digits)
            print("[%3d/%d %6.0fs] %-45s agree %.1f digits (n %d/%d)" %
                  (k + 1, len(cases), time.time() - t0, name, digits, n1, n2),
                  file=sys.stderr)
        print("minimum agreement: %.1f digits over %d cases" %
              (worst, len(cases)))
        return

    results = {}
    rechecks = {}
    worst_real = 0.0
    worst_s0 = 0.0
    for k, (name, out, diag, dt) in enumerate(
            imap(run_case, [cases[i] for i in order])):
        results[name] = out
        bad = ""
        pc = out.get("published_check", [])
        nbad = sum(1 for e in pc if not e["agrees_to_published_digits"])
        if pc:
            bad = " published %d/%d agree" % (len(pc) - nbad, len(pc))
        print("[%3d/%d %6.0fs] %-45s n=%-6d wp=%d %.1fs%s" %
              (k + 1, len(cases), time.time() - t0, name, out["n_terms"],
               diag["working_digits"], dt, bad), file=sys.stderr)
        if diag["recheck"] is not None:
            rc = diag["recheck"]
            rechecks[name] = rc
            print("      recheck with +%d digits: agree to %.1f digits "
                  "(doubles %s); Q_back cancels %.1f digits" %
                  (RECHECK_EXTRA_DIGITS, rc["min_agreeing_digits"],
                   "identical" if rc["same_doubles"] else "DIFFER",
                   rc["qback_cancellation_digits"]), file=sys.stderr)
            if rc["min_agreeing_digits"] < OUT_DPS - 10:
                raise SystemExit("precision recheck failed for %s" % name)
        if diag["real_m_ext_minus_sca_rel"] is not None:
            worst_real = max(worst_real, diag["real_m_ext_minus_sca_rel"])
            if diag["real_m_ext_minus_sca_rel"] > 1e-60:
                raise SystemExit("Q_ext != Q_sca for real m in %s" % name)
        if diag["s0_check_rel"] is not None:
            worst_s0 = max(worst_s0, diag["s0_check_rel"])
        if diag["s0_check_rel"] is not None and diag["s0_check_rel"] > 1e-60:
            raise SystemExit("Re S(0) != x^2 Q_ext/4 in %s" % name)
    if pool:
        pool.close()
        pool.join()

    doc = {
        "generator": "tests/data/mie_reference.py",
        "generated_with": "mpmath %s, %d digits" % (mpmath.__version__,
                                                    OUT_DPS),
        "convention": "m = n + i k, k >= 0 absorbs; S in Bohren & Huffman "
                      "units",
        "notes": "exp(-i w t) time dependence; S1(0) = S2(0) = sum (2n+1)/2 "
                 "(a_n + b_n), Re S(0) = x^2 qext / 4; qback = |sum (2n+1) "
                 "(-1)^n (a_n - b_n)|^2 / x^2; qabs = qext - qsca (exactly 0 "
                 "for real m); angles in degrees; every number is the "
                 "correctly rounded double of a value computed with >= 50 "
                 "working digits (>= 40 correct), printed with 17 "
                 "significant digits; m and x are exact doubles and the "
                 "series is evaluated at exactly those values; n_terms is "
                 "the number of (a_n, b_n) pairs summed.",
        "cases": [results[c["name"]] for c in cases],
    }
    if not args.no_checks and not args.only:
        print("self checks ...", file=sys.stderr)
        doc["self_checks"] = {
            "real_m_qext_equals_qsca": {
                "what": "max over the real-m cases of |Q_ext - Q_sca| / Q_ext "
                        "as computed (the file stores qabs = 0 for them)",
                "max_rel": float("%.3g" % worst_real),
            },
            "forward_optical_theorem": {
                "what": "max over cases with angle 0 of |Re S(0) - x^2 "
                        "Q_ext / 4| / (x^2 Q_ext / 4)",
                "max_rel": float("%.3g" % worst_s0),
            },
            "bessel_direct": {
                "what": "max relative difference of a_n, b_n between the "
                        "recurrences and direct evaluation of the Riccati-"
                        "Bessel form with mpmath besselj/bessely of half-"
                        "integer order (20 more digits), over every n used "
                        "or, for x >= 1000, over the orders listed",
                "cases": check_bessel(),
            },
            "quadrature": {
                "what": "Q_sca = (1/x^2) int_{-1}^{1} (|S1|^2 + |S2|^2) dmu "
                        "and g = int mu (...) dmu / int (...) dmu by "
                        "Gauss-Legendre quadrature (mpmath.quad), compared "
                        "with the series",
                "cases": check_quadrature(),
            },
            "precision_recheck": {
                "what": "cases with x >= %g computed twice, the second time "
                        "with %d more working digits (so also later psi and "
                        "D starting points) and a series cut %d digits "
                        "tighter: significant digits on which the two runs "
                        "agree, per quantity (qabs = qext - qsca; s1[deg], "
                        "s2[deg] as complex numbers), and whether every "
                        "stored double is the same; qback_cancellation_"
                        "digits = log10(sum (2n+1)|a_n - b_n| / (x sqrt("
                        "Q_back))), the digits lost to cancellation in the "
                        "backscattering sum" % (RECHECK_MIN_X,
                                                RECHECK_EXTRA_DIGITS,
                                                RECHECK_EXTRA_TERMS),
                "cases": [rechecks[c["name"]] for c in cases
                          if c["name"] in rechecks],
            },
        }
    text = dumps(doc) + "\n"
    if args.stdout:
        sys.stdout.write(text)
    else:
        with open(OUT_PATH, "w", encoding="ascii", newline="\n") as fh:
            fh.write(text)
        print("wrote %s (%d bytes, %d cases) in %.0f s" %
              (OUT_PATH, len(text), len(cases), time.time() - t0),
              file=sys.stderr)


if __name__ == "__main__":
    main()
