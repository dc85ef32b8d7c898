"""Check and search the default gains beta (and a suggested alpha) of the r-sliding laws.

The paper gives beta only for r = 2, 3, 4 [L01]; this module is how the defaults of
:data:`hosm_core.laws.NESTED_BETA` and :data:`hosm_core.laws.QC_BETA` for r >= 5 were found,
and how they are re-checked.

Test problem
------------
The chain x^(r) = u + d(t), sigma = x (exact under zero-order hold,
:class:`~hosm_core.plants.IntegratorChain`), controlled by
:class:`~hosm_core.controller.SlidingController` from exact derivatives sampled with step
tau, the control applied to the same sample (no extra delay). The disturbances
:data:`DISTURBANCES` are d = a cos(w t) with |d| <= C = 1 (w = 0: the constant d = a).

Why a sphere of initial conditions suffices
-------------------------------------------
The closed loop sigma^(r) in [-C, C] - alpha sign(phi) (or - alpha Psi for the
quasi-continuous law) is invariant under the dilation t -> k t, sigma^(j) -> k^(r-j)
sigma^(j), tau -> k tau, with alpha and C unchanged [L01, L05]. Every nonzero state is the
dilation of a point of the homogeneous unit sphere max_j |x^(j)|^(1/(r-j)) = 1, so
convergence of the inclusion from that sphere, at a given alpha / C, is convergence from
everywhere (the convergence time scales with k). The initial conditions used here are points
of that sphere (:func:`sphere_points`): the 2r points +-e_j and seeded random points of the
box |x^(j)| <= 1 with one coordinate pushed to +-1. A few smooth disturbances only sample the
inclusion: they are evidence, not a proof. alpha is not removable by scaling (the laws are
not invariant under sigma -> mu sigma), so every statement is for a given alpha / C.

Convergence criterion
---------------------
By Theorem 2 of [L01] a converged sampled loop keeps |sigma^(j)| <= a_j alpha tau^(r-j). The
figure used here is the homogeneous error in sampling units,

    h = max_j ( |sigma^(j)| / (alpha tau^(r-j)) )^(1/(r-j)),

which stays O(1) to O(10) in the r-sliding mode whatever tau is, and is about
(size of the state) / tau otherwise (some 200 to 10^4 at tau = 1e-3 from the unit sphere). A
case has converged when h <= :data:`H_CONVERGED` over the whole late window (the last quarter
of the horizon by default); its convergence time is the first time after which h stays at or
below that bound. A case whose h exceeds :data:`DIVERGENCE_FACTOR` times its initial value is
stopped and reported as diverged.

What alpha does
---------------
alpha is not only the margin over the disturbance: the laws are not invariant under a
uniform scaling sigma -> mu sigma, so a given beta converges only in a window of alpha / C.
Too small an alpha cannot hold phi_{r-1} = 0 (the nested r = 5 default diverges at alpha =
30); too large an alpha keeps convergence but coarsens the sampled mode (h grows, and for the
nested law the sup |sigma| settles at a larger multiple of tau^(r-j)). p above 5 hardly
matters (p = 1 diverges for the nested r = 5 default). Convergence from the unit sphere takes
some 15 to 25 s for r = 5 and 30 to 90 s for r = 6..8 at the suggested alpha; the time
scaling lambda of :class:`~hosm_core.controller.SlidingController` (``time_scale``) divides
it by lambda (it applies lambda^r alpha): quasi-continuous r = 5 from e_0, alpha = 50,
10.9 s with lambda = 1 and 5.1 s with lambda = 2.

How the defaults were found (tau = 1e-3 unless said, C = 1)
-----------------------------------------------------------
- Quasi-continuous r = 5: ``--r 5 --law qc --alpha 20 --search``: of 88 candidates, six
  converged in every case at alpha = 20, 60 and 200; the geometric (0.25, 0.5, 1, 2) was
  kept (64/64 cases also at alpha = 10 and 1000). Re-run with the final code as
  ``--r 5 --law qc --alpha 20 --search --keep 3 --n-ics 8``: three confirmed, this one
  among them (32/32 at each alpha, convergence within 20.1 s).
- Nested r = 5: ``--r 5 --law nested --alpha 50 --search --horizon 60``: best
  (0.3331, 0.4504, 1.522, 7.4683), converged at alpha = 50, 150 and 500; its rounding
  (0.3, 0.5, 1.5, 7.5) was checked with ``--beta 0.3,0.5,1.5,7.5 --horizon 60`` at alpha =
  50, 150, 500 (48/48 each) and at 100 and 1000 (96/96 each, 24 ICs), and diverges at 30.
  Re-run as ``--r 5 --law nested --alpha 50 --search --keep 3 --n-ics 8 --horizon 60``
  (the candidates now include the default): the default ranks first.
- Quasi-continuous r = 6, 7, 8: screens of the geometric families b q^(i-1) (5 sphere
  points, d = cos t, ``--b ... --q ...``), then ``--tau 2e-3 --n-ics 8`` at the suggested
  alpha: 32/32 each (horizon 80, 100, 160 s).
- Nested r = 6: a screen around the r = 5 pattern, then ``--r 6 --law nested --tau 2e-3
  --horizon 120 --n-ics 8`` at alpha = 300 and 1000: 32/32 each.
- Nested r = 7: geometric beta (equal ratios; 245 candidates, b = 0.02..1, q = 1.5..6,
  alpha = 300..3e4) never converged: the levels of eq. (3) need ratios
  beta_{i+1}/beta_i that grow with i and alpha >> beta_{r-1}, each level switching fast
  against the one below. Screens with ``--backend native`` of ratios q_1 g^(i-1) (384
  candidates) and of 200 random sequences with growing ratios: 95 converged from e_0 and
  e_6 (d = cos t); 45 of them kept the slopes r - j (three taus) from e_0. The default has
  ratios 1.5, 3, 6, 12, 24 and alpha = 300 beta_6: ``--r 7 --law nested --beta
  0.05,0.075,0.225,1.35,16.2,388.8 --tau 1e-3 --horizon 300 --n-ics 8 --backend native``:
  32/32 at alpha = 8e4 and 1.2e5 (by 164 s), 31/32 at 2e5, 25/32 at 4e5 (d = 1 stays at
  h = 67..105), 0/32 at 4e4 (diverges).
- Nested r = 8: 459 candidates (the same families with seven entries, 240 random growing
  ratios, the r = 7 pattern continued): 6 converged by the h criterion, all at alpha >= 1e6
  and with h_late 31..50; a slope screen of 72 more (three taus, e_0) came within 0.5 of
  8 - j only at alpha >= 6.8e6, where sup |sigma| over the window is 0.5 to 5e5 at
  tau = 4e-3 (the quasi-continuous default: 3e-10). No usable default: r = 8 keeps a
  placeholder, the quasi-continuous law carries it.

References
----------
.. [L01] A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
   finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001. Eq. (3),
   Theorems 1 and 2, the homogeneity and time-scaling remarks.
.. [L05] A. Levant, "Quasi-continuous high-order sliding-mode controllers", IEEE Trans.
   Automat. Contr. 50(11):1812-1816, 2005.
"""
import argparse
import math
import random
import sys
import time

