"""The switched law of Section III-D as a sampled-data hybrid controller with memory.

``u = ctrl(x)`` (or ``ctrl(x, t=stamp)``) exactly once per sample; the plant holds u for one
sample, ``delay`` samples after the measurement. The step is the generated
``crosschain_digital_step_<g0|gpi>`` (derive/digital.py, one SymPy program emitted as a scalar
Python kernel, NumPy, CasADi and C); this module validates the arguments, keeps the memory
vector and names its fields and the status.
"""

from __future__ import annotations

import enum
import math
from dataclasses import replace

import numpy as np

from crosschain._core.design import design_from
from crosschain._core.modes import Mode
from crosschain._core.validate import (
    MAX_REACH_TOL,
    MIN_DT,
    as_array,
    check_alpha,
    flag,
    gamma_index,
    plan_sign,
    positive,
    real,
    real_array,
)
from crosschain._generated import digital_scalar as _scalar

MEMORY_FIELDS: tuple[str, ...] = tuple(_scalar.MEMORY)
N_MEMORY = len(MEMORY_FIELDS)
_I = {name: i for i, name in enumerate(MEMORY_FIELDS)}
_STEP = (_scalar.crosschain_digital_step_g0, _scalar.crosschain_digital_step_gpi)
# the same step with delay = lag = u_min = 0 and unit_input substituted (by unit_input, then gamma): what a
# controller told no delay, lag or quantum runs (~15 % fewer statements a sample, the same outputs)
_STEP_PLAIN = ((_scalar.crosschain_digital_step_g0_plain, _scalar.crosschain_digital_step_gpi_plain),
               (_scalar.crosschain_digital_step_g0_plain_unit, _scalar.crosschain_digital_step_gpi_plain_unit))
_NUMPY_STEP = ("crosschain_digital_step_g0", "crosschain_digital_step_gpi")
_IT, _ISTATUS = _I["t_prev"], _I["status"]
_F64 = np.dtype(np.float64)  # the float arrays whose tolist() gives the kernel's floats directly
_array, _isfinite = np.array, math.isfinite  # bound once: the step's hot path
# the largest sample time served (the law travels its loop at 1 rad/s, a held travel follows it at up to
# 0.2 rad a sample) and the largest delay predicted, from derive/digital.py
_LIMITS = dict(_scalar.LIMITS)
DT_MAX: float = _LIMITS["dt_max"]
MAX_DELAY: int = _LIMITS["max_delay"]

DigitalStatus = enum.IntEnum("DigitalStatus", [(row[1], row[0]) for row in _scalar.STATUS_TABLE])
DigitalStatus.__doc__ = ("Status of a DigitalController (the generated status table): RUNNING, or why it has ended: "
                         + "; ".join(f"{row[1]}: {row[2]}" for row in _scalar.STATUS_TABLE[1:]) + ".")
_MEANING = {row[0]: row[2] for row in _scalar.STATUS_TABLE}


