"""The digital controller with its step in compiled C: the struct API of generated/c/crosschain_digital.h.

``CDigitalController`` has the parameters and protocol of ``DigitalController`` and calls
``crosschain_digital_init`` / ``_set_machine`` / ``_set_unit_input`` / ``_step_at`` on a struct of its
own through ctypes.
Safe with any number of instances in any number of threads: the struct type and the function
prototypes are built once per library (never re-declared per instance on the library's shared
function objects), each instance owns its struct and buffers, and the C step keeps no state
outside the struct it is given.
"""

from __future__ import annotations

import ctypes
import threading
from pathlib import Path

import numpy as np

from crosschain._core.validate import as_array
from crosschain._law.digital import N_MEMORY, DigitalController, _stamp
from crosschain._law.digital import _scalar as _generated

# par: the scalar arguments of the generated step, the time stamp first (derive/codegen/c_digital.py)
N_PAR = _generated.crosschain_digital_step_g0.__code__.co_argcount - 2  # all but x and m
_I_T = _generated.MEMORY.index("t_prev")


class _State(ctypes.Structure):
    _fields_ = [("gamma_pi", ctypes.c_int), ("par", ctypes.c_double * N_PAR), ("m", ctypes.c_double * N_MEMORY)]


_PTR = ctypes.POINTER(_State)
_DOUBLES = ctypes.POINTER(ctypes.c_double)
_PROTOTYPES = {  # name -> (restype, argtypes)
    "crosschain_digital_init": (ctypes.c_int, (_PTR, ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_double,
                                               ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_int,
                                               ctypes.c_int)),
    "crosschain_digital_set_machine": (ctypes.c_int, (_PTR, ctypes.c_double, ctypes.c_int, ctypes.c_double)),
    "crosschain_digital_set_unit_input": (ctypes.c_int, (_PTR, ctypes.c_int)),
    "crosschain_digital_step_at": (ctypes.c_int, (_PTR, _DOUBLES, ctypes.c_double, _DOUBLES)),
}
_LOCK = threading.Lock()
_FUNCTIONS: dict[str, dict[str, ctypes._CFuncPtr]] = {}


def _functions(library: Path) -> dict:
    """The struct API of one library, as private function objects (built once, under a lock)."""
    from crosschain._backends.build import cdll

    key = str(library)
    with _LOCK:
        if key not in _FUNCTIONS:
            lib = cdll(library)
            _FUNCTIONS[key] = {name: ctypes.CFUNCTYPE(res, *args)((name, lib))
                               for name, (res, args) in _PROTOTYPES.items()}
        return _FUNCTIONS[key]


class CDigitalController(DigitalController):
    """The same controller, its step in compiled C (generated/c/crosschain_digital.c via ctypes).

    Same parameters and protocol as DigitalController; needs gcc once (crosschain.compile_library).
    The reference of the C struct API (crosschain_digital_init / _set_machine / _step_at): on the same
    measured states it gives the same inputs as the Python controller, to rounding.

    Parameters
    ----------
    dt : float
        Sample time in seconds, at most 0.2 (as DigitalController).
    library : path, optional
        A compiled crosschain library to call; by default the one ``crosschain.compile_library()`` builds.
    **kw
        DigitalController's keyword parameters (alpha, gamma, tol, u_max, u_min, delay, lag, theta,
        direction, d2_point, unit_input, design).
    """

    def __init__(self, dt: float, *, library=None, **kw) -> None:
        from crosschain._backends.build import compile_library

        super().__init__(dt, **kw)
        self._fn = _functions(compile_library() if library is None else Path(library))
        self._state = _State()
        self._x = (ctypes.c_double * 5)()
        self._u = (ctypes.c_double * 2)()
        p = self.params
        ref = ctypes.byref(self._state)
        if self._fn["crosschain_digital_init"](ref, self.dt, self.alpha, self.gamma_index, self.tol, p[3], p[5],
                                                int(p[6]), self.direction, self.d2_point):
            raise ValueError("crosschain_digital_init rejected the parameters")
        if self._fn["crosschain_digital_set_machine"](ref, p[4], self.delay, p[10]):
            raise ValueError("crosschain_digital_set_machine rejected the parameters")
        if self._fn["crosschain_digital_set_unit_input"](ref, int(self.unit_input)):
            raise ValueError("crosschain_digital_set_unit_input rejected the parameters")

    def __call__(self, x, t: float | None = None) -> np.ndarray:
        xs = as_array(x, "x", 5)[0]
        if xs.ndim != 1:
            raise ValueError("x: expected one state of shape (5,)")
        m = self._m
        ts = m[_I_T] + self.dt if t is None else _stamp(t, m[_I_T], m[0] > 0.5)
        self._x[:] = xs.tolist()
        self._state.m[:] = m
        status = self._fn["crosschain_digital_step_at"](ctypes.byref(self._state), self._x, ts, self._u)
        if status:
            raise RuntimeError(f"crosschain_digital_step_at failed (status {status})")
        self._m = tuple(self._state.m)
        return np.array(self._u[:])


__all__ = ["CDigitalController"]
