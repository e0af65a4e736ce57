"""CFeedback: the complete static feedback u = K(x) called directly through ctypes (about a microsecond
a call), thread-safe, in the branching C of ``generated/c/crosschain_feedback.c`` (derive's C emitter)."""

from __future__ import annotations

import ctypes
import math
import threading
from pathlib import Path

import numpy as np

from crosschain._backends.build import cdll, compile_library
from crosschain._core.design import Design, DesignFields, fixed_design
from crosschain._core.unit import unit_inputs
from crosschain._core.validate import as_array, check_switching_tol, check_tolerance_scale, path_like, positive

_SCALAR_TYPES = (float, int, np.float64)  # list or tuple entries CFeedback copies without as_array
_F64 = np.dtype(np.float64)  # native-order float64: the dtype CFeedback copies without as_array
_isfinite = math.isfinite


class _Workspace:
    """One thread's buffers for a CFeedback: x, u and the pointers the C function takes.

    ctypes releases the GIL during the call, so two threads sharing these buffers would
    overwrite each other's x or u mid-call; each thread gets its own.
    """

    __slots__ = ("call_args", "u", "x")

    def __init__(self, k: np.ndarray) -> None:
        self.x = np.zeros(5)
        self.u = np.zeros(2)
        ptr = ctypes.c_void_p
        self.call_args = (ptr(self.x.ctypes.data), ptr(k.ctypes.data), ptr(self.u.ctypes.data))


