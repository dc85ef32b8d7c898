"""The differentiators' gains as pure functions of the Lipschitz constant ``L``: what a new
``L`` recomputes (the HosmController component's ``retune``) and what the
constructors of :mod:`hosm_core.differentiators` compute from it.

References
----------
.. [1] A. Levant, "Robust exact differentiation via sliding mode technique",
   Automatica 34(3):379-384, 1998.
.. [2] A. Levant, IEEE Trans. Automatic Control 46(9):1447-1451, 2001 (eq. (5)).
.. [3] A. Levant, Int. J. Control 76(9/10):924-941, 2003 (the non-recursive form).
"""
import math

from .validation import as_positive, positive_vector

MAX_ORDER = 7
"""The highest order of the arbitrary-order differentiator with default gains."""


DEFAULT_GAINS = {
    1: (1.1, 1.5),
    2: (1.1, 2.12, 2.0),
    3: (1.1, 3.06, 4.16, 3.0),
    4: (1.1, 4.57, 9.30, 10.03, 5.0),
    5: (1.1, 6.75, 20.26, 32.24, 23.72, 7.0),
    6: (1.1, 9.91, 43.65, 101.96, 110.08, 47.69, 10.0),
    7: (1.1, 14.13, 88.78, 295.74, 455.40, 281.37, 84.14, 12.0),
}
"""Non-recursive gains ``(lt_0, ..., lt_n)`` per order ``n`` (Levant 2003 [3]).

``lt_0`` multiplies the last equation (``z_n' = -lt_0 L sign(z_0 - f)``) and ``lt_n`` the
first, so for ``n = 2`` the ``z_0`` equation uses 2 and the ``z_1`` equation 2.12.
"""



def first_order_gains(lipschitz):
    """Gains ``(lam, mu)`` of the first-order differentiator eq. (5) for a given ``C``.

    The paper's choice ``lam = 1.5 C^(1/2)``, ``mu = 1.1 C`` (Levant 2001 [2], eq. (5)),
    where ``C`` is a Lipschitz constant of the derivative of the differentiated signal.

    Parameters
    ----------
    lipschitz : float
        ``C > 0``, in signal units per s^2.

    Returns
    -------
    (float, float)
        ``(lam, mu)``.
    """
    c = as_positive("lipschitz", lipschitz)
    return 1.5 * math.sqrt(c), 1.1 * c


def nonrecursive_gains(lt, lipschitz):
    """The gains of the non-recursive arbitrary-order differentiator for ``L`` (Levant 2003
    [3]): ``k_i = lt_{n-i} L^((i+1)/(n+1))`` for ``i = 0..n-1`` and ``k_n = lt_0 L``.

    Parameters
    ----------
    lt : sequence of float
        ``lt_0, ..., lt_n`` (:data:`hosm_core.differentiators.DEFAULT_GAINS`).
    lipschitz : float
        ``L > 0`` (trusted: checked by the caller).

    Returns
    -------
    tuple of float
        ``k_0, ..., k_n``, as :func:`hosm_core.differentiators.nonrecursive_step` takes them.
    """
    n = len(lt) - 1
    return tuple(lt[n - i] * lipschitz ** ((i + 1) / (n + 1)) for i in range(n)) + \
        (lt[0] * lipschitz,)


def cascade_gains(stage_gains, lipschitz):
    """The (lambda_j, mu_j) of each stage of the cascade eq. (5): the given ones, and where
    one is 0 the paper's choice for ``L``, ``lambda_j = 1.5 L^(1/2)``, ``mu_j = 1.1 L``
    (:func:`first_order_gains`; Levant 2001 [2], eq. (5)), checked as
    :class:`hosm_core.differentiators.CascadeDifferentiator` checks its gains (finite, > 0:
    ``1.1 L`` overflows for L above about 1.6e308).

    Parameters
    ----------
    stage_gains : sequence of (float, float)
        ``cascade_lambda_j``, ``cascade_mu_j`` as set (0.0: default).
    lipschitz : float
        ``L > 0``.

    Returns
    -------
    tuple of (float, float)

    Raises
    ------
    ParameterError
        A stage's gain that is not a finite number > 0, named ``gains[j][i]``.
    """
    lam0, mu0 = first_order_gains(lipschitz)
    return tuple(positive_vector(f"gains[{j}]", (lam or lam0, mu or mu0), 2)
                 for j, (lam, mu) in enumerate(stage_gains))


def implicit_scale(lipschitz, tau, order):
    """``L tau^(n+1)``, the divisor of the implicit step (inf where the power overflows).

    Parameters
    ----------
    lipschitz : float
        ``L``.
    tau : float
        The step.
    order : int
        ``n``.
    """
    try:
        return lipschitz * tau ** (order + 1)
    except OverflowError:
        return math.inf