def _delay(value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value <= MAX_DELAY:
        raise ValueError(f"delay: must be a whole number of samples in 0..{MAX_DELAY}, got {value!r}")
    return int(value)


def _floats(value, n: int) -> list[float] | None:
    """value as n finite Python floats when that is cheap to see (a float64 vector, a sequence of floats),
    else None: the caller's full check then converts it or raises the ValueError naming it."""
    try:  # a float ndarray converts in one call; a list or tuple element by element
        if type(value) is np.ndarray and value.dtype is _F64:
            xs = value.tolist()
        elif type(value) in (list, tuple):
            xs = [float(v) for v in value]
        else:
            return None
    except (TypeError, ValueError):
        return None
    # a sum of floats is finite only when each is (nan and inf propagate; a sum that overflows only
    # sends a finite vector through the full check)
    if len(xs) != n or type(xs[0]) is not float or not _isfinite(sum(xs)):
        return None
    return xs


def _stamp(t, t_prev: float, started: bool) -> float:
    """A time stamp: finite and after the previous one."""
    try:
        value = float(t)
    except (TypeError, ValueError):
        raise ValueError(f"t: expected a time stamp (a finite float, seconds), got {t!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"t: must be finite, got {value!r}")
    if started and value <= t_prev:
        raise ValueError(f"t: time stamps must increase from sample to sample, got {value!r} after {t_prev!r}")
    return value


class DigitalController:
    """The switched feedback of Section III-D (corrected) as a digital controller with memory.

    Call it once per sample with the measured state (and, when known, its time stamp); hold the
    returned input for one sample. Every sample re-decides the current phase from the measured
    state: a phase ends when it has arrived on its set (its closed-form remaining time), and the
    last samples are scaled by the rate at which the state was measured to approach it; a phase
    that stops progressing ends (watchdog) and the law decides again. After a cycle the residual
    is steered again with tolerances scaled to its size, down to ``tol``; a cycle that does not
    contract is counted, and the controller ends with a status that says why instead of looping.
    The actuator's gains and the measurement noise are measured along the run. See docs/digital.md.

    Parameters
    ----------
    dt : float
        Sampling period, in (0, DT_MAX] s.
    alpha : float
        Aspect ratio of the loop (14), > 0.
    gamma : {0, pi}
        Final reference of phi (43).
    tol : float
        ``reached`` once max|x_i| <= tol was measured; u = 0 from then on.
    u_max : float, optional
        |u_i| <= u_max at every sample, by slowing the phase down ((1) is driftless).
    u_min : float, optional
        The smallest |u_i| the actuator expresses (a quantum): no phase is slowed below it.
    delay : {0, 1, 2}
        Samples between a measurement and the start of its input (computation, transport): the
        controller predicts the state at that instant with the exact hold flow of the inputs it
        has already sent.
    lag : float, optional
        Time constant (s) of a first-order actuator lag, u' = (command - u) / lag: each command is
        chosen so that the lagged input integrates over the sample to the one the law wants.
    theta : float, optional
        Pre-rotation angle (34)-(39); None fixes it from the first sample by (34).
    direction, d2_point : {0, 1, -1}
        Plan inputs of the law (see SwitchedFeedback).
    unit_input : bool
        False: the paper's law (each phase at |mu| = 1). True: the unit-input law u = K/||K||
        (``Design(unit_input=True)``): the same phases, protocol and memory, each sample planned on
        the unit clock, ||u|| <= 1 at every sample (a travel at most 0.2 rad a sample).
    design : crosschain.Design, optional
        alpha, gamma, theta, the plan and unit_input in one; exclusive with those keywords.

    Attributes
    ----------
    memory : numpy.ndarray, shape (N_MEMORY,)
        The controller state (fields MEMORY_FIELDS); all zeros = not started.

    Examples
    --------
    >>> import numpy as np, crosschain
    >>> ctrl = crosschain.DigitalController(1e-2)
    >>> x = np.array(crosschain.PAPER_X0)
    >>> while not ctrl.done:
    ...     x = crosschain.flow_constant_input(x, ctrl(x), 1e-2)
    >>> ctrl.reached, bool(np.abs(x).max() <= 1e-6)
    (True, True)
    """

    def __init__(self, dt: float, *, alpha: float = 1.0, gamma: float = math.pi, tol: float = 1e-6,
                 u_max: float | None = None, u_min: float | None = None, delay: int = 0,
                 lag: float | None = None, theta: float | None = None, direction: int = 0, d2_point: int = 0,
                 unit_input: bool = False, design=None) -> None:
        # one Design (crosschain.Design) carries alpha, gamma, theta, the plan and the law, validated there
        self.design = design_from(design, alpha=alpha, gamma=gamma, theta=theta, direction=direction,
                                  d2_point=d2_point)
        if flag(unit_input, "unit_input") and not self.design.unit_input:
            if design is not None:
                raise ValueError("unit_input: give it in design= (Design(unit_input=True)) or as a keyword, not both")
            self.design = replace(self.design, unit_input=True)
        self.unit_input = self.design.unit_input
        self.dt = positive(dt, "dt")
        if self.dt < MIN_DT:
            raise ValueError(f"dt: must be >= {MIN_DT:g}, got {self.dt:g}")
        if self.dt > DT_MAX:
            raise ValueError(f"dt: must be <= {DT_MAX:g} s, got {self.dt:g}: the law travels its loop at 1 rad/s "
                             f"and a held travel needs at most {DT_MAX:g} rad per sample to follow it")
        self.alpha = self.design.alpha
        self.gamma_index = self.design.gamma.index
        self.gamma = self.design.gamma.value
        self.tol = positive(tol, "tol")
        if self.tol > MAX_REACH_TOL:
            raise ValueError(f"tol: the done tolerance must be <= {MAX_REACH_TOL:g} (a larger one is no target), "
                             f"got {self.tol:g}")
        self.u_max = None if u_max is None else positive(u_max, "u_max")
        self.u_min = None if u_min is None else positive(u_min, "u_min")
        if self.u_min is not None and self.u_max is not None and self.u_min >= self.u_max:
            raise ValueError(f"u_min: must be below u_max = {self.u_max:g}, got {self.u_min:g}")
        self.delay = _delay(delay)
        self.lag = None if lag is None else positive(lag, "lag")
        self.theta = self.design.theta
        self.direction = self.design.direction
        self.d2_point = self.design.d2_point
        # the generated step's parameters, in its argument order (the NumPy, CasADi and C steps take them all)
        self.params = (self.alpha, self.dt, self.tol, 0.0 if self.u_max is None else self.u_max,
                     0.0 if self.u_min is None else self.u_min, 0.0 if self.theta is None else self.theta,
                     0.0 if self.theta is None else 1.0, float(self.direction), float(self.d2_point),
                     float(self.delay), 0.0 if self.lag is None else self.lag, 1.0 if self.unit_input else 0.0)
        if self.delay == 0 and self.lag is None and self.u_min is None:
            self._step = _STEP_PLAIN[self.unit_input][self.gamma_index]
            self._par = self.params[:4] + self.params[5:9]  # without u_min, delay, lag, unit_input
        else:
            self._step, self._par = _STEP[self.gamma_index], self.params
        self._m: tuple[float, ...] = (0.0,) * N_MEMORY

    # --- the pure step (python-control, batch and replay use it) ---------------------------

    def step(self, memory, x, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(u, memory') for the measured state x, its time stamp t and memory, without changing ``self``.

        Parameters
        ----------
        memory : array_like, shape (N_MEMORY,)
            Controller memory (all zeros: not started).
        x : array_like, shape (5,)
            Measured state.
        t : float, optional
            Time stamp of the measurement (s), after the previous one; None: the previous plus dt.

        Returns
        -------
        u : numpy.ndarray, shape (2,)
        memory : numpy.ndarray, shape (N_MEMORY,)
        """
        ml = _floats(memory, N_MEMORY)
        if ml is None:
            m = np.asarray(memory, dtype=float)
            if m.shape != (N_MEMORY,) or not np.all(np.isfinite(m)):
                raise ValueError(f"memory: expected {N_MEMORY} finite floats, got shape {m.shape}")
            ml = m.tolist()
        xs = _floats(x, 5)
        if xs is None:
            xa, single = as_array(x, "x", 5)  # raises the ValueError naming x
            if not single:
                raise ValueError("x: expected one state of shape (5,)")
            xs = xa.tolist()
        ts = ml[_IT] + self.dt if t is None else _stamp(t, ml[_IT], ml[0] > 0.5)
        out = self._step(xs, ml, ts, *self._par)
        return _array((out[0], out[1])), _array(out[2:])

    def __call__(self, x, t: float | None = None) -> np.ndarray:
        """u for the measured state x with time stamp t (None: the last one plus dt), shape (2,).

        Call exactly once per sample; the input is applied ``delay`` samples later and held for one.
        """
        xs = _floats(x, 5)
        if xs is None:
            xs = as_array(x, "x", 5)[0].tolist()  # raises the ValueError naming x
            if len(xs) != 5:
                raise ValueError("x: expected one state of shape (5,)")
        m = self._m
        ts = m[_IT] + self.dt if t is None else _stamp(t, m[_IT], m[0] > 0.5)
        out = self._step(xs, m, ts, *self._par)
        self._m = out[2:]
        return _array((out[0], out[1]))

    def reset(self) -> None:
        """Forget everything: the next call starts again (theta by (34) when not given)."""
        self._m = (0.0,) * N_MEMORY

    # --- the memory, named -----------------------------------------------------------------

    @property
    def memory(self) -> np.ndarray:
        """The memory vector (a copy), fields MEMORY_FIELDS; all zeros = not started."""
        return np.array(self._m)

    @memory.setter
    def memory(self, value) -> None:
        m = np.asarray(value, dtype=float)
        if m.shape != (N_MEMORY,) or not np.all(np.isfinite(m)):
            raise ValueError(f"memory: expected {N_MEMORY} finite floats, got shape {m.shape}")
        self._m = tuple(float(v) for v in m)

    @staticmethod
    def mode_of(memory) -> int:
        """The mode (index into crosschain.MODE_NAMES) held in a memory vector."""
        return round(float(memory[_I["mode"]]))

    @staticmethod
    def status_of(memory) -> DigitalStatus:
        """The status held in a memory vector."""
        return DigitalStatus(round(float(memory[_ISTATUS])))

    @staticmethod
    def done_of(memory) -> bool:
        """True when the memory says the controller has ended (reached tol, or why not: status_of)."""
        return float(memory[_ISTATUS]) > 0.5

    @property
    def mode(self) -> Mode:
        """Mode of the current phase (a crosschain.Mode of the generated mode table; ORIGIN once done)."""
        return Mode(self.mode_of(self._m))

    @property
    def status(self) -> DigitalStatus:
        """RUNNING, REACHED, or why the controller ended without reaching tol (STALLED, DIVERGING, EXHAUSTED)."""
        return self.status_of(self._m)

    @property
    def done(self) -> bool:
        """True once the controller has ended: reached tol (``reached``) or not converging (``status``,
        ``reason``); u = 0 from then on. A loop ``while not ctrl.done`` always ends."""
        return self._m[_ISTATUS] > 0.5

    @property
    def reached(self) -> bool:
        """True once max|x_i| <= tol was measured (at the instant the last input ends, with a delay)."""
        return self.status is DigitalStatus.REACHED

    @property
    def reason(self) -> str:
        """Why the controller is where it is, in one line (the status and the sizes it was judged on)."""
        m = dict(zip(MEMORY_FIELDS, self._m, strict=True))
        text = f"{self.status.name}: {_MEANING[self.status.value]}"
        if self.status.value > 1:
            text += (f" (after {int(m['cycle'])} cycles and {int(m['n_phases'])} phases; homogeneous size at the last "
                     f"cycle start {m['size_cycle']:.3g}, at the first sample {m['size0']:.3g})")
        return text

    @property
    def started(self) -> bool:
        return self._m[_I["started"]] > 0.5

    @property
    def cycle(self) -> int:
        """Cycles started so far (a cycle ends with Case 1, or Case 2 when no Case 1 follows)."""
        return int(self._m[_I["cycle"]])

    @property
    def n_mode_changes(self) -> int:
        """Mode changes since the first sample."""
        return int(self._m[_I["n_changes"]])

    @property
    def theta_used(self) -> float | None:
        """The pre-rotation in use (fixed at the first sample), None before it."""
        return self._m[_I["theta"]] if self.started else None

    def as_nlsys(self, **kw):
        """This controller as a discrete-time python-control NonlinearIOSystem (crosschain[control])."""
        from crosschain._backends.control import as_nlsys

        return as_nlsys(self, **kw)

    def __repr__(self) -> str:
        return (f"DigitalController(dt={self.dt}, alpha={self.alpha}, gamma={self.design.gamma!r}, tol={self.tol}, "
                f"u_max={self.u_max}, u_min={self.u_min}, delay={self.delay}, lag={self.lag}, theta={self.theta}, "
                f"direction={self.direction}, d2_point={self.d2_point}, unit_input={self.unit_input})")


def step_batch(X, M, *, dt: float, alpha=1.0, gamma: float = math.pi, tol: float = 1e-6, u_max: float = 0.0,
               u_min: float = 0.0, delay: int = 0, lag: float = 0.0, theta=None, direction=0, d2_point=0,
               unit_input: bool = False, t=None) -> tuple[np.ndarray, np.ndarray]:
    """One sample for a batch of independent controllers (vectorised generated NumPy step).

    Public as ``crosschain.digital_step_batch``: row i is ``DigitalController.step(M[i], X[i], t[i])``
    of a controller with the same parameters.

    Parameters
    ----------
    X : array_like, shape (n, 5)
        Measured states.
    M : array_like, shape (n, N_MEMORY)
        Their memories (all zeros: not started).
    dt : float
        Sampling period, in (0, DT_MAX] s.
    alpha, theta : float or array_like of shape (n,)
        Per-controller design (theta None: (34) at each controller's first sample).
    gamma : {0, pi}
        Final reference of phi (43), one for the batch.
    tol : float
        Done tolerance on max|x_i|.
    u_max, u_min : float
        Bound on |u_i| and the smallest |u_i| the actuator expresses; 0 for none.
    delay : {0, 1, 2}
        Samples between the measurement and the start of its input.
    lag : float
        Time constant of a first-order actuator lag (s) to invert; 0: none.
    direction, d2_point : {0, 1, -1} or array_like of shape (n,)
        Plan inputs of the law.
    unit_input : bool
        The unit-input law u = K/||K|| (DigitalController's ``unit_input``), one for the batch.
    t : float or array_like of shape (n,), optional
        Time stamps of the measurements; None: each controller's previous stamp plus dt.

    Returns
    -------
    U : numpy.ndarray, shape (n, 2)
    M : numpy.ndarray, shape (n, N_MEMORY)
    """
    from crosschain._generated import numpy_kernels as K

    X, M, par = _batch_arguments(X, M, dt=dt, alpha=alpha, tol=tol, u_max=u_max, u_min=u_min, delay=delay,
                                 lag=lag, theta=theta, direction=direction, d2_point=d2_point)
    par = (*par, 1.0 if flag(unit_input, "unit_input") else 0.0)
    fn = getattr(K, _NUMPY_STEP[gamma_index(gamma)])
    stamps = M[:, _IT] + par[1] if t is None else np.broadcast_to(real_array(t, "t"), (M.shape[0],))
    out = fn(X, M, stamps, *par)
    return out[:, :2], out[:, 2:]


def _batch_arguments(X, M, *, dt, alpha, tol, u_max, u_min, delay, lag, theta, direction, d2_point) -> tuple:
    """The arguments of step_batch, validated (ValueError naming the argument), in the kernel's order."""
    X, single = as_array(X, "X", 5)
    if single:
        raise ValueError("X: expected a batch of states of shape (n, 5); DigitalController.step takes one")
    n = X.shape[0]
    M = real_array(M, "M")
    if M.shape != (n, N_MEMORY):
        raise ValueError(f"M: expected shape ({n}, {N_MEMORY}) (a memory per state of X), got {M.shape}")

    def per_state(value, name: str, check) -> np.ndarray | float:
        if np.ndim(value) == 0:
            return check(value, name)
        arr = real_array(value, name)
        if arr.shape != (n,):
            raise ValueError(f"{name}: expected a number or shape ({n},), got {arr.shape}")
        for v in arr:
            check(v, name)
        return arr

    dt = positive(dt, "dt")
    if not MIN_DT <= dt <= DT_MAX:
        raise ValueError(f"dt: must be in [{MIN_DT:g}, {DT_MAX:g}] s, got {dt:g}")
    tol = positive(tol, "tol")
    if tol > MAX_REACH_TOL:
        raise ValueError(f"tol: the done tolerance must be <= {MAX_REACH_TOL:g}, got {tol:g}")
    u_max = 0.0 if u_max == 0 else positive(u_max, "u_max")  # 0: no limit
    u_min = 0.0 if u_min == 0 else positive(u_min, "u_min")  # 0: no minimum
    lag = 0.0 if lag == 0 else positive(lag, "lag")  # 0: no lag
    alpha = per_state(alpha, "alpha", check_alpha)
    th = 0.0 if theta is None else per_state(theta, "theta", real)
    direction = per_state(direction, "direction", plan_sign)
    d2_point = per_state(d2_point, "d2_point", plan_sign)
    return X, M, (alpha, dt, tol, u_max, u_min, th, 0.0 if theta is None else 1.0, direction, d2_point,
                  float(_delay(delay)), lag)


__all__ = ["DT_MAX", "MEMORY_FIELDS", "N_MEMORY", "DigitalController", "DigitalStatus", "step_batch"]