class CFeedback(DesignFields):
    """The static switched feedback u = K(x) of Section III-D, called directly in compiled C.

    The same law as :class:`crosschain.SwitchedFeedback` (the generated
    ``crosschain_feedback_<g0|gpi>``), in the branching C of
    generated/c/crosschain_feedback.c (``crosschain_feedback_<g0|gpi>_fast``: only
    the state's own mode and case are evaluated, unlike CasADi's C, which
    :func:`compiled_function` keeps serving), called through ctypes with
    preallocated buffers, so one call costs about a microsecond. Thread-safe:
    each thread calling an instance gets its own buffers (created on its first
    call). The parameters are keyword-only, with the names of SwitchedFeedback.

    Parameters
    ----------
    design : Design, optional
        The law's design choices in one frozen object (theta fixed, e.g. by
        ``Design.for_state(x0)``); exclusive with the loose keywords below.
    alpha : float
        Aspect ratio of the figure-8 loop (14), in ``crosschain.ALPHA_RANGE``.
    gamma : {0, pi}
        Final reference of phi (43).
    theta : float
        Pre-rotation angle (34).
    direction, d2_point : {0, 1, -1}
        The law's plan inputs, as in SwitchedFeedback (0: the law's cost chooses).
    tol, scale : float
        Switching-set tolerances as in SwitchedFeedback:
        eps = (tol, tol * scale, tol * scale**3) for (phi, r, z).
    library : str or Path, optional
        The compiled library; default :func:`compile_library` ``()``.

    With ``design.unit_input`` the wrapper returns K(x) / ||K(x)||_2 after the C call (0 at
    the origin). A C user calling ``crosschain_feedback_<g>`` directly adds one line after it:
    ``double n = hypot(u[0], u[1]); if (n > 0) { u[0] /= n; u[1] /= n; }``.

    Examples
    --------
    >>> K = CFeedback(alpha=1.0, gamma=0.0)  # doctest: +SKIP
    >>> K([1.0, 0.0, 0.0, 0.0, 0.0])  # doctest: +SKIP
    array([-1.,  0.])
    """

    def __init__(self, *, design: Design | None = None, alpha: float = 1.0, gamma: float = math.pi,
                 theta: float = 0.0, direction: int = 0, d2_point: int = 0, tol: float = 1e-9, scale: float = 1.0,
                 library: str | Path | None = None) -> None:
        self.design = design = fixed_design("CFeedback", design, alpha=alpha, gamma=gamma, theta=theta,
                                            direction=direction, d2_point=d2_point)
        # the scalar inputs of crosschain_feedback_*, in order: alpha, theta, eps (3), direction, d2_point
        self._par = np.array([design.alpha, design.theta, 0.0, 0.0, 0.0, design.direction, design.d2_point],
                             dtype=float)
        self.tol = check_switching_tol(tol)
        self.scale = check_tolerance_scale(scale)
        self.name = f"crosschain_feedback_{design.gamma.suffix}_fast"
        self.library = compile_library() if library is None else Path(path_like(library, "library"))
        lib = cdll(self.library)
        try:
            fn, prepare, nk = (getattr(lib, self.name + s) for s in ("", "_prepare", "_nk"))
        except AttributeError:
            raise RuntimeError(f"CFeedback: {self.library} has no {self.name}; build it with compile_library "
                               "(it compiles generated/c/crosschain_feedback.c)") from None
        # int name(const double *x, const double *k, double *u), called with the c_void_p of a _Workspace: a
        # private prototype without argtypes, which skips ctypes' per-argument conversion (~0.3 us a call)
        self._fn_addr = ctypes.cast(fn, ctypes.c_void_p).value
        self._fn = ctypes.CFUNCTYPE(ctypes.c_int)(self._fn_addr)
        prepare.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        prepare.restype = ctypes.c_int
        nk.restype = ctypes.c_int
        self._prepare = prepare
        self._k = np.zeros(nk())  # the parameters and what depends on them alone (<name>_prepare)
        batch = self._batch = lib.crosschain_fast_batch
        batch.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p,
                          ctypes.c_void_p, ctypes.c_long]
        batch.restype = ctypes.c_int
        self._local = threading.local()
        self.eps = (self.tol, self.tol * self.scale, self.tol * self.scale**3)

    def _workspace(self) -> _Workspace:
        """This thread's buffers (created on its first call)."""
        try:
            return self._local.ws
        except AttributeError:
            ws = self._local.ws = _Workspace(self._k)
            return ws

    @property
    def eps(self) -> tuple[float, float, float]:
        """(eps_phi, eps_r, eps_z) passed to the generated law (set them before sharing the instance)."""
        return tuple(float(v) for v in self._par[2:5])

    @eps.setter
    def eps(self, value) -> None:
        try:
            items = list(value)
        except TypeError:
            raise ValueError(f"eps: expected (eps_phi, eps_r, eps_z), got {value!r}") from None
        if len(items) != 3:
            raise ValueError(f"eps: expected 3 tolerances (eps_phi, eps_r, eps_z), got {len(items)}")
        self._par[2:5] = [positive(v, n) for v, n in zip(items, ("eps_phi", "eps_r", "eps_z"), strict=True)]
        if self._prepare(self._par.ctypes.data, self._k.ctypes.data):  # in place: the workspaces point at k
            raise RuntimeError(f"{self.name}_prepare returned an error")

    @classmethod
    def from_feedback(cls, feedback, *, library: str | Path | None = None) -> CFeedback:
        """The compiled twin of a :class:`crosschain.SwitchedFeedback` (same alpha, gamma, theta, eps, plan)."""
        out = cls(design=feedback.design, tol=feedback.tol, scale=feedback.scale, library=library)
        out.eps = feedback.eps
        return out

    def __call__(self, x) -> np.ndarray:
        """u = K(x) for one state x of shape (5,); returns a new array of shape (2,)."""
        try:
            ws = self._local.ws
        except AttributeError:
            ws = self._workspace()
        xb = ws.x
        if type(x) is np.ndarray and x.shape == (5,) and x.dtype is _F64:
            xb[:] = x
        elif type(x) in (list, tuple) and len(x) == 5 and all(type(v) in _SCALAR_TYPES for v in x):
            xb[:] = x
        else:
            xs, single = as_array(x, "x", 5)
            if not single:
                raise ValueError(f"x: expected one state of shape (5,), got {xs.shape}; use call_batch")
            xb[:] = xs
        if not all(map(_isfinite, xb.tolist())):
            raise ValueError("x: contains NaN or infinity")
        if self._fn(*ws.call_args):
            raise RuntimeError(f"{self.name} returned an error")
        return self._scaled(ws.u.copy())

    def call_batch(self, X) -> np.ndarray:
        """u = K(x) for a batch X of shape (n, 5); returns shape (n, 2).

        One ctypes call: the loop over the states runs in C
        (``crosschain_fast_batch`` of generated/c/crosschain_feedback.c).
        """
        xs, single = as_array(X, "X", 5)
        if single:
            raise ValueError(f"X: expected a batch of shape (n, 5), got {xs.shape}")
        xs = np.ascontiguousarray(xs)
        out = np.empty((xs.shape[0], 2))
        if self._batch(self._fn_addr, xs.shape[0], xs.ctypes.data, 5, self._k.ctypes.data, out.ctypes.data, 2):
            raise RuntimeError(f"{self.name} returned an error")
        return self._scaled(out)

    def _scaled(self, u: np.ndarray) -> np.ndarray:
        """The paper's u, or u / ||u|| for a unit-input design (Design.unit_input)."""
        return unit_inputs(u) if self.design.unit_input else u

    def __repr__(self) -> str:
        return f"CFeedback(design={self.design!r}, tol={self.tol}, scale={self.scale})"


__all__ = ["CFeedback"]
