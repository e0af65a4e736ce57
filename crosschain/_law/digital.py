"""The switched law of Section III-D as a sampled-data hybrid controller with memory.

``u = ctrl(x)`` exactly once per sample; the plant holds u for ``dt``. The step is the
generated ``crosschain_digital_step_<g0|gpi>`` (derive/digital.py, one SymPy program
emitted as a scalar Python kernel, NumPy, CasADi and C); this module validates the
arguments, keeps the memory vector and names its fields.
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._core.design import design_from
from crosschain._core.modes import Mode
from crosschain._core.validate import MAX_REACH_TOL, MIN_DT, as_array, gamma_index, positive
from crosschain._generated import digital_scalar as _scalar

MEMORY_FIELDS: tuple[str, ...] = tuple(_scalar.MEMORY)
N_MEMORY = len(MEMORY_FIELDS)
_I = {name: i for i, name in enumerate(MEMORY_FIELDS)}
_STEP = (_scalar.crosschain_digital_step_g0, _scalar.crosschain_digital_step_gpi)
_NUMPY_STEP = ("crosschain_digital_step_g0", "crosschain_digital_step_gpi")


class DigitalController:
    """The switched feedback of Section III-D (corrected) as a digital controller with memory.

    Call it once per sample with the measured state; hold the returned input for ``dt``.
    A phase (travel along the loop, z1 at the far end of D1, z2 at D2, r -> 0, d -> 0,
    exit from D, enlarge) ends when its closed-form remaining time runs out; the last
    sample of a phase is scaled so that its set is reached at the sample instant. After a
    cycle the residual is steered again with tolerances scaled to its size, down to
    ``tol``. See docs/digital.md.

    Parameters
    ----------
    dt : float
        Sampling period, > 0.
    alpha : float
        Aspect ratio of the loop (14), > 0.
    gamma : {0, pi}
        Final reference of phi (43).
    tol : float
        ``done`` once max|x_i| <= tol; u = 0 from then on.
    u_max : float, optional
        |u_i| <= u_max at every sample, by slowing the phase down ((1) is driftless).
    theta : float, optional
        Pre-rotation angle (34)-(39); None fixes it from the first sample by (34).
    direction, d2_point : {0, 1, -1}
        Plan inputs of the law (see SwitchedFeedback).
    design : object, optional
        Anything with ``alpha``, ``gamma``, ``theta``, ``direction``, ``d2_point``
        attributes (crosschain's Design); overrides those keywords. A Design with
        ``unit_input=True`` is refused (ValueError): the controller's sample timing is
        planned in the paper law's time (docs/control_law.md).

    Attributes
    ----------
    memory : numpy.ndarray, shape (N_MEMORY,)
        The controller state (fields MEMORY_FIELDS); all zeros = not started.

    Examples
    --------
    >>> import numpy as np, crosschain
    >>> ctrl = crosschain.DigitalController(1e-2)
    >>> x = np.array(crosschain.PAPER_X0)
    >>> for _ in range(3000):
    ...     x = crosschain.flow_constant_input(x, ctrl(x), 1e-2)
    >>> ctrl.done, bool(np.abs(x).max() <= 1e-6)
    (True, True)
    """

    def __init__(self, dt: float, *, alpha: float = 1.0, gamma: float = math.pi, tol: float = 1e-6,
                 u_max: float | None = None, theta: float | None = None, direction: int = 0,
                 d2_point: int = 0, design=None) -> None:
        # one Design (crosschain.Design) carries alpha, gamma, theta and the plan, validated there
        self.design = design_from(design, alpha=alpha, gamma=gamma, theta=theta, direction=direction,
                                  d2_point=d2_point)
        if getattr(self.design, "unit_input", False):
            raise ValueError("design: unit_input=True is not supported by the DigitalController: its generated step "
                             "plans each phase's samples in the paper law's time (|mu| = 1; the last sample of a "
                             "phase is scaled to land on its set), so u / ||u|| would end phases at the wrong "
                             "samples; use simulate(method='hybrid') or solve_switched for the unit-input law")
        self.dt = positive(dt, "dt")
        if self.dt < MIN_DT:
            raise ValueError(f"dt: must be >= {MIN_DT:g}, got {self.dt:g}")
        self.alpha = self.design.alpha
        self.gamma_index = self.design.gamma.index
        self.gamma = self.design.gamma.value
        self.tol = positive(tol, "tol")
        if self.tol > MAX_REACH_TOL:
            raise ValueError(f"tol: the done tolerance must be <= {MAX_REACH_TOL:g} (a larger one is no target), "
                             f"got {self.tol:g}")
        self.u_max = None if u_max is None else positive(u_max, "u_max")
        self.theta = self.design.theta
        self.direction = self.design.direction
        self.d2_point = self.design.d2_point
        self._step = _STEP[self.gamma_index]
        self._par = (self.alpha, self.dt, self.tol, 0.0 if self.u_max is None else self.u_max,
                     0.0 if self.theta is None else self.theta, 0.0 if self.theta is None else 1.0,
                     float(self.direction), float(self.d2_point))
        self._m: tuple[float, ...] = (0.0,) * N_MEMORY

    # --- the pure step (python-control, batch and replay use it) ---------------------------

    def step(self, memory, x) -> tuple[np.ndarray, np.ndarray]:
        """(u, memory') for the measured state x and memory, without changing ``self``.

        Parameters
        ----------
        memory : array_like, shape (N_MEMORY,)
            Controller memory (all zeros: not started).
        x : array_like, shape (5,)
            Measured state.

        Returns
        -------
        u : numpy.ndarray, shape (2,)
        memory : numpy.ndarray, shape (N_MEMORY,)
        """
        m = np.asarray(memory, dtype=float)
        if m.shape != (N_MEMORY,) or not np.all(np.isfinite(m)):
            raise ValueError(f"memory: expected {N_MEMORY} finite floats, got shape {m.shape}")
        xs, single = as_array(x, "x", 5)
        if not single:
            raise ValueError("x: expected one state of shape (5,)")
        out = self._step(xs.tolist(), m.tolist(), *self._par)
        return np.array(out[:2]), np.array(out[2:])

    def __call__(self, x) -> np.ndarray:
        """u for the measured state x (call exactly once per sample), shape (2,)."""
        try:
            xs = [float(v) for v in x]
        except (TypeError, ValueError):
            xs = []
        if len(xs) != 5 or not all(math.isfinite(v) for v in xs):
            xs = as_array(x, "x", 5)[0].tolist()  # raises the ValueError naming x
            if len(xs) != 5:
                raise ValueError("x: expected one state of shape (5,)")
        out = self._step(xs, self._m, *self._par)
        self._m = out[2:]
        return np.array(out[:2])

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
    def done_of(memory) -> bool:
        """True when the memory says the state was within tol."""
        return float(memory[_I["done"]]) > 0.5

    @property
    def mode(self) -> Mode:
        """Mode of the current phase (a crosschain.Mode of the generated mode table; ORIGIN once done)."""
        return Mode(self.mode_of(self._m))

    @property
    def done(self) -> bool:
        """True once max|x_i| <= tol was measured; u = 0 from then on."""
        return self.done_of(self._m)

    @property
    def started(self) -> bool:
        return self._m[_I["started"]] > 0.5

    @property
    def cycle(self) -> int:
        """Cycles started so far (a cycle ends with Case 2 or Case 1; the next steers the residual)."""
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
        return (f"DigitalController(dt={self.dt}, alpha={self.alpha}, gamma={self.gamma}, tol={self.tol}, "
                f"u_max={self.u_max}, theta={self.theta}, direction={self.direction}, d2_point={self.d2_point})")


def step_batch(X, M, *, dt: float, alpha=1.0, gamma: float = math.pi, tol: float = 1e-6, u_max: float = 0.0,
               theta=None, direction=0, d2_point=0) -> tuple[np.ndarray, np.ndarray]:
    """One sample for a batch of independent controllers (vectorised generated NumPy step).

    Parameters
    ----------
    X : array_like, shape (n, 5)
        Measured states.
    M : array_like, shape (n, N_MEMORY)
        Their memories.
    alpha, theta : float or array_like of shape (n,)
        Per-controller design (theta None: (34) at each controller's first sample).
    u_max : float
        0 for no limit.

    Returns
    -------
    U : numpy.ndarray, shape (n, 2)
    M : numpy.ndarray, shape (n, N_MEMORY)
    """
    from crosschain._generated import numpy_kernels as K

    fn = getattr(K, _NUMPY_STEP[gamma_index(gamma)])
    fixed = 0.0 if theta is None else 1.0
    th = 0.0 if theta is None else theta
    out = fn(X, M, alpha, dt, tol, u_max, th, fixed, direction, d2_point)
    return out[:, :2], out[:, 2:]





class CDigitalController(DigitalController):
    """The same controller, its step in compiled C (generated/c/crosschain_digital.c via ctypes).

    Same parameters and protocol as DigitalController; needs gcc once (crosschain.compile_library).
    Used to check that the C and Python controllers give the same inputs, and by C users as the
    reference of the struct API (crosschain_digital_init / _step).
    """

    def __init__(self, dt: float, *, library=None, **kw) -> None:
        import ctypes

        from crosschain._backends.build import cdll, compile_library

        super().__init__(dt, **kw)
        lib = cdll(compile_library() if library is None else library)

        class _State(ctypes.Structure):
            _fields_ = [("gamma_pi", ctypes.c_int), ("par", ctypes.c_double * 8),
                        ("m", ctypes.c_double * N_MEMORY)]

        self._state = _State()
        self._x = (ctypes.c_double * 5)()
        self._u = (ctypes.c_double * 2)()
        init = lib.crosschain_digital_init
        init.argtypes = [ctypes.POINTER(_State), ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_double,
                         ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_int, ctypes.c_int]
        init.restype = ctypes.c_int
        p = self._par
        if init(ctypes.byref(self._state), self.dt, self.alpha, self.gamma_index, self.tol, p[3], p[4], int(p[5]),
                self.direction, self.d2_point):
            raise ValueError("crosschain_digital_init rejected the parameters")
        self._cstep = lib.crosschain_digital_step
        self._cstep.argtypes = [ctypes.POINTER(_State), ctypes.c_void_p, ctypes.c_void_p]
        self._cstep.restype = ctypes.c_int
        self._ref = ctypes.byref(self._state)

    def __call__(self, x) -> np.ndarray:
        xs = as_array(x, "x", 5)[0]
        if xs.ndim != 1:
            raise ValueError("x: expected one state of shape (5,)")
        self._x[:] = xs.tolist()
        self._state.m[:] = self._m
        if self._cstep(self._ref, self._x, self._u):
            raise RuntimeError("crosschain_digital_step failed")
        self._m = tuple(self._state.m)
        return np.array(self._u[:])
__all__ = ["MEMORY_FIELDS", "N_MEMORY", "CDigitalController", "DigitalController", "step_batch"]
