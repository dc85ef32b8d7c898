"""``hosm bench``: microseconds per communication step, measured in one run.

Rows (the table :data:`ROWS`, row name -> function; add a row by adding an entry):

- ``car3-lean``: the car3 equations written for speed (plain floats, no validation, no
  dispatch): the baseline of the in-process loop;
- ``car3-pure``: the same loop as calls of the public pure step functions alone
  (:func:`~hosm_core.differentiators.cascade_step`, :func:`~hosm_core.laws.nested_law`,
  :func:`~hosm_core.plants.car_step`, :func:`~hosm_core.plants.car_sigma`) in a bare loop:
  what the one path through the public functions costs before any component or coupling;
- ``car3-in-process``: the same loop through :mod:`hosm_core.closed_loop`;
- ``car3-fmu-python``: car3 through the pythonfmu FMUs, coupled by :mod:`hosm.master`;
- ``floor-python``: two trivial pythonfmu FMUs (y = u) coupled by the same master: the floor
  that the FMI boundary and the master cost;
- with ``--backend native`` also ``car3-fmu-native`` and ``floor-native``: the same two
  loops through the native (C) FMUs of ``<build-dir>/native``, in the same run, with the
  goals of :data:`NATIVE_GOALS` (all goals: :data:`GOALS`);
- and, on a POSIX host, ``car3-cmaster-native`` and ``floor-cmaster-native``: the
  same native FMUs under the C master ``hosm/cmaster/cmaster.c`` (no Python in the loop; the
  two systems take turns in one process, :func:`cmaster_rows`), the goal
  :data:`CMASTER_GOALS`.

Then the controller-plus-differentiator update alone (hosm_core), for r = 2..5.

Each row runs ``steps`` and ``steps // 10`` communication steps of tau = 1e-3 s (car3 from
the scenario's initial state, Gauss-Seidel, controller first, nothing recorded but the last
row); the cost per step is the difference of the two times over the difference of the
steps, and what a run costs once (model descriptions, instantiation, the FMUs' imports) is
reported beside it as ``setup`` (:func:`measure`). Best of ``repeats``; the rows take turns
(repeat 1 of every row, then repeat 2, ...), so a load that comes and goes touches every row
alike. A benchmark, not a test: machines are noisy, so compare the ratios of one run.
``--json FILE`` writes ``{"rows": [{"name", "us_per_step", "setup_ms"}, ...], ...}``.
"""
import json
import math
import time
from pathlib import Path

from hosm_core import differentiators, laws, plants
from hosm_core.closed_loop import simulate

from . import models

TAU = 1e-3


