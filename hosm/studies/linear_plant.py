"""The LinearPlant's figures: the exponential's accuracy, exactness under the zero-order hold,
the chain equivalence and the accuracy order of the scenario linear3.

``python -m hosm.studies.linear_plant`` prints every figure that ``fmu_src/LinearPlant/
README.md`` quotes; ``tests/test_linear_plant.py`` asserts them from these same functions.

References
----------
.. [H05] N. J. Higham, SIAM J. Matrix Anal. Appl. 26(4):1179-1193, 2005 (scaling and squaring).
.. [L01] A. Levant, IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001, Theorem 2
   (sup |sigma^(j)| ~ tau^(r-j)).
"""
import argparse
import math
import sys

import numpy as np

from hosm_core.linear import LinearPlant, expm
from hosm_core.metrics import loglog_slope
from hosm_core.plants import IntegratorChain

KINDS = ("stable", "unstable", "mixed")
#: the third-order plant of the scenario linear3: G(s) = 1 / ((s - 0.5)(s^2 + 0.2 s + 4))
PLANT3 = dict(A=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [2.0, -3.9, 0.3]], B=[0.0, 0.0, 1.0],
              C=[1.0, 0.0, 0.0])
#: d(t) of the disturbance check: two sines and a constant (w = 0, phase pi/2)
DISTURBANCE = ((0.5, 3.0, 0.2), (-0.3, 0.7, 0.0), (0.25, 0.0, math.pi / 2))
LINEAR3_TAUS = (4e-3, 2e-3, 1e-3)


def rel_error(E, R):
    """``||E - R||_1 / ||R||_1``."""
    E, R = np.asarray(E, dtype=float), np.asarray(R, dtype=float)
    return float(np.abs(E - R).sum(axis=0).max() / np.abs(R).sum(axis=0).max())


def random_matrix(rng, n, kind):
    """An n x n Gaussian matrix of 1-norm about 0.1..20, shifted to be stable (all eigenvalues
    left of -0.1 scale), unstable (all right of +0.1 scale) or left as drawn ("mixed")."""
    scale = rng.choice([0.1, 1.0, 5.0, 20.0])
    A = rng.normal(size=(n, n)) * scale / np.sqrt(n)
    re = np.linalg.eigvals(A).real
    if kind == "stable":
        A -= (re.max() + 0.1 * scale) * np.eye(n)
    elif kind == "unstable":
        A -= (re.min() - 0.1 * scale) * np.eye(n)
    return A


def mp_expm(A, digits=40):
    """mpmath's e^A at ``digits`` decimal digits, rounded to doubles (the reference)."""
    import mpmath
    with mpmath.workdps(digits):
        return np.array(mpmath.expm(mpmath.matrix(np.asarray(A).tolist())).tolist(),
                        dtype=float)


def expm_errors(n, kind, trials=12, exact_trials=1):
    """(max error against scipy.linalg.expm, max against mpmath) of :func:`expm` over
    ``trials`` random matrices (``exact_trials`` of them also against mpmath), seed 100 n +
    len(kind)."""
    import scipy.linalg
    rng = np.random.default_rng(100 * n + len(kind))
    worst_scipy = worst_exact = 0.0
    for trial in range(trials):
        A = random_matrix(rng, n, kind)
        E = expm(A.tolist())
        worst_scipy = max(worst_scipy, rel_error(E, scipy.linalg.expm(A)))
        if trial < exact_trials:
            worst_exact = max(worst_exact, rel_error(E, mp_expm(A)))
    return worst_scipy, worst_exact


def scipy_errors(n, kind, trials=12):
    """Max error of scipy.linalg.expm itself against mpmath on the same matrices."""
    import scipy.linalg
    rng = np.random.default_rng(100 * n + len(kind))
    return max(rel_error(scipy.linalg.expm(A), mp_expm(A))
               for A in (random_matrix(rng, n, kind) for _ in range(trials)))


def jordan_error(lam, t, n=8):
    """Error of e^(J t), J = lam I + N (n x n), against e^(lam t) t^(j-i) / (j-i)!."""
    J = (lam * np.eye(n) + np.eye(n, k=1)) * t
    exact = [[math.exp(lam * t) * t ** (j - i) / math.factorial(j - i) if j >= i else 0.0
              for j in range(n)] for i in range(n)]
    return rel_error(expm(J.tolist()), exact)


def continuous_steps(A, B, x0, us, tau, d=None):
    """x at the step ends of a DOP853 integration (rtol 1e-13, atol 1e-15), u held on each
    step, d(t) continuous (None: 0)."""
    from scipy.integrate import solve_ivp
    A, B = np.asarray(A), np.asarray(B)
    d = d or (lambda t: 0.0)
    x, out = np.asarray(x0, dtype=float), []
    for k, u in enumerate(us):
        sol = solve_ivp(lambda t, x, u=u: A @ x + B * (u + d(t)), (k * tau, (k + 1) * tau), x,
                        method="DOP853", rtol=1e-13, atol=1e-15)
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out)