import numpy as np

from hosm_core import laws
from hosm_core.controller import SlidingController
from hosm_core.errors import ParameterError
from hosm_core.plants import IntegratorChain
from hosm_core.validation import as_int, as_positive

#: d(t) = a cos(w t) as (a, w), all with |d| <= C = 1; w = 0 is the constant d = a.
DISTURBANCES = ((1.0, 1.0), (-1.0, 1.0), (1.0, 0.0), (1.0, 4.0))

#: Bound on the homogeneous error h (sampling units) over the late window of a converged case.
H_CONVERGED = 50.0

#: A case is stopped as diverged once h exceeds this factor times its initial value.
DIVERGENCE_FACTOR = 30.0

#: A suggested alpha for the default beta and a disturbance bound C = 1 (scale alpha with C),
#: per law and r: r <= 4 round values that converge with the paper's gains; r >= 5 inside
#: the alpha window where the default converged (module docstring, "How the defaults were
#: found"). Nested r = 8: an untested guess, like its beta.
SUGGESTED_ALPHA = {
    laws.NESTED: {1: 2.0, 2: 5.0, 3: 10.0, 4: 20.0, 5: 100.0, 6: 1000.0, 7: 120000.0,
                  8: 3000.0},
    laws.QUASI_CONTINUOUS: {1: 2.0, 2: 5.0, 3: 10.0, 4: 20.0, 5: 50.0, 6: 100.0, 7: 300.0,
                            8: 1000.0},
}