def _best(fn, repeats):
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def car3_lean(steps, tau=TAU):
    """car3 (scenario ``car3``) in plain floats: the nested 3-sliding law (alpha = 20,
    beta = (1, 2), p = 6, u = 0 for t < 0.5 s) fed by two cascaded first-order
    differentiators (7, 15) and (15, 50), the kinematic car by explicit Euler (v = 10,
    l = 5, g(x) = 10 sin(0.05 x) + 5). The same floating-point operations as the components
    (``tests/test_bench.py`` checks equality with the in-process loop); returns the last
    (sigma, sigma', sigma'', sigma''', u)."""
    sin, cos, tan, sqrt, cbrt = math.sin, math.cos, math.tan, math.sqrt, math.cbrt
    v, l, amp, wn, off = 10.0, 5.0, 10.0, 0.05, 5.0
    alpha, b1, b2 = 20.0, 1.0, 2.0  # p = 6: the powers below are those of p = 6
    lam1, mu1, lam2, mu2 = 7.0, 15.0, 15.0, 50.0
    t_enable = 0.5
    x = y = ph = th = u = 0.0
    za = za1 = zb = zb1 = 0.0
    first = True
    vl = v / l
    s0 = s1 = s2 = s3 = 0.0

    def outputs(x, y, ph, th, u):
        sw, cw = sin(wn * x), cos(wn * x)
        g, g1, g2, g3 = (amp * sw + off, amp * wn * cw, -amp * (wn * wn) * sw,
                         -amp * (wn * (wn * wn)) * cw)
        c, s = cos(ph), sin(ph)
        t = tan(th)
        w = vl * t
        dw = vl * u * (1.0 + t * t)
        a = v * c + g1 * v * s
        da = -v * s * w + g2 * v * v * c * s + g1 * v * c * w
        return (y - g, v * s - g1 * v * c, a * w - g2 * v * v * c * c,
                da * w + a * dw - g3 * (v * (v * v)) * (c * (c * c))
                + 2.0 * g2 * v * v * c * s * w)

    s0, s1, s2, s3 = outputs(x, y, ph, th, u)
    for i in range(steps):
        t = i * tau
        f = s0
        # two first-order stages, eq. (5), explicit Euler
        if first:
            v1, za, za1 = 0.0, f, 0.0
            v2, zb, zb1 = 0.0, v1, 0.0
            first = False
        else:
            e = za - f
            if e > 0.0:
                v1 = za1 - lam1 * sqrt(e)
                za, za1 = za + tau * v1, za1 - tau * mu1
            elif e < 0.0:
                v1 = za1 + lam1 * sqrt(-e)
                za, za1 = za + tau * v1, za1 + tau * mu1
            else:
                v1, za = za1, za + tau * za1
            e = zb - v1
            if e > 0.0:
                v2 = zb1 - lam2 * sqrt(e)
                zb, zb1 = zb + tau * v2, zb1 - tau * mu2
            elif e < 0.0:
                v2 = zb1 + lam2 * sqrt(-e)
                zb, zb1 = zb + tau * v2, zb1 + tau * mu2
            else:
                v2, zb = zb1, zb + tau * zb1
        # the nested law, eq. (3), r = 3, with the overflow-safe sums M^p S and the powers of
        # hosm_core.powers: x^(1/3) = cbrt, x^(1/2) = sqrt, x^6 = x^2 x^4, S^(1/6) =
        # sqrt(cbrt(S)), S^(2/6) = cbrt(S), M^2 = M M
        m = cbrt(abs(f))
        sm = 1.0 if m > 0.0 else 0.0
        n = (m * m) * cbrt(sm) if m > 0.0 else 0.0
        phi = v1 + b1 * n * (1.0 if f > 0.0 else (-1.0 if f < 0.0 else 0.0))
        bb = sqrt(abs(v1))
        if bb > m:
            if m > 0.0:
                q = m / bb
                q2 = q * q
                sm = sm * (q2 * (q2 * q2)) + 1.0
            else:
                sm = 1.0
            m = bb
        elif m > 0.0:
            q = bb / m
            q2 = q * q
            sm += q2 * (q2 * q2)
        n = m * sqrt(cbrt(sm)) if m > 0.0 else 0.0
        phi = v2 + b2 * n * (1.0 if phi > 0.0 else (-1.0 if phi < 0.0 else 0.0))
        if t + 1e-9 * tau >= t_enable:
            u = -alpha * (1.0 if phi > 0.0 else (-1.0 if phi < 0.0 else 0.0))
        else:
            u = 0.0
        # the car, explicit Euler
        x, y, ph, th = (x + tau * (v * cos(ph)), y + tau * (v * sin(ph)),
                        ph + tau * (vl * tan(th)), th + tau * u)
        s0, s1, s2, s3 = outputs(x, y, ph, th, u)
    return s0, s1, s2, s3, u


