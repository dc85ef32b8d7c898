"""Plant models: pure right-hand sides and step functions, with thin stateful wrappers.

References
----------
.. [L01] A. Levant, IEEE TAC 46(9), 2001, Section III (kinematic car; x'''' = u check).
"""
import math

import numpy as np

from .errors import ParameterError
from .powers import cube, square
from .validation import as_choice, as_int, as_positive, as_real, finite_measurement
from .zoh import chain_step

EULER = 0
RK4 = 1
MAX_CHAIN = 8


# --- kinematic car ---------------------------------------------------------------------------

def car_rhs(state, u, v, l):
    """x' = v cos phi, y' = v sin phi, phi' = (v/l) tan theta, theta' = u  ([L01], Sec. III).

    Parameters
    ----------
    state : sequence of float
        (x, y, phi, theta).
    u : float
        The steering rate theta' [rad/s].
    v : float
        Longitudinal velocity [m/s].
    l : float
        Distance between the axles [m].
    """
    _, _, phi, theta = state
    return (v * math.cos(phi), v * math.sin(phi), v / l * math.tan(theta), u)


def car_step(state, u, tau, v, l, solver=EULER, substeps=1):
    """Advance the car over ``tau`` with the steering rate ``u`` held.

    ``solver`` 0 is explicit Euler (as the paper), 1 classical RK4; each with ``substeps``
    equal sub-steps of tau / substeps.

    Parameters
    ----------
    state : sequence of float
        (x, y, phi, theta) at the step's start.
    u : float
        The steering rate, held.
    tau : float
        The step [s].
    v, l : float
        Velocity [m/s] and axle distance [m].
    solver : int
        0 explicit Euler, 1 RK4.
    substeps : int
        Sub-steps, >= 1.
    """
    h = tau / substeps
    if solver == EULER and substeps == 1:  # the paper's scheme, in one expression
        x, y, phi, theta = state
        return (x + h * (v * math.cos(phi)), y + h * (v * math.sin(phi)),
                phi + h * (v / l * math.tan(theta)), theta + h * u)
    s = tuple(state)
    for _ in range(substeps):
        if solver == EULER:
            k = car_rhs(s, u, v, l)
            s = tuple(s[i] + h * k[i] for i in range(4))
        else:
            k1 = car_rhs(s, u, v, l)
            k2 = car_rhs(tuple(s[i] + 0.5 * h * k1[i] for i in range(4)), u, v, l)
            k3 = car_rhs(tuple(s[i] + 0.5 * h * k2[i] for i in range(4)), u, v, l)
            k4 = car_rhs(tuple(s[i] + h * k3[i] for i in range(4)), u, v, l)
            s = tuple(s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                      for i in range(4))
    return s


def path(x, amplitude, wavenumber, offset):
    """g(x) = A sin(w x) + c and its first three derivatives.

    Parameters
    ----------
    x : float
        The position x [m].
    amplitude, wavenumber, offset : float
        A, w and c.
    """
    s, c = math.sin(wavenumber * x), math.cos(wavenumber * x)
    return (amplitude * s + offset, amplitude * wavenumber * c,
            -amplitude * square(wavenumber) * s, -amplitude * cube(wavenumber) * c)


def car_sigma(state, v, l, amplitude, wavenumber, offset, u=0.0):
    """sigma = y - g(x) and its first three time derivatives, from the state and u.

    With c = cos phi, s = sin phi, w = phi' = (v/l) tan theta, w' = (v/l) u / cos^2 theta
    = (v/l) u (1 + tan^2 theta),
    A = v c + g'(x) v s and A' = -v s w + g''(x) v^2 c s + g'(x) v c w:

    - sigma^(1) = v s - g'(x) v c
    - sigma^(2) = A w - g''(x) v^2 c^2
    - sigma^(3) = A' w + A w' - g'''(x) v^3 c^3 + 2 g''(x) v^2 c s w  (contains u: the
      relative degree is 3; this is its value for the given u)

    Parameters
    ----------
    state : sequence of float
        (x, y, phi, theta).
    v, l : float
        Velocity [m/s] and axle distance [m].
    amplitude, wavenumber, offset : float
        A, w and c of the path.
    u : float
        The steering rate entering sigma^(3).
    """
    x, y, phi, theta = state
    g, g1, g2, g3 = path(x, amplitude, wavenumber, offset)
    c, s = math.cos(phi), math.sin(phi)
    t = math.tan(theta)
    w = v / l * t
    dw = v / l * u * (1.0 + t * t)  # 1 / cos^2 = 1 + tan^2: no second call (tan, then cos)
    a = v * c + g1 * v * s
    da = -v * s * w + g2 * v * v * c * s + g1 * v * c * w
    return (y - g, v * s - g1 * v * c, a * w - g2 * v * v * c * c,
            da * w + a * dw - g3 * cube(v) * (c * (c * c))  # cube(c), written out: |c| <= 1
            + 2.0 * g2 * v * v * c * s * w)