def suggested_alpha(r, law=laws.NESTED):
    """The alpha of :data:`SUGGESTED_ALPHA` for relative degree ``r`` and ``law`` (C = 1)."""
    return SUGGESTED_ALPHA[laws.check_law(law)][laws.check_order(r)]


def homogeneous_error(sigma, alpha, tau):
    """h = max_j (|sigma^(j)| / (|alpha| tau^(r-j)))^(1/(r-j)), r = len(sigma).

    The homogeneous norm of (sigma, ..., sigma^(r-1)) in units of the sampling step: O(1) to
    O(10) in the sampled r-sliding mode (Theorem 2 of [L01]).
    """
    r = len(sigma)
    a = abs(alpha)
    return max((abs(sigma[j]) / (a * tau ** (r - j))) ** (1.0 / (r - j)) for j in range(r))


def sphere_points(r, n, seed=0):
    """``n`` initial conditions (x, x', ..., x^(r-1)) on the homogeneous unit sphere.

    The first ones are +e_{r-1}, +e_{r-2}, ..., +e_0, then -e_{r-1}, ..., -e_0 (up to 2r of
    them), then seeded random points of the box |x^(j)| <= 1 with one random coordinate set
    to +-1.
    """
    r = laws.check_order(r)
    n = as_int("n_ics", n, 1, 10**6)
    points = []
    for s in (1.0, -1.0):
        for j in reversed(range(r)):
            x = [0.0] * r
            x[j] = s
            points.append(tuple(x))
    points = points[: min(n, 2 * r)]
    rng = random.Random(seed)
    while len(points) < n:
        x = [rng.uniform(-1.0, 1.0) for _ in range(r)]
        x[rng.randrange(r)] = rng.choice((-1.0, 1.0))
        points.append(tuple(x))
    return points


