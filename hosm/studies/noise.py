"""Closed-loop accuracy under measurement noise: car3-output against eps.

``python -m hosm.studies.noise [--tau 1e-4] [--out docs/figures/noise.png]`` runs car3-output
(sigma alone fed back, the tuning rule's L) in process with uniform noise of amplitude eps on
the measured sigma (``plant.noise_amplitude``, seeded SplitMix64, ``plant.noise_seed``), and
prints sup |sigma^(j)| over the window against eps with the fitted log-log slopes beside
Levant's (2003) law ``eps^((r-j)/r)`` (r = 3). The same runs go through the FMUs with
``hosm sweep car3-output --grid plant.noise_amplitude=1e-2,1e-3,1e-4,1e-5`` (add
``--grid tau=1e-4`` for this study's tau). At the scenario's tau = 1e-3 (horizon 30 s, window
[25, 30], Euler, L = 935, seed 1; 83 s on one worker) it prints::

       #  plant.noise_amplitude  status  sigma^(0)  sigma^(1)  sigma^(2)  t_conv conv
       0                   0.01  ok      8.447e-01  2.574e+00  5.932e+01       - no
       1                  0.001  ok      1.344e-01  5.006e-01  1.548e+01       - no
       2                 0.0001  ok      2.790e-02  1.190e-01  7.541e+00  28.293 no
       3                  1e-05  ok      2.757e-03  4.423e-02  4.172e+00   7.767 yes

equal, bit for bit, to :func:`noise_table` at that tau (tests/test_noise.py checks it at
tau = 5e-3). ``conv`` is the sweep's test ``|sigma| < 1e-2`` from before the window on.
"""
import argparse
import sys

from hosm.studies import pyplot, save_figure
from hosm_core.metrics import loglog_slope

EPS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5)


def noise_table(eps=EPS, tau=1e-4, stop=30.0, seed=1, scenario="car3-output"):
    """[(eps, [sup |sigma^(j)| over the window])] and the scenario, in process."""
    from hosm import scenario as sc
    rows = []
    for e in eps:
        s = sc.load(scenario).with_overrides(tau=tau, stop=stop, sets=[
            f"plant.noise_amplitude={e!r}", f"plant.noise_seed={seed}"])
        rows.append((e, sc.accuracy(sc.run_in_process(s), s)))
    return rows, s


def slopes(rows):
    eps = [e for e, _ in rows]
    return [loglog_slope(eps, [v[j] for _, v in rows]) for j in range(len(rows[0][1]))]


def format_noise(rows, s):
    r = len(s.metrics)
    lines = [f"{s.name}: tau = {s.tau:g}, horizon {s.stop:g} s, window [{s.window[0]:g}, "
             f"{s.window[1]:g}], L = {s.parameters['controller']['differentiator_gain']:g}, "
             f"discretization {s.parameters['controller']['discretization']}, uniform noise "
             f"on sigma, seed {s.parameters['plant']['noise_seed']}, in process",
             f"{'eps':>8}  " + "  ".join(f"{'s^(%d)' % j:>9}" for j in range(r))]
    for e, v in rows:
        lines.append(f"{e:>8.0e}  " + "  ".join(f"{x:>9.2e}" for x in v))
    fit = slopes(rows)
    lines.append(f"{'slope':>8}  " + "  ".join(f"{x:>9.2f}" for x in fit))
    lines.append(f"{'Levant':>8}  " + "  ".join(f"{(r - j) / r:>9.2f}" for j in range(r)))
    return "\n".join(lines)


def figure(rows, s, path):
    plt = pyplot()
    eps = [e for e, _ in rows]
    r = len(s.metrics)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for j in range(r):
        ys = [v[j] for _, v in rows]
        ax.loglog(eps, ys, "o-", label=f"sup |sigma^({j})|")
        ax.loglog(eps, [ys[0] * (e / eps[0]) ** ((r - j) / r) for e in eps], "k:", lw=0.8)
    ax.set_xlabel("noise amplitude eps")
    ax.set_ylabel(f"sup over [{s.window[0]:g}, {s.window[1]:g}] s")
    ax.set_title(f"{s.name}, tau = {s.tau:g}; dotted: eps^((r-j)/r)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return save_figure(fig, path)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m hosm.studies.noise",
                                description=__doc__.split("\n")[0])
    p.add_argument("--tau", type=float, default=1e-4)
    p.add_argument("--stop", type=float, default=30.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", default="docs/figures/noise.png")
    a = p.parse_args(argv)
    rows, s = noise_table(tau=a.tau, stop=a.stop, seed=a.seed)
    print(format_noise(rows, s))
    print(f"wrote {figure(rows, s, a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
