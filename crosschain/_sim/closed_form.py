"""The closed forms of a phase (derive/phases.py): the law's decision with the duration and end state of
the phase it starts, and a travel's dense states along its loop.

The generated ``crosschain_step_<g>`` returns, at x, the law's decision together with the duration
of the phase it starts, its end state and its peak ||u|| (travel: x(t) = Rot_theta x(r, d, phi0 +
mu2 t, z1, z2); every other phase: constant u, the affine flow x + t f(x, u) of (1)). It is
evaluated as the generated CasADi Function (its virtual machine, no compiler needed): one state
through a Function bound to NumPy buffers (~3 us a call), a batch through ``Function.map``
(``crosschain._backends.casadi.casadi_batch``). The map evaluates the same instructions per state
as the single call, so a state gets the same bits alone or in a batch of any size (tested).
"""

from __future__ import annotations

import threading

import numpy as np

from crosschain._backends.casadi import casadi_batch, load_function
from crosschain._core.kernels import SUFFIX
from crosschain._core.modes import Gamma, Mode
from crosschain._generated import numpy_kernels as K
from crosschain._generated import scalar_kernels as S

STEP_FIELDS = K.STEP_OUTPUTS
GAMMA_C = (Gamma.ZERO.center, Gamma.PI.center)  # branch centre of phi by gamma index (44)
F = {k: i for i, k in enumerate(STEP_FIELDS)}
I_MODE, I_MU, I_U, I_PSI, I_TAU, I_XEND, I_PEAK = (F["mode"], F["mu1"], F["u1"], F["psi"], F["tau"], F["x1_end"],
                                                  F["u_peak"])
# a phase this short (relative to 1 + t) is "vanishing"; more than STALL_AFTER in a row: the law has stalled
SHORT_RTOL = 1e-13
STALL_AFTER = 3


def no_duration(mode: int, t: float) -> str:
    """The error of a phase without finite duration (one message for one state and for a batch)."""
    m = Mode(int(mode))
    return f"phase {m.label} (Case {m.case}) has no finite duration at t = {t}"


def _step_name(gi: int) -> str:
    return f"crosschain_step_{SUFFIX[gi]}"


class _OneStep:
    """The step Function of one gamma bound to NumPy buffers: one state per call, no conversion."""

    def __init__(self, gi: int) -> None:
        fn = load_function(_step_name(gi))
        self.x = np.zeros(5)
        self.par = [np.zeros(1) for _ in range(fn.n_in() - 1)]
        self.out = np.zeros(fn.size1_out(0))
        self.buf, self.trigger = fn.buffer()
        for i, a in enumerate([self.x, *self.par]):
            self.buf.set_arg(i, memoryview(a))
        self.buf.set_res(0, memoryview(self.out))

    def __call__(self, x: np.ndarray, par: tuple[float, ...]) -> np.ndarray:
        self.x[:] = x
        for a, v in zip(self.par, par, strict=True):
            a[0] = v
        self.trigger()
        return self.out.copy()


_LOCAL = threading.local()  # buffers are per thread: concurrent runs never share them


def step_one(x, gi: int, par: tuple[float, ...]) -> np.ndarray:
    """STEP_FIELDS at one state: par = (alpha, theta, eps_phi, eps_r, eps_z, direction, d2_point)."""
    steps = getattr(_LOCAL, "steps", None)
    if steps is None:
        steps = _LOCAL.steps = {}
    fn = steps.get(gi)
    if fn is None:
        fn = steps[gi] = _OneStep(gi)
    return fn(x, par)


def step_batch(X: np.ndarray, gi: int, par: tuple[np.ndarray, ...]) -> np.ndarray:
    """STEP_FIELDS at a batch of states (n, 5); each parameter a scalar or shape (n,)."""
    return casadi_batch(_step_name(gi), X, *par)


_MONOMIALS = K.LOOP_MONOMIALS  # (a, b, e): the column phi^a cos^b sin^e of crosschain_loop_coeffs_<g>
_TOP_C = max(b for _, b, _ in _MONOMIALS)
_TOP_S = max(e for _, _, e in _MONOMIALS)


def _powers(v: np.ndarray, top: int) -> list:
    out = [None, v]  # None: the power 0, a factor 1 left out
    for _ in range(top - 1):
        out.append(out[-1] * v)
    return out


def loop_basis(phi: np.ndarray) -> np.ndarray:
    """The travel's monomials (LOOP_MONOMIALS) at the samples phi, shape (K, n): one sin and one
    cos a sample, the powers as products."""
    cs, ss = _powers(np.cos(phi), _TOP_C), _powers(np.sin(phi), _TOP_S)
    out = np.empty((len(_MONOMIALS), phi.size))
    for row, (a, b, e) in zip(out, _MONOMIALS, strict=True):
        factors = [f for f in (phi if a else None, cs[b], ss[e]) if f is not None]
        if not factors:
            row.fill(1.0)
        elif len(factors) == 1:
            row[:] = factors[0]
        else:
            np.multiply(factors[0], factors[1], out=row)
            for f in factors[2:]:
                row *= f
    return out


def loop_coeffs(xi0, mu2: float, alpha: float, gi: int, theta: float) -> np.ndarray:
    """(7, K): the coefficients of a travel's x, u in its monomials (generated crosschain_loop_coeffs_<g>)."""
    r, d, _, z1, z2 = (float(v) for v in xi0)
    coeffs = (S.crosschain_loop_coeffs_gpi if gi else S.crosschain_loop_coeffs_g0)(r, d, z1, z2, mu2, alpha, theta)
    return np.array(coeffs).reshape(7, -1)


def travel_states(xi0, mu2: float, ts, alpha: float, gi: int, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """x(t) and u(t) along a travel phase from xi0 = (r, d, phi0, z1, z2): phi = phi0 + mu2 t.

    The loop in closed form, crosschain_loop_<g>, as (its coefficients, generated
    crosschain_loop_coeffs_<g>, evaluated once for the phase's r, d, z) @ (its monomials at the
    samples): the same polynomial in a few array passes.
    """
    phi = xi0[2] + mu2 * np.asarray(ts, dtype=float)
    out = (loop_coeffs(xi0, mu2, alpha, gi, theta) @ loop_basis(phi)).T
    return out[:, :5], out[:, 5:]


def xi_start(row: np.ndarray, gi: int) -> np.ndarray:
    """(r, d, phi, z1, z2) at the start of the phase of step row ``row`` (phi in the law's branch)."""
    return np.array([row[F["r"]], row[F["d"]], row[I_PSI] + GAMMA_C[gi], row[F["z1"]], row[F["z2"]]])


def end_state(x, row, tau, gi, alpha, theta) -> np.ndarray:
    """State after tau of the phase `row` starts at x (tau <= the phase's duration)."""
    if tau == row[I_TAU]:
        return row[I_XEND:I_XEND + 5].copy()
    if int(row[I_MODE]) == Mode.TRAVEL:
        xe, _ = travel_states(xi_start(row, gi), row[I_MU + 1], [tau], alpha, gi, theta)
        return xe[0]
    return x + tau * K.crosschain_f(x, row[I_U:I_U + 2])


__all__ = [
    "GAMMA_C",
    "I_MODE",
    "I_MU",
    "I_PEAK",
    "I_PSI",
    "I_TAU",
    "I_U",
    "I_XEND",
    "SHORT_RTOL",
    "STALL_AFTER",
    "STEP_FIELDS",
    "F",
    "end_state",
    "loop_basis",
    "loop_coeffs",
    "no_duration",
    "step_batch",
    "step_one",
    "travel_states",
    "xi_start",
]