def run_case(r, law, beta, alpha, x0, disturbance=(1.0, 1.0), tau=1e-3, horizon=40.0,
             window=None, p=None, time_scale=1.0, h_converged=H_CONVERGED,
             record_every=10, backend="python"):
    """Simulate one initial condition and return its figures.

    Parameters
    ----------
    r, law, beta, alpha, p, time_scale
        As :class:`~hosm_core.controller.SlidingController` (continuous law, eq. (3) or
        [L05], exact derivatives).
    x0 : sequence of float
        x(0), ..., x^(r-1)(0).
    disturbance : (a, w)
        d(t) = a cos(w t) (w = 0: d = a).
    tau, horizon : float
        Sampling step and simulated time (s).
    window : (t0, t1), optional
        Late window for the figures; default the last quarter of the horizon.
    h_converged : float
        Bound on the homogeneous error over the window (see the module docstring).
    record_every : int
        h is evaluated every this many steps (the sups of ``sup`` at every step).
    backend : {"python", "native"}
        "python": the loop below on :mod:`hosm_core`; "native": the same loop through the
        native HosmController and IntegratorChain FMUs (exact derivatives as inputs,
        ``derivative_source = 1``) under the C master (:mod:`hosm.cmaster`, a POSIX host),
        about 30 times faster and the same doubles (held equal by
        ``tests/test_gain_search_native.py``).

    Returns
    -------
    dict
        ``converged`` (bool), ``diverged`` (bool: stopped early), ``t_converged`` (float or
        None), ``h_late`` (sup of h over the window, inf if diverged), ``sup`` (list of
        sup |sigma^(j)| over the window), ``x0``, ``disturbance``.
    """
    tau = as_positive("tau", tau)
    horizon = as_positive("horizon", horizon)
    controller = SlidingController(r, alpha, law=law, beta=beta, p=p, time_scale=time_scale)
    a, w = disturbance
    plant = IntegratorChain(r, x0, disturbance_amplitude=a, disturbance_frequency=w)
    if window is None:
        window = (0.75 * horizon, horizon)
    t0, t1 = window
    magnitude = abs(alpha) * time_scale ** r  # the applied |u|
    n = round(horizon / tau)
    sigma = plant.sigma()
    h0 = homogeneous_error(sigma, magnitude, tau)
    h_stop = DIVERGENCE_FACTOR * max(h0, h_converged)
    if backend == "native":
        return _native_case(r, law, controller.beta, alpha, x0, plant.x0, disturbance, tau,
                            horizon, n, window, p, time_scale, h_converged, record_every,
                            h_stop, magnitude)
    last_bad = -1.0  # last checked time with h > h_converged
    h_late = 0.0
    sup = [0.0] * r
    diverged = False
    for i in range(n + 1):
        t = i * tau
        in_window = t0 <= t <= t1
        if i % record_every == 0 or i == n:
            h = homogeneous_error(sigma, magnitude, tau)
            if not h <= h_stop:  # also catches NaN
                diverged = True
                break
            if h > h_converged:
                last_bad = t
            if in_window:
                h_late = max(h_late, h)
        if in_window:
            for j in range(r):
                sup[j] = max(sup[j], abs(sigma[j]))
        if i == n:
            break
        # law_output: sigma is the plant's own finite state, so the measurement checks of
        # update() are skipped (they cost as much as the law)
        u, _ = controller.law_output(sigma, tau)
        plant.step(u, tau, t)
        sigma = plant.sigma()
    return _case_result(r, diverged, h_late, h_converged, last_bad, record_every, tau,
                        horizon, sup, x0, disturbance)


_NATIVE = {}  # the compiled C master and the native FMUs, made once per process


def _native_setup():
    """The C master (compiled once into a temporary folder) and the native FMUs."""
    if not _NATIVE:
        import atexit
        import shutil
        import tempfile
        from hosm import cmaster
        if not cmaster.available():
            raise ParameterError("backend = 'native': expected a POSIX host (the C master "
                                 "dlopens the native FMUs)")
        from hosm.backends import ensure
        work = tempfile.mkdtemp(prefix="hosm_gain_search_")
        atexit.register(shutil.rmtree, work, True)
        _NATIVE.update(cmaster=cmaster, exe=cmaster.compile_master(work),
                       fmus=ensure(None, "native", quiet=True), cache=({}, work))
    return _NATIVE