def car3_pure(steps, tau=TAU):
    """car3 as in :func:`car3_lean`, but each equation is one call of its public pure step
    function, as the components call them: the cascade (the first sample sets each stage to
    its input, :func:`~hosm_core.differentiators.first_order_step`, then
    :func:`~hosm_core.differentiators.cascade_step`), :func:`~hosm_core.laws.nested_law`,
    :func:`~hosm_core.plants.car_step` and :func:`~hosm_core.plants.car_sigma`. No
    component, no coupling, no check: the cost of the one path through the public
    functions. Returns what :func:`car3_lean` returns (the same doubles)."""
    cascade_step, first_order_step = differentiators.cascade_step, \
        differentiators.first_order_step
    nested_law, car_step, car_sigma = laws.nested_law, plants.car_step, plants.car_sigma
    v, l, amp, wn, off = 10.0, 5.0, 10.0, 0.05, 5.0
    alpha, beta, p = 20.0, (1.0, 2.0), 6.0
    gains = ((7.0, 15.0), (15.0, 50.0))
    t_enable = 0.5
    state, u = (0.0, 0.0, 0.0, 0.0), 0.0
    sigma = car_sigma(state, v, l, amp, wn, off, u)
    z = None
    for i in range(steps):
        t = i * tau
        if z is None:  # the first sample: each stage starts at its input
            x, z = sigma[0], []
            d = [x]
            for lam, mu in gains:
                x, z0, z1 = first_order_step(x, 0.0, x, tau, lam, mu)
                z += (z0, z1)
                d.append(x)
        else:
            d, z = cascade_step(z, sigma[0], tau, gains)
        w, _ = nested_law(d, alpha, beta, p)
        u = w if t + 1e-9 * tau >= t_enable else 0.0
        state = car_step(state, u, tau, v, l)
        sigma = car_sigma(state, v, l, amp, wn, off, u)
    return (*sigma, u)


def car3_scenario(steps):
    from . import scenario as sc
    return sc.load("car3").with_overrides(stop=steps * TAU, sets=[f"window=0:{steps * TAU}"])


def row_car3_lean(steps, build_dir):
    return lambda: car3_lean(steps)


def row_car3_pure(steps, build_dir):
    return lambda: car3_pure(steps)


def row_car3_in_process(steps, build_dir):
    s = car3_scenario(steps)
    return lambda: simulate(s.components(), s.connections, s.tau, s.stop, order=s.order,
                            record=s.record, record_every=steps)


def car3_fmu_row(backend, fmi=2):
    """The factory of the car3 row through ``backend``'s FMUs of FMI version ``fmi``
    (hosm.master).

    Parameters
    ----------
    backend : str
        ``"python"`` (pythonfmu) or ``"native"``.
    fmi : int
        The FMI version, 2 or 3 (3: the native backend only).
    """
    def factory(steps, build_dir):
        from . import scenario as sc
        from .backends import ensure
        ensure(build_dir, backend, quiet=True, fmi=fmi)
        s = car3_scenario(steps)
        return lambda: sc.run_fmus(s, build_dir, record_every=steps, backend=backend, fmi=fmi)
    return factory


def floor_row(backend, fmi=2):
    """The factory of the floor row: two of ``backend``'s TrivialFloor FMUs (FMI version
    ``fmi``), y = u, coupled in a ring by the same master.

    Parameters
    ----------
    backend : str
        ``"python"`` (pythonfmu) or ``"native"``.
    fmi : int
        The FMI version, 2 or 3 (3: the native backend only).
    """
    def factory(steps, build_dir):
        from .backends import ensure
        from .master import cosimulate
        fmus = ensure(build_dir, backend, quiet=True, fmi=fmi)
        floor = {"a": fmus["TrivialFloor"], "b": fmus["TrivialFloor"]}
        conns = [("a", "y", "b", "u"), ("b", "y", "a", "u")]
        return lambda: cosimulate(floor, conns, TAU, steps * TAU, record=[("a", "y")],
                                  record_every=steps)
    return factory


#: row name -> (description, factory(steps, build_dir) -> a callable that runs ``steps``)
ROWS = {
    "car3-lean": ("car3 in plain floats (the lean baseline)", row_car3_lean),
    "car3-pure": ("car3 as calls of the public pure functions", row_car3_pure),
    "car3-in-process": ("car3 in process (hosm_core.closed_loop)", row_car3_in_process),
    "car3-fmu-python": ("car3 through the pythonfmu FMUs (hosm.master)", car3_fmu_row("python")),
    "floor-python": ("two trivial pythonfmu FMUs y = u (the floor)", floor_row("python")),
}

#: the issue's goals (issue 10): ratio -> at most
GOALS = {"car3-in-process/car3-lean": 1.5, "car3-fmu-python/floor-python": 1.5}

#: the ratios the bench reports: (row, against)
RATIOS = (("car3-in-process", "car3-lean"), ("car3-pure", "car3-lean"),
          ("car3-in-process", "car3-pure"), ("car3-fmu-python", "floor-python"))


# --- the native rows (``--backend native``: the C FMUs of <build-dir>/native, hosm.backends) ---