class KinematicCar:
    """The paper's kinematic car as a stateful plant (thin wrapper over :func:`car_step`).

    Parameters
    ----------
    v : float
        Longitudinal velocity [m/s].
    l : float
        Distance between the axles [m], > 0.
    path_amplitude, path_wavenumber, path_offset : float
        A, w and c of the path g(x) = A sin(w x) + c.
    x0, y0, phi0, theta0 : float
        The initial state.
    solver : int
        0 explicit Euler (as the paper), 1 classical RK4.
    substeps : int
        Equal sub-steps per step, >= 1.
    """

    def __init__(self, v=10.0, l=5.0, path_amplitude=10.0, path_wavenumber=0.05,
                 path_offset=5.0, x0=0.0, y0=0.0, phi0=0.0, theta0=0.0, solver=EULER,
                 substeps=1):
        self.v = as_real("v", v)
        self.l = as_positive("l", l)
        self.path = (as_real("path_amplitude", path_amplitude),
                     as_real("path_wavenumber", path_wavenumber),
                     as_real("path_offset", path_offset))
        self.initial = tuple(as_real(n, q) for n, q in
                             (("x0", x0), ("y0", y0), ("phi0", phi0), ("theta0", theta0)))
        self.solver = as_choice("solver", solver, (EULER, RK4))
        self.substeps = as_int("substeps", substeps, 1, 10**6)
        self.reset()

    def reset(self):
        """Back to the initial state, with ``u = 0``."""
        self.x = self.initial
        self.u = 0.0

    @property
    def state(self):
        return np.array(self.x + (self.u,), dtype=float)

    def set_state(self, state):
        """Restore a state saved from :attr:`state`: ``(x, y, phi, theta)`` and the last ``u``.

        Parameters
        ----------
        state : sequence of float
            Five values.
        """
        self.x = tuple(float(q) for q in state[:4])
        self.u = float(state[4])

    def step(self, u, tau):
        """Advance by one communication step with ``u`` held, after checking both arguments.

        Parameters
        ----------
        u : float
            The steering rate theta' [rad/s], finite.
        tau : float
            The step [s], > 0.
        """
        if u.__class__ is not float or u - u != 0.0:  # plain finite floats pass at once
            u = finite_measurement("u", u)
        if tau.__class__ is not float or not 0.0 < tau < math.inf:
            tau = as_positive("tau", tau)
        self.advance(u, tau)

    def advance(self, u, tau):
        """:meth:`step` on trusted arguments (``u`` a finite float, ``tau`` a float > 0): the
        per-step path of the KinematicCar component, which checks them once.
        Returns the new state; raises if it is not finite.

        Parameters
        ----------
        u : float
            The steering rate, held over the step, finite.
        tau : float
            The step [s], > 0.
        """
        self.u = u
        self.x = s = car_step(self.x, u, tau, self.v, self.l, self.solver, self.substeps)
        x, y, phi, theta = s
        if x * 0.0 + y * 0.0 + phi * 0.0 + theta * 0.0 != 0.0:  # NaN iff one is not finite
            raise ParameterError(f"car state became non-finite ({s}) with u = {u}")
        return s

    def sigma(self):
        """sigma and its first three derivatives at the current state (the third with the last u)."""
        return car_sigma(self.x, self.v, self.l, *self.path, self.u)


# --- integrator chain --------------------------------------------------------------------------

NO_REFERENCE = 0
PAPER_REFERENCE = 1


def paper_reference(t, j):
    """z^(j)(t) for z = 2 sin t - sqrt(2) sin(sqrt(2) t), the solution of z'''' + 3 z'' + 2 z = 0
    with z = z' = z'' = 0, z''' = 2 at t = 0 ([L01], Sec. III).

    Parameters
    ----------
    t : float
        Time [s].
    j : int
        The derivative's order, >= 0.
    """
    s2 = math.sqrt(2.0)
    return 2.0 * math.sin(t + j * math.pi / 2) - s2 ** (j + 1) * math.sin(s2 * t + j * math.pi / 2)