def _native_case(r, law, beta, alpha, x0, start, disturbance, tau, horizon, n, window, p,
                 time_scale, h_converged, record_every, h_stop, magnitude):
    """:func:`run_case` through the native FMUs under the C master: the master records
    sigma^(j) every ``record_every`` steps and the sups over the window at every step, and
    stops once a recorded point is 10 times past the divergence bound; h is then scanned
    here as the Python loop scans it."""
    native = _native_setup()
    cm = native["cmaster"]
    names = ["sigma"] + [f"sigma_d{j}" for j in range(1, r)]
    a, w = disturbance
    ctrl = dict(r=r, law=law, alpha=alpha, p=p or 0.0, lambda_time=time_scale,
                derivative_source=1, **{f"beta_{j}": b for j, b in enumerate(beta, start=1)})
    plant = dict(n=r, disturbance_amplitude=a, disturbance_frequency=w,
                 **{f"x0_{j}": float(v) for j, v in enumerate(start)})
    limits = [10.0 * h_stop ** (r - j) * magnitude * tau ** (r - j) for j in range(r)]
    system = cm.System("case", {"controller": native["fmus"]["HosmController"],
                                "plant": native["fmus"]["IntegratorChain"]},
                       {"controller": ctrl, "plant": plant},
                       [("plant", v, "controller", v) for v in names]
                       + [("controller", "u", "plant", "u")],
                       reads=[("plant", v) for v in names], window=window,
                       record_every=record_every, stop=limits)
    res = cm.run([system], n, repeats=1, tau=tau, exe=native["exe"],
                 cache=native["cache"])["case"]
    points = list(range(0, n + 1, record_every))
    if points[-1] != n:
        points.append(n)
    t0, t1 = window
    last_bad, h_late, diverged = -1.0, 0.0, res.failed or res.stopped
    for i, row in zip(points, res.rows):
        t = i * tau
        h = homogeneous_error(row, magnitude, tau)
        if not h <= h_stop:
            diverged = True
            break
        if h > h_converged:
            last_bad = t
        if t0 <= t <= t1:
            h_late = max(h_late, h)
    return _case_result(r, bool(diverged), float(h_late), h_converged, last_bad,
                        record_every, tau, horizon, [float(v) for v in res.sup], x0,
                        disturbance)


def _case_result(r, diverged, h_late, h_converged, last_bad, record_every, tau, horizon,
                 sup, x0, disturbance):
    """The dict of :func:`run_case`."""
    if diverged:
        return dict(converged=False, diverged=True, t_converged=None, h_late=math.inf,
                    sup=[math.inf] * r, x0=tuple(x0), disturbance=tuple(disturbance))
    converged = h_late <= h_converged
    t_conv = None
    if converged:
        t_conv = 0.0 if last_bad < 0 else min(last_bad + record_every * tau, horizon)
    return dict(converged=converged, diverged=False, t_converged=t_conv, h_late=h_late,
                sup=sup, x0=tuple(x0), disturbance=tuple(disturbance))


def _run_case_star(kw):
    return run_case(**kw)


def _map(fn, jobs, processes):
    if any(j.get("backend") == "native" for j in jobs):
        _native_setup()  # once, before the workers fork
    if processes > 1 and len(jobs) > 1:
        import multiprocessing
        with multiprocessing.get_context("fork").Pool(processes) as pool:
            return pool.map(fn, jobs, chunksize=1)
    return [fn(j) for j in jobs]


def evaluate(r, law, beta=None, alpha=None, ics=None, n_ics=16, seed=0,
             disturbances=DISTURBANCES, processes=1, **options):
    """Run every initial condition against every disturbance and summarize.

    ``beta`` None is the default of :mod:`hosm_core.laws`; ``alpha`` None is
    :func:`suggested_alpha`. ``ics`` None is :func:`sphere_points` (``n_ics``, ``seed``).
    ``options`` go to :func:`run_case` (tau, horizon, window, p, time_scale, h_converged).

    Returns
    -------
    dict
        ``r``, ``law``, ``beta``, ``alpha``, ``cases`` (list of :func:`run_case` dicts),
        ``n``, ``n_converged``, ``fraction``, ``t_converged_max``, ``t_converged_median``
        (over the converged cases, None if none), ``h_late_max``, ``sup_max`` (per j).
    """
    r = laws.check_order(r)
    law = laws.check_law(law)
    beta = laws.check_beta(beta, r, law)
    alpha = suggested_alpha(r, law) if alpha is None else laws.check_alpha(alpha)
    if ics is None:
        ics = sphere_points(r, n_ics, seed)
    jobs = [dict(r=r, law=law, beta=beta, alpha=alpha, x0=x0, disturbance=d, **options)
            for d in disturbances for x0 in ics]
    cases = _map(_run_case_star, jobs, processes)
    return summarize(r, law, beta, alpha, cases)


