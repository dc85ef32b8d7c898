"""The integrator chain y^(n) = u under a zero-order hold, solved exactly.

Used three times: by the integrator-chain plant, by the controller's relative-degree
augmentation (k integrators between the law and the applied control), and, without an
input, to carry a differentiator's estimates one step ahead (:func:`predict`).
"""
import math

from .powers import ipow


def chain_step(y, u, tau):
    """y_j <- sum_{m>=j} y_m tau^(m-j)/(m-j)! + u tau^(n-j)/(n-j)!, j = 0..n-1 (exact over tau).

    Parameters
    ----------
    y : sequence of float
        (y_0, ..., y_(n-1)) at the step's start.
    u : float
        The input, held.
    tau : float
        The step.
    """
    n = len(y)
    tp = [ipow(tau, k) for k in range(n + 1)]  # tau^k, hosm_core.powers
    out = []
    for j in range(n):
        acc = u * tp[n - j] / math.factorial(n - j)
        for m in range(j, n):
            acc += y[m] * tp[m - j] / math.factorial(m - j)
        out.append(acc)
    return tuple(out)


def chain_mean(y, u, tau):
    """The mean of y_0 over the step: sum_m y_m tau^m/(m+1)! + u tau^n/(n+1)!.

    Parameters
    ----------
    y : sequence of float
        (y_0, ..., y_(n-1)) at the step's start.
    u : float
        The input, held.
    tau : float
        The step.
    """
    n = len(y)
    mean = u * ipow(tau, n) / math.factorial(n + 1)
    for m in range(n):
        mean += y[m] * ipow(tau, m) / math.factorial(m + 1)
    return mean


def predict(y, tau):
    """The estimates at ``t + tau`` from those at ``t``: ``sum_{j>=i} y_j tau^(j-i)/(j-i)!``.

    The derivatives at ``t + tau`` of the Taylor polynomial of degree ``n`` with the
    derivatives ``y_0..y_n`` at ``t`` (pure function; the chain of n + 1 integrators without
    input): what the implicit differentiator's outputs
    (:func:`hosm_core.differentiators.implicit_outputs`) at ``t_k`` give at the next sample
    (on the sliding set, the polynomial through the last ``n + 1`` samples, exact on
    polynomials of degree ``<= n``).

    Parameters
    ----------
    y : sequence of float
        ``y_0..y_n``, estimates of ``f^(i)(t)``.
    tau : float
        The step (s).

    Returns
    -------
    list of float
        The estimates of ``f^(i)(t + tau)``, ``i = 0..n``.
    """
    n = len(y) - 1
    c = [ipow(tau, m) / math.factorial(m) for m in range(n + 1)]
    out = []
    for i in range(n + 1):
        acc = y[n] * c[n - i]
        for j in range(n - 1, i - 1, -1):
            acc += y[j] * c[j - i]
        out.append(acc)
    return out