class IntegratorChain:
    """x^(n) = u + d(t), d(t) = a cos(w t), sigma = x - z(t); exact under zero-order hold.

    The disturbance is split off analytically: x = y + P(t) with P(t) = a w^{-n} cos(w t - n pi/2)
    (so P^(n) = d) and y^(n) = u integrated exactly; for w = 0, d = a is added to u.

    Parameters
    ----------
    n : int
        Chain length 1..8.
    x0 : sequence of float
        x, x', ..., x^(n-1) at t = 0 (missing entries are 0).
    reference : int
        0: z = 0; 1: the paper's z with z'''' + 3 z'' + 2 z = 0.
    disturbance_amplitude, disturbance_frequency : float
        a and w >= 0 of d(t) = a cos(w t).
    """

    def __init__(self, n, x0=(), reference=NO_REFERENCE, disturbance_amplitude=0.0,
                 disturbance_frequency=1.0):
        self.n = as_int("n", n, 1, MAX_CHAIN)
        x0 = [as_real(f"x0_{j}", q) for j, q in enumerate(x0)]
        if len(x0) > self.n:
            if any(q != 0.0 for q in x0[self.n:]):
                raise ParameterError(f"x0 has {len(x0)} nonzero-tailed entries: expected at most n = {self.n}")
            x0 = x0[: self.n]
        self.x0 = tuple(x0 + [0.0] * (self.n - len(x0)))
        self.reference = as_choice("reference", reference, (NO_REFERENCE, PAPER_REFERENCE))
        self.d_amp = as_real("disturbance_amplitude", disturbance_amplitude)
        w = as_real("disturbance_frequency", disturbance_frequency)
        if w < 0:
            raise ParameterError(f"disturbance_frequency = {w}: expected a finite number >= 0")
        self.d_freq = w
        self.reset()

    def _particular(self, t, j):
        """P^(j)(t), the n-fold antiderivative of d, differentiated j times (0 when w = 0)."""
        if self.d_amp == 0.0 or self.d_freq == 0.0:
            return 0.0
        w = self.d_freq
        return self.d_amp * w ** (j - self.n) * math.cos(w * t + (j - self.n) * math.pi / 2)

    def _z(self, t, j):
        return paper_reference(t, j) if self.reference == PAPER_REFERENCE else 0.0

    def reset(self):
        """Back to t = 0 and the initial state ``x0``."""
        self.t = 0.0
        self.y = tuple(self.x0[j] - self._particular(0.0, j) for j in range(self.n))

    @property
    def state(self):
        return np.array((self.t,) + self.y, dtype=float)

    def set_state(self, state):
        """Restore a state saved from :attr:`state`: the time and the homogeneous part of the state.

        Parameters
        ----------
        state : sequence of float
            ``t`` then ``n`` values.
        """
        self.t = float(state[0])
        self.y = tuple(float(q) for q in state[1:])

    def step(self, u, tau, t=None):
        """Advance over [t, t + tau] with u held (t defaults to the internal time).

        Parameters
        ----------
        u : float
            The control, held over the step.
        tau : float
            The step [s], > 0.
        t : float, optional
            The step's start (default: the internal time).
        """
        u = finite_measurement("u", u)
        tau = as_positive("tau", tau)
        self.advance(u, tau, t)

    def advance(self, u, tau, t=None):
        """:meth:`step` on trusted arguments (``u`` a finite float, ``tau`` a float > 0): the
        per-step path of the IntegratorChain component, which checks them once.

        Parameters
        ----------
        u : float
            The control, held over the step, finite.
        tau : float
            The step [s], > 0.
        t : float, optional
            The step's start (default: the internal time).
        """
        if self.d_freq == 0.0:
            u = u + self.d_amp
        self.y = chain_step(self.y, u, tau)
        self.t = (self.t if t is None else t) + tau

    def x(self):
        """x, x', ..., x^(n-1) at the current time."""
        return tuple(self.y[j] + self._particular(self.t, j) for j in range(self.n))

    def sigma(self):
        """sigma^(j) = x^(j) - z^(j), j = 0..n-1, at the current time."""
        return tuple(self.y[j] + self._particular(self.t, j) - self._z(self.t, j)
                     for j in range(self.n))