def summarize(r, law, beta, alpha, cases):
    """The summary dict of :func:`evaluate` for a list of :func:`run_case` results."""
    times = [c["t_converged"] for c in cases if c["converged"]]
    n_conv = len(times)
    sup_max = [max(c["sup"][j] for c in cases) for j in range(r)]
    return dict(r=r, law=law, beta=tuple(beta), alpha=alpha, cases=cases, n=len(cases),
                n_converged=n_conv, fraction=n_conv / len(cases),
                t_converged_max=max(times) if times else None,
                t_converged_median=float(np.median(times)) if times else None,
                h_late_max=max(c["h_late"] for c in cases), sup_max=sup_max)


# --- the search ---------------------------------------------------------------------------

GEOMETRIC_B = (0.1, 0.15, 0.25, 0.35, 0.5, 1.0)
GEOMETRIC_Q = (1.5, 2.0, 2.5, 3.0)


def candidates(r, n_random=60, seed=0, b_values=GEOMETRIC_B, q_values=GEOMETRIC_Q,
               structured=True):
    """The structured candidate list for beta_1..beta_{r-1} (each a tuple, increasing).

    1. the current default of both laws and the guess (1, 2, 3, 5, 8, ...);
    2. the paper's r = 4 row (0.5, 1, 3) extended by one or more larger entries;
    3. geometric families beta_i = b q^(i-1), b in ``b_values``, q in ``q_values``;
    4. ``n_random`` seeded random increasing sequences, log-uniform beta_1 in [0.05, 1] and
       ratios in [1.2, 5].

    ``structured`` False keeps only 3 and 4.
    """
    r = laws.check_order(r)
    m = r - 1
    out = []

    def add(b):
        b = tuple(round(float(v), 4) for v in b)
        if len(b) == m and b not in out:
            out.append(b)

    if structured:
        add(laws.NESTED_BETA[r])
        add(laws.QC_BETA[r])
        add((1.0, 2.0, 3.0, 5.0, 8.0, 13.0, 21.0)[:m])
        if r >= 5:
            for last in (5.0, 8.0, 10.0):
                ext = [0.5, 1.0, 3.0]
                while len(ext) < m:
                    ext.append(ext[-1] * last / 3.0)
                add(ext)
    for b in b_values:
        for q in q_values:
            add([b * q ** i for i in range(m)])
    rng = random.Random(seed)
    for _ in range(n_random):
        b = [math.exp(rng.uniform(math.log(0.05), math.log(1.0)))]
        while len(b) < m:
            b.append(b[-1] * math.exp(rng.uniform(math.log(1.2), math.log(5.0))))
        add(b)
    return out


def refine(beta, n, seed=0, spread=0.25):
    """``n`` seeded multiplicative perturbations of ``beta`` (log-normal, sigma = spread)."""
    rng = random.Random(seed)
    return [tuple(round(b * math.exp(rng.gauss(0.0, spread)), 4) for b in beta)
            for _ in range(n)]