def zoh_error(disturbance=(), steps=40, tau=0.05, seed=3):
    """max |x_ours - x_continuous| / max |x_continuous| over ``steps`` held steps of the
    third-order plant from x0 = (0.3, -0.2, 0.1), u uniform in [-2, 2]; with ``disturbance``
    terms, d(t) continuous in the reference. Also returns the same error when d is held
    instead (sampled at the step's start and added to u)."""
    A, B, C = PLANT3["A"], PLANT3["B"], PLANT3["C"]
    x0 = [0.3, -0.2, 0.1]
    us = np.random.default_rng(seed).uniform(-2.0, 2.0, steps)

    def d(t):
        return sum(a * math.sin(w * t + phi) for a, w, phi in disturbance)
    ref = continuous_steps(A, B, x0, us, tau, d if disturbance else None)
    scale = np.abs(ref).max()
    p = LinearPlant(A, B, C, x0, disturbance=disturbance)
    ours = np.array([p.advance(float(u), tau, k * tau) for k, u in enumerate(us)])
    held = LinearPlant(A, B, C, x0)
    held_x = np.array([held.advance(float(u) + d(k * tau), tau, k * tau)
                       for k, u in enumerate(us)])
    return float(np.abs(ours - ref).max() / scale), float(np.abs(held_x - ref).max() / scale)


def chain_errors(n, amplitude, steps=2000, tau=1e-3):
    """LinearPlant(A = shift, B = e_n, C = e_1) against IntegratorChain(n) with the paper's
    reference and d = amplitude cos(1.3 t), the same random u: max |difference| of
    sigma^(j), j = 0..n-1, over the run, relative to max |sigma^(j)| of the chain; and
    whether the states were equal bit for bit at every step."""
    rng = np.random.default_rng(n)
    A = [[1.0 if j == i + 1 else 0.0 for j in range(n)] for i in range(n)]
    B, C = [0.0] * (n - 1) + [1.0], [1.0] + [0.0] * (n - 1)
    x0 = rng.uniform(-1.0, 1.0, n).tolist()
    ref = [(2.0, 1.0, 0.0), (-math.sqrt(2.0), math.sqrt(2.0), 0.0)]  # 2 sin t - sqrt2 sin sqrt2 t
    lp = LinearPlant(A, B, C, x0, disturbance=[(amplitude, 1.3, math.pi / 2)], reference=ref)
    ch = IntegratorChain(n, x0, reference=1, disturbance_amplitude=amplitude,
                         disturbance_frequency=1.3)
    ours, theirs, same_x = [], [], True
    for k in range(steps):
        u = float(rng.uniform(-1.0, 1.0))
        lp.advance(u, tau, k * tau)
        ch.advance(u, tau, k * tau)
        ours.append(lp.sigma()[:n])
        theirs.append(ch.sigma())
        same_x &= lp.x == ch.x()
    ours, theirs = np.array(ours), np.array(theirs)
    return np.abs(ours - theirs).max(axis=0) / np.abs(theirs).max(axis=0), same_x


def linear3_sups(taus=LINEAR3_TAUS):
    """sup |sigma^(j)|, j = 0, 1, 2, over the scenario's window at each tau (in process), and
    the fitted log-log slopes."""
    from hosm import scenario as sc
    s0 = sc.load("linear3")
    sups = []
    for tau in taus:
        s = s0.with_overrides(tau=tau)
        sups.append(sc.accuracy(sc.run_in_process(s), s))
    sups = np.array(sups)
    return sups, [loglog_slope(taus, sups[:, j]) for j in range(sups.shape[1])]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m hosm.studies.linear_plant",
                                 description=__doc__.split("\n")[0])
    ap.parse_args(argv)
    print("expm: max ||E - R||_1 / ||R||_1 over n = 1..8, 12 matrices per (n, kind); "
          "mpmath at 40 digits on the first of each")
    for kind in KINDS:
        errs = [expm_errors(n, kind) for n in range(1, 9)]
        sp = max(scipy_errors(n, kind) for n in range(1, 9))
        print(f"  {kind:<8} ours vs scipy {max(e[0] for e in errs):.2e}  ours vs mpmath "
              f"{max(e[1] for e in errs):.2e}  scipy vs mpmath {sp:.2e}")
    worst = max(jordan_error(lam, t) for lam in (-2.0, -0.5, 0.0, 0.5, 2.0)
                for t in (0.1, 1.0, 5.0))
    print(f"  Jordan block 8 x 8, lambda in -2..2, t in 0.1..5: {worst:.2e} vs the closed form")
    exact, _ = zoh_error()
    print(f"zoh: 40 steps of 0.05 s, u held: {exact:.2e} of max |x| from DOP853 (rtol 1e-13)")
    exact, held = zoh_error(DISTURBANCE)
    print(f"  with d(t) = 0.5 sin(3t + 0.2) - 0.3 sin(0.7t) + 0.25: {exact:.2e} (d held "
          f"instead: {held:.2e})")
    print("chain: LinearPlant(shift) vs IntegratorChain, 2000 steps of 1e-3 s, max over j of "
          "max |diff sigma^(j)| / max |sigma^(j)|")
    for n in range(1, 9):
        e0, same = chain_errors(n, 0.0)
        e1, _ = chain_errors(n, 0.5)
        print(f"  n = {n}: d = 0 {e0.max():.2e}{' (states bit for bit)' if same else ''}, "
              f"d = 0.5 cos 1.3t {e1.max():.2e}")
    sups, slopes = linear3_sups()
    print("linear3 (in process): sup |sigma^(j)| over [10, 20] s")
    for tau, row in zip(LINEAR3_TAUS, sups):
        print(f"  tau = {tau:g}: " + "  ".join(f"{v:.3e}" for v in row))
    print("  slopes " + ", ".join(f"{s:.2f}" for s in slopes) + " (Levant: 3, 2, 1)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