NATIVE_ROWS = {
    "car3-fmu-native": ("car3 through the native FMUs (hosm.master)", car3_fmu_row("native")),
    "floor-native": ("two trivial native FMUs y = u (the floor)", floor_row("native")),
}
ROWS.update(NATIVE_ROWS)
RATIOS += (("car3-fmu-native", "floor-native"), ("car3-fmu-native", "car3-fmu-python"))
#: the issue's goals for the native FMUs: ratio -> at most
NATIVE_GOALS = {"car3-fmu-native/floor-native": 1.3, "car3-fmu-native/car3-fmu-python": 0.5}
GOALS.update(NATIVE_GOALS)

# --- the native FMI 3.0 rows (``--fmi 3``: <build-dir>/native/fmi3) ---------------------------

FMI3_ROWS = {
    "car3-fmu-native3": ("car3 through the native FMI 3.0 FMUs",
                         car3_fmu_row("native", fmi=3)),
    "floor-native3": ("two trivial native FMI 3.0 FMUs y = u", floor_row("native", fmi=3)),
}
ROWS.update(FMI3_ROWS)
RATIOS += (("car3-fmu-native3", "floor-native3"), ("car3-fmu-native3", "car3-fmu-native"))


#: the C master's rows (:mod:`hosm.cmaster`): name -> description
CMASTER_ROWS = {
    "car3-cmaster-native": "car3, native FMUs under the C master",
    "floor-cmaster-native": "two trivial native FMUs under the C master",
}
RATIOS += (("car3-cmaster-native", "floor-cmaster-native"),)
#: issue 19: car3 under a C master at most 3x the floor of the same master
CMASTER_GOALS = {"car3-cmaster-native/floor-cmaster-native": 3.0}
GOALS.update(CMASTER_GOALS)

#: steps of the C master's rows (10x the Python rows': a step costs well under 1 us)
CMASTER_STEPS = 200_000


def cmaster_rows(build_dir=None, repeats=5, steps=CMASTER_STEPS):
    """{row: (us per step, setup ms)} of :data:`CMASTER_ROWS`, or {} where the C master is
    not available (:func:`hosm.cmaster.available`: not a POSIX host).

    The cost per step is the C master's own timing of its stepping loop (instantiation and
    initialization timed apart, as setup), best of ``repeats``."""
    from . import cmaster
    if not cmaster.available():
        return {}
    return cmaster.rows(build_dir, steps=steps, repeats=repeats)


def rows_for(backend="python", fmi=2):
    """The rows of ``hosm bench --backend --fmi``: python, the rows without the native FMUs;
    native, the native ones beside the pythonfmu ones, in one run; with ``fmi = 3`` the
    native FMI 3.0 rows too.

    Parameters
    ----------
    backend : str
        ``"python"`` (pythonfmu) or ``"native"``.
    fmi : int
        The FMI version, 2 or 3 (3: the native backend only).
    """
    from .backends import check
    if check(backend, fmi) == "native":
        return [name for name in ROWS if fmi == 3 or name not in FMI3_ROWS]
    return [name for name in ROWS if name not in NATIVE_ROWS and name not in FMI3_ROWS]


def goal_lines(ratios):
    """One line per goal of :data:`GOALS` among ``ratios``: met or not."""
    return [f"goal {key:<42} {ratios[key]:>6.2f} <= {limit:g}: "
            f"{'met' if ratios[key] <= limit else 'NOT met'}"
            for key, limit in GOALS.items() if key in ratios]


def core_update_us(r, n=20_000, repeats=3):
    """us per HosmController.do_step (the component, in process) with the internal
    differentiator (arbitrary order, Taylor) for relative degree r, and with the paper's
    cascade."""
    controller = models.component("HosmController")
    res = {}
    for label, kw in (("arbitrary-order", dict(differentiator=1, discretization=1,
                                               differentiator_gain=2.0)),
                      ("cascade", dict(differentiator=0))):
        def run(kw=kw):
            c = controller(r=r, alpha=2.0, **kw)
            inp = {"sigma": 0.0}
            for i in range(n):
                inp["sigma"] = math.sin(i * 1e-3)
                c.do_step(i * 1e-3, 1e-3, inp)
        res[label] = _best(run, repeats) / n * 1e6
    return res