def search(r, law, alpha, betas=None, screen_ics=5, screen_tau=2e-3, keep=6,
           alpha_factors=(1.0, 3.0, 10.0), n_ics=12, seed=0, processes=1, log=None,
           **options):
    """A two-stage search for a beta that converges from every tested initial condition.

    1. Screen: each candidate of ``betas`` (default :func:`candidates`) at ``alpha`` from
       the first ``screen_ics`` sphere points with d = cos t, at step ``screen_tau``.
    2. Confirm: the ``keep`` best screened candidates (all screened cases converged, then the
       smallest worst convergence time) on ``n_ics`` sphere points times
       :data:`DISTURBANCES`, at alpha times each of ``alpha_factors`` (a default must not
       break when alpha is raised).

    Returns the confirmed list, best first, each a dict with ``beta``, ``screen`` and
    ``confirm`` (a list of :func:`evaluate` summaries, one per alpha factor) and ``ok``
    (every case converged at every alpha).
    """
    r = laws.check_order(r)
    law = laws.check_law(law)
    alpha = laws.check_alpha(alpha)
    betas = candidates(r, seed=seed) if betas is None else [tuple(b) for b in betas]
    say = log or (lambda *a: None)
    screen_options = dict(options, tau=screen_tau)
    ics = sphere_points(r, screen_ics, seed)
    jobs = [dict(r=r, law=law, beta=b, alpha=alpha, x0=x0, disturbance=(1.0, 1.0),
                 **screen_options) for b in betas for x0 in ics]
    results = _map(_run_case_star, jobs, processes)
    screened = []
    for k, b in enumerate(betas):
        s = summarize(r, law, b, alpha, results[k * len(ics):(k + 1) * len(ics)])
        screened.append(s)
        say(f"screen beta={_fmt(b)}: {s['n_converged']}/{s['n']} converged, "
            f"t_conv max {_fmt_t(s['t_converged_max'])}, h_late max {s['h_late_max']:.3g}")
    good = [s for s in screened if s["n_converged"] == s["n"]]
    good.sort(key=lambda s: (s["t_converged_max"], s["h_late_max"]))
    confirmed = []
    for s in good[:keep]:
        runs = [evaluate(r, law, s["beta"], alpha * f, n_ics=n_ics, seed=seed,
                         processes=processes, **options) for f in alpha_factors]
        ok = all(e["n_converged"] == e["n"] for e in runs)
        confirmed.append(dict(beta=s["beta"], screen=s, confirm=runs, ok=ok))
        say(f"confirm beta={_fmt(s['beta'])}: " + "; ".join(
            f"alpha={e['alpha']:g} {e['n_converged']}/{e['n']} t_conv max "
            f"{_fmt_t(e['t_converged_max'])} h {e['h_late_max']:.3g}" for e in runs))
    confirmed.sort(key=lambda c: (not c["ok"], -sum(e["n_converged"] for e in c["confirm"]),
                                  max(e["t_converged_max"] or math.inf for e in c["confirm"])))
    return confirmed


# --- CLI ----------------------------------------------------------------------------------

def _fmt(beta):
    return "(" + ", ".join(f"{b:g}" for b in beta) + ")"


def _fmt_t(t):
    return "-" if t is None else f"{t:.1f}"


def format_summary(s, cases=False):
    """Human-readable lines for an :func:`evaluate` summary."""
    lines = [f"r={s['r']} law={laws.LAW_NAMES[s['law']]} beta={_fmt(s['beta'])} "
             f"alpha={s['alpha']:g}: {s['n_converged']}/{s['n']} converged "
             f"({100 * s['fraction']:.0f}%), t_conv max {_fmt_t(s['t_converged_max'])} s, "
             f"median {_fmt_t(s['t_converged_median'])} s, h_late max {s['h_late_max']:.3g}",
             "  sup|sigma^(j)| over the late window, worst case: "
             + " ".join(f"{v:.2e}" for v in s["sup_max"])]
    if cases:
        for c in s["cases"]:
            x0 = ",".join(f"{v:+.2f}" for v in c["x0"])
            lines.append(f"  x0=({x0}) d={c['disturbance'][0]:+g}cos({c['disturbance'][1]:g}t)"
                         f" {'ok ' if c['converged'] else ('DIV' if c['diverged'] else 'NO ')}"
                         f" t_conv {_fmt_t(c['t_converged'])} h_late {c['h_late']:.3g}")
    return lines


def _floats(text):
    return tuple(float(v) for v in text.split(","))


