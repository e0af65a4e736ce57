"""The (2, 3, 5) system type: two vector fields in a chart, their Hall frame, the flow of a held input.

A :class:`System` is q_dot = g1(q) u1 + g2(q) u2 on n states (5, or 6 for a quaternion attitude),
whose fields and first brackets span the tangent space off a named singular set (growth vector
(2, 3, 5)). What the steering method, the feedback and the optimal module may rely on is written in
the contract (the attribute and method names of this class). A subclass supplies the kernels
(generated NumPy and CasADi functions with its parameters bound); this class validates, shapes and
combines them.

Brackets follow [f, g] = Dg f - Df g. The chart at q_ref is the local coordinates in which the Hall
frame and the CasADi fields are written: for a state of 5 real coordinates it is the difference
q - q_ref (angles wrapped to [-pi, pi)); an attitude gets its own (the Gibbs vector of the relative
rotation).
"""

from __future__ import annotations

import math
import threading
import weakref
from functools import cached_property

import casadi
import numpy as np

from crosschain._core.validate import as_array, real

HALL_WORDS = ("g1", "g2", "[g1,g2]", "[g1,[g1,g2]]", "[g2,[g1,g2]]")  # columns of hall_frame


class System:
    """A driftless two-input system with growth vector (2, 3, 5) off its singular set.

    Attributes
    ----------
    name : str
        "sphere", "snake", "trailer", "body", "monge", or a user's name.
    state_names : tuple of str
        The n coordinates of a state, in order.
    input_names : tuple of (str, str)
        What u1 and u2 are.
    reference : str
        Where the model comes from, and what its parameters mean.
    singular_set : str
        Where the growth vector is not (2, 3, 5) (or the fields are not defined), as an equation.
    flow_tolerance : float
        0.0: :meth:`flow` is an exact closed form; otherwise the largest error of a held segment
        (max-norm, state units, relative to 1 + |q|) that the integrator is tested to.
    angles : tuple of int
        Indices of the state components that are angles (wrapped by :meth:`to_chart`).
    """

    name: str = ""
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, str] = ("u1", "u2")
    reference: str = ""
    singular_set: str = ""
    flow_tolerance: float = 0.0
    angles: tuple[int, ...] = ()

    # --- what a subclass supplies ---------------------------------------------------------------

    def _fields_batch(self, q: np.ndarray) -> np.ndarray:
        """(m, n) -> (m, n, 2), the fields in the state coordinates (nan/inf where undefined)."""
        raise NotImplementedError

    def _hall_batch(self, q: np.ndarray) -> np.ndarray:
        """(m, n) -> (m, 5, 5), the Hall frame in the chart at each q."""
        raise NotImplementedError

    def _casadi_chart_fields(self) -> casadi.Function:
        """(s, q_ref) -> (5, 2) fields in the chart at q_ref, the parameters bound."""
        raise NotImplementedError

    def _casadi_rhs(self) -> casadi.Function:
        """(q, u) -> q_dot in the state coordinates, the parameters bound (the integrator's field)."""
        raise NotImplementedError

    def _fields_key(self):
        """A hashable identity of the fields (equal keys, equal fields), or None: the CasADi models built
        from the fields (jets, landing) are then cached per object instead of shared by equal systems."""
        return None

    def _normalise(self, q: np.ndarray, name: str) -> np.ndarray:
        """Domain checks beyond shape and finiteness (e.g. a unit quaternion); returns the state."""
        return q

    def _flow(self, q: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
        """The state after holding u for h, unvalidated (default: the extrapolation integrator)."""
        return self._held_flow(q, u, h)

    # --- the contract ---------------------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of state coordinates."""
        return len(self.state_names)

    @property
    def params(self) -> dict[str, float]:
        """The parameters by name (also attributes of the system)."""
        return {}

    def state(self, q, name: str = "q") -> np.ndarray:
        """One validated state, shape (n,).

        Raises
        ------
        ValueError
            Naming ``name``: not n finite real numbers, or outside the state space.
        """
        arr, single = as_array(q, name, self.n)
        if not single:
            raise ValueError(f"{name}: expected one state of shape ({self.n},)")
        return self._normalise(arr, name)

    def _states(self, q, name: str) -> tuple[np.ndarray, bool]:
        arr, single = as_array(q, name, self.n)
        rows = np.atleast_2d(arr)
        return np.array([self._normalise(r, name) for r in rows]), single

    def fields(self, q) -> np.ndarray:
        """The fields g1, g2 as the columns of an (n, 2) array; q of shape (m, n) gives (m, n, 2).

        Raises
        ------
        ValueError
            Naming ``q``: a bad state, or a state on the singular set where the fields are not defined.
        """
        arr, single = self._states(q, "q")
        out = self._fields_batch(arr)
        if not np.all(np.isfinite(out)):
            raise ValueError(f"q: the fields are not defined on the singular set {self.singular_set}")
        return out[0] if single else out

    def rhs(self, q, u) -> np.ndarray:
        """q_dot = g1(q) u1 + g2(q) u2, shape (n,)."""
        u = _input(u)
        return self.fields(self.state(q)) @ u

    def flow(self, q, u, h) -> np.ndarray:
        """The state after holding the input u for the time h (either sign), shape (n,).

        Exact where the system has a closed form (``flow_tolerance == 0``); otherwise the
        extrapolation integrator of crosschain.systems._integrate, tested to ``flow_tolerance``.

        Raises
        ------
        ValueError
            Naming ``q``, ``u`` or ``h``; ``h`` also when the flow runs into the singular set first.
        """
        q = self.state(q)
        u = _input(u)
        h = real(h, "h")
        return self._flow(q, u, h)

    def rollout(self, q0, t, u) -> np.ndarray:
        """States at the grid t (shape (k + 1,), increasing) under u (shape (k, 2)) held on [t_j, t_j+1).

        Returns
        -------
        numpy.ndarray, shape (k + 1, n)
        """
        q = self.state(q0, "q0")
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
            raise ValueError("t: expected a finite non-decreasing grid of shape (k + 1,)")
        u = np.asarray(u, dtype=float).reshape(-1, 2) if np.size(u) else np.zeros((0, 2))
        if u.shape != (t.size - 1, 2) or not np.all(np.isfinite(u)):
            raise ValueError(f"u: expected finite inputs of shape ({t.size - 1}, 2), got {np.shape(u)}")
        return self._rollout(q, np.diff(t), u)

    def _rollout(self, q: np.ndarray, h: np.ndarray, u: np.ndarray) -> np.ndarray:
        """States after each hold h[j] of u[j] from q, validated (default: one flow per hold)."""
        out = np.empty((h.size + 1, self.n))
        out[0] = q
        for k, (hk, uk) in enumerate(zip(h, u, strict=True)):
            q = self._flow(q, uk, float(hk))
            out[k + 1] = q
        return out

    def hall_frame(self, q) -> np.ndarray:
        """The five Hall fields g1, g2, [g1,g2], [g1,[g1,g2]], [g2,[g1,g2]] in the chart at q, as columns.

        Returns
        -------
        numpy.ndarray, shape (5, 5) (or (m, 5, 5) for q of shape (m, n)); inf or nan on a singular
        set where the fields themselves are not defined.
        """
        arr, single = self._states(q, "q")
        with np.errstate(divide="ignore", invalid="ignore"):
            out = self._hall_batch(arr)
        return out[0] if single else out

    def regularity(self, q) -> float | np.ndarray:
        """|det H| / (|g1| |g2|)^5 of the Hall frame H at q: 0 exactly on the singular set.

        The ratio is unchanged when either input is rescaled (g1 -> a g1 and g2 -> b g2 scale det H
        by a^5 b^5), so it measures the frame, not the units of the inputs; it is written in the
        chart's units (lengths and radians). Where the fields blow up (the snake's D = 0) it tends
        to 0 with the determinant's lower order (the snake: like D^6).
        """
        H = self.hall_frame(q)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            scale = (np.linalg.norm(H[..., :, 0], axis=-1) * np.linalg.norm(H[..., :, 1], axis=-1)) ** 5
            ratio = np.abs(np.linalg.det(H)) / scale
        ratio = np.where(np.isfinite(ratio), ratio, 0.0)
        return float(ratio) if ratio.ndim == 0 else ratio

    def to_chart(self, q, q_ref) -> np.ndarray:
        """s in R^5: the local coordinates of q around q_ref (s = 0 at q_ref)."""
        arr, single = self._states(q, "q")
        s = self._to_chart(arr, self.state(q_ref, "q_ref"))
        return s[0] if single else s

    def from_chart(self, s, q_ref) -> np.ndarray:
        """The state with chart coordinates s around q_ref (the inverse of :meth:`to_chart`)."""
        arr, single = as_array(s, "s", 5)
        q = self._from_chart(np.atleast_2d(arr), self.state(q_ref, "q_ref"))
        return q[0] if single else q

    def distance(self, q, q_target) -> float:
        """What ``tol`` is compared with: the largest |s_j| of the chart of q at q_target (lengths in
        the system's units, angles in radians); subclasses with an attitude state their own."""
        return float(np.max(np.abs(self.to_chart(q, q_target))))

    def casadi_fields(self) -> casadi.Function:
        """casadi.Function (s, q_ref) -> (5, 2): the fields in the chart at q_ref (AD: jets, IPOPT)."""
        return self._chart_fields_function

    # --- defaults shared by the five-coordinate systems ------------------------------------------

    @cached_property
    def _chart_fields_function(self) -> casadi.Function:
        return self._casadi_chart_fields()

    @cached_property
    def _held_flow(self):
        from crosschain.systems._integrate import HeldFlow

        return HeldFlow(self._casadi_rhs(), self.n)

    def _to_chart(self, q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        s = q - q_ref
        for k in self.angles:
            s[:, k] = wrap(s[:, k])
        return s

    def _from_chart(self, s: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        return q_ref + s

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def _input(u) -> np.ndarray:
    arr, single = as_array(u, "u", 2)
    if not single:
        raise ValueError("u: expected one input of shape (2,)")
    return arr


_MODEL_LOCK = threading.Lock()
_MODELS_SHARED: dict[tuple, object] = {}  # by the fields' key: a handful of systems a process
_MODELS_OWN: dict[tuple, tuple[weakref.ref, object]] = {}  # by id, for systems without a fields key


def model_of(system, what: tuple, build):
    """``build()``, once per fields (``System._fields_key``: equal systems share it), else once per
    system object (dropped with it): the CasADi models derived from a system's fields."""
    fields_key = system._fields_key() if hasattr(system, "_fields_key") else None
    if fields_key is not None:
        key = (fields_key, *what)
        with _MODEL_LOCK:
            fn = _MODELS_SHARED.get(key)
        if fn is None:
            fn = build()
            with _MODEL_LOCK:
                _MODELS_SHARED[key] = fn
        return fn
    key = (id(system), *what)
    with _MODEL_LOCK:
        entry = _MODELS_OWN.get(key)
        if entry is not None and entry[0]() is system:
            return entry[1]
    fn = build()
    with _MODEL_LOCK:
        _MODELS_OWN[key] = (weakref.ref(system, lambda _r, key=key: _MODELS_OWN.pop(key, None)), fn)
    return fn


__all__ = ["HALL_WORDS", "System", "model_of", "wrap"]