def measure_rows(factories, steps, build_dir=None, repeats=5):
    """{row name: (us per step, setup ms)} of ``factories`` (name -> factory(steps,
    build_dir) -> a callable that runs ``steps``).

    Each row runs twice, ``steps`` and ``steps // 10`` communication steps: the cost per
    step is the difference of the two times over the difference of the steps, so what a run
    costs once (reading the model descriptions, instantiating the FMUs and importing their
    bundled Python, allocating the record) is not spread over its steps; that once-per-run
    cost is reported beside it (the short run's time less its steps). Best of ``repeats``,
    the rows taking turns."""
    short = max(1, steps // 10)
    runs = {name: (factory(steps, build_dir), factory(short, build_dir))
            for name, factory in factories.items()}
    best = {name: [math.inf, math.inf] for name in runs}
    for _ in range(repeats):  # the rows take turns: a passing load touches all alike
        for name, fns in runs.items():
            for k, fn in enumerate(fns):
                best[name][k] = min(best[name][k], _best(fn, 1))
    out = {}
    for name, (long_run, short_run) in best.items():
        per_step = (long_run - short_run) / (steps - short)
        out[name] = (per_step * 1e6, (short_run - short * per_step) * 1e3)
    return out


def measure(steps=20_000, build_dir=None, repeats=5, rows=None):
    """:func:`measure_rows` of the rows of :data:`ROWS` named (default: all), after
    building any FMU that is missing or stale."""
    from . import builder
    builder.ensure(build_dir)
    return measure_rows({name: ROWS[name][1] for name in rows or ROWS}, steps, build_dir,
                        repeats)


#: the settings of ``hosm bench``, for its measurement file's metadata
BENCH_WHAT = ("car3 from the scenario's initial state, tau = 1e-3 s, Gauss-Seidel with the "
              "controller first, nothing recorded but the last row. Each row runs N and N/10 "
              "steps; the cost per step is the difference of the two times over the steps "
              "between them (setup: the rest of the short run). Best of the repeats, the rows "
              "taking turns.")


def main(steps=20_000, build_dir=None, quiet=False, repeats=5, json_path=None, core=True,
         backend="python", fmi=2):
    from .measurement import meta
    started = meta("Microseconds per communication step (hosm bench)", BENCH_WHAT)
    measured = measure(steps, build_dir, repeats, rows=rows_for(backend, fmi))
    if backend == "native":
        measured.update(cmaster_rows(build_dir, repeats))
    us = {name: value[0] for name, value in measured.items()}
    print(f"hosm bench: tau = {TAU:g} s; us per step from runs of {steps} and "
          f"{max(1, steps // 10)} steps (their difference), best of {repeats}; setup: "
          "the rest of the short run")
    print(f"{'row':<21} {'description':<48} {'us/step':>9} {'setup ms':>9}")
    for name, (value, setup) in measured.items():
        what = ROWS[name][0] if name in ROWS else CMASTER_ROWS[name]
        print(f"{name:<21} {what:<48} {value:>9.3f} {setup:>9.3f}")
    ratios = {f"{a}/{b}": us[a] / us[b] for a, b in RATIOS if a in us and b in us}
    for key, value in ratios.items():
        print(f"ratio {key:<41} {value:>6.2f}")
    for line in goal_lines(ratios):
        print(line)
    if core:
        print()
        print(f"{'controller + differentiator update (core)':<46} {'arb-order':>9} "
              f"{'cascade':>8}")
        for r in range(2, 6):
            u = core_update_us(r)
            print(f"{'r = ' + str(r):<46} {u['arbitrary-order']:>9.2f} {u['cascade']:>8.2f}")
    if json_path:
        doc = {"meta": started, "steps": steps, "tau": TAU, "repeats": repeats,
               "rows": [{"name": k, "what": ROWS[k][0] if k in ROWS else CMASTER_ROWS[k],
                         "us_per_step": v, "setup_ms": m} for k, (v, m) in measured.items()],
               "ratios": ratios}
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(json.dumps(doc, indent=2) + "\n")
        print(f"wrote {json_path}")
    return 0