def main(argv=None):
    """``python -m hosm.studies.gain_search [--r 5] [--law nested|qc] [--beta ...] [--search]``.

    Without ``--search``: evaluate ``--beta`` (default: the law's default) at ``--alpha``
    (default: :data:`SUGGESTED_ALPHA`). With ``--search``: run :func:`search` at ``--alpha``
    and print the confirmed candidates.
    """
    ap = argparse.ArgumentParser(prog="python -m hosm.studies.gain_search", description=__doc__
                                 .split("\n")[0])
    ap.add_argument("--r", type=int, default=5)
    ap.add_argument("--law", default="nested", help="nested | qc (quasi-continuous)")
    ap.add_argument("--beta", type=_floats, help="comma-separated beta_1..beta_{r-1}")
    ap.add_argument("--alpha", type=float)
    ap.add_argument("--p", type=float, help="p of eq. (3) (default lcm(1..r))")
    ap.add_argument("--tau", type=float, default=1e-3)
    ap.add_argument("--horizon", type=float, default=40.0)
    ap.add_argument("--n-ics", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2, help="processes (this machine has 2 cores)")
    ap.add_argument("--backend", choices=("python", "native"), default="python",
                    help="python: hosm_core in process; native: the native FMUs under the C "
                    "master (the same figures, about 10-30x faster; needs gcc)")
    ap.add_argument("--cases", action="store_true", help="print every case")
    ap.add_argument("--search", action="store_true")
    ap.add_argument("--random", type=int, default=60, help="random candidates in the search")
    ap.add_argument("--b", type=_floats, help="geometric family: beta_1 values (only these "
                    "families and --random candidates are searched)")
    ap.add_argument("--q", type=_floats, help="geometric family: ratios (with --b)")
    ap.add_argument("--refine", type=_floats, help="search around this beta instead")
    ap.add_argument("--keep", type=int, default=6)
    ap.add_argument("--screen-tau", type=float, default=2e-3)
    ap.add_argument("--alpha-factors", type=_floats, default=(1.0, 3.0, 10.0))
    ap.add_argument("--verbose", action="store_true")
    args = ap.parse_args(argv)
    law = laws.check_law("quasi-continuous" if args.law.lower() == "qc" else args.law)
    r = laws.check_order(args.r)
    alpha = suggested_alpha(r, law) if args.alpha is None else args.alpha
    options = dict(tau=args.tau, horizon=args.horizon, p=args.p, backend=args.backend)
    start = time.time()
    print(f"# python -m hosm.studies.gain_search {' '.join(argv if argv is not None else sys.argv[1:])}")
    print(f"# x^({r}) = u + d(t), ICs on the homogeneous unit sphere (n={args.n_ics}, "
          f"seed={args.seed}), d in {DISTURBANCES} as (a, w) of a cos(w t), tau={args.tau:g}, "
          f"horizon={args.horizon:g} s, late window = last quarter, converged: h <= "
          f"{H_CONVERGED:g}")
    if args.search:
        if args.refine is not None:
            betas = [tuple(args.refine)] + refine(args.refine, args.random, args.seed)
        else:
            geo = {} if args.b is None else dict(b_values=args.b, q_values=args.q or
                                                 GEOMETRIC_Q, structured=False)
            betas = candidates(r, n_random=args.random, seed=args.seed, **geo)
        log = print if args.verbose else None
        found = search(r, law, alpha, betas=betas, keep=args.keep,
                       screen_tau=args.screen_tau, alpha_factors=args.alpha_factors,
                       n_ics=args.n_ics, seed=args.seed, processes=args.jobs, log=log,
                       **options)
        print(f"# {len(betas)} candidates screened; {len(found)} confirmed, best first:")
        for c in found:
            print(f"beta={_fmt(c['beta'])} ok={c['ok']}")
            for e in c["confirm"]:
                print("  " + "\n  ".join(format_summary(e)))
    else:
        s = evaluate(r, law, args.beta, alpha, n_ics=args.n_ics, seed=args.seed,
                     processes=args.jobs, **options)
        print("\n".join(format_summary(s, cases=args.cases)))
    print(f"# {time.time() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
