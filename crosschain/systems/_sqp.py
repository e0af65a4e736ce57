"""The shortest piecewise-constant plan that lands exactly: minimum-energy shooting by SQP.

A plan of a driftless system is N constant-input pieces; piece k moves the inputs' plane by the
displacement d_k = h_k u_k. At equal durations the energy sum |d_k|^2 is least when every piece has
the same speed, and then its square root is the length over sqrt(N) (Cauchy-Schwarz), so

    min 1/2 |d|^2   s.t.   F(p, d) = 0          (F: the end state's error, p: the start)

is the shortest plan of N pieces. ``EndMap`` holds a CasADi F with its Jacobian J and the Hessian
H of lam . F (by automatic differentiation, bound to NumPy buffers: ~15 us for 16 pieces of (1));
``min_energy`` is a dense SQP with the filter line search of Waechter & Biegler (Math. Program. 106,
2006: the filter, the switching condition, the second-order correction), an inertia-free curvature
test for the Hessian (Chiang & Zavala, Comput. Optim. Appl. 64, 2016) and a Gauss-Newton step
towards F = 0 when the line search fails. The problems are small (2N <= ~60 unknowns, 5
constraints): dense linear algebra, a few tens of microseconds an iteration.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

# the filter line search's constants (Waechter & Biegler 2006, Section 2; their defaults)
GAMMA_THETA, GAMMA_F, ETA = 1e-5, 1e-5, 1e-4
S_THETA, S_F, DELTA = 1.1, 2.3, 1.0
ALPHA_MIN = 1e-10
ALPHA_STALL, STALL = 0.05, 2  # with a stationarity tolerance: 2 steps in a row shorter than 0.05 are a stall
STALL_RESIDUAL = 1e-2  # ... once |F| is this small (relative): from there Gauss-Newton lands in a few steps
FINISH_RESIDUAL = 1e-3  # with a stationarity tolerance met, |F| below this is landed by Gauss-Newton steps
ENERGY_CAP = 4.0  # trial points above this times the seed's energy are refused (twice its length: another plan)
FEASIBILITY_STEPS = 8  # Gauss-Newton steps towards F = 0 after a stall (quadratic: 1e-4 -> 1e-16 in ~3)
RANK_TOL = 1e-10  # |R_ii| of J^T's QR below this (relative): J rank deficient, a Gauss-Newton step instead
JOIN = 1e-4  # iterates this near (relative) another start's converged plan go on to it: in its quadratic basin
SHIFT0 = 1e-4  # the first shift of the reduced Hessian when it is not positive definite (then x10)


@dataclass
class Shot:
    """The outcome of ``min_energy``: the displacements, the multipliers and how it ended.

    Attributes
    ----------
    d : numpy.ndarray, shape (2N,)
        Displacements (a_1, b_1, ..., a_N, b_N).
    lam : numpy.ndarray, shape (m,)
        Multipliers of F = 0.
    converged : bool
        |F| and the stationarity |d + J^T lam| fell below their tolerances: a local shortest plan.
    iterations : int
    residual : float
        max |F| at d.
    landed : bool
        |F| fell below its tolerance (the plan lands; ``converged`` or a stalled SQP landed by
        Gauss-Newton steps).
    joined : bool
        The iterates came within JOIN of ``join`` (another start's local minimum): stopped there,
        neither ``converged`` nor ``landed``.
    """

    d: np.ndarray
    lam: np.ndarray
    converged: bool
    iterations: int
    residual: float
    landed: bool = False
    joined: bool = False

    @property
    def length(self) -> float:
        """sum_k |d_k|: the length of the plan in the inputs' plane."""
        return float(np.sum(np.hypot(self.d[0::2], self.d[1::2])))


class Bound:
    """A CasADi Function evaluated into NumPy buffers (no conversion a call)."""

    def __init__(self, fn: ca.Function, args: list[np.ndarray]) -> None:
        self.args = args
        self.out = [np.zeros(fn.size_out(i)[::-1]) for i in range(fn.n_out())]  # column-major: (cols, rows)
        self.buf, self.trigger = fn.buffer()
        for i, a in enumerate(args):
            self.buf.set_arg(i, memoryview(a))
        for i, o in enumerate(self.out):
            self.buf.set_res(i, memoryview(o))

    def __call__(self, *values) -> list[np.ndarray]:
        for a, v in zip(self.args, values, strict=True):
            a[:] = v
        self.trigger()
        return self.out


class EndMap:
    """F(p, d), its Jacobian and the Hessian of lam . F, from one CasADi expression.

    Parameters
    ----------
    p, d : casadi.SX
        Symbols of the start (any size) and of the displacements (2N).
    F : casadi.SX
        The end error, shape (m,).
    extra : casadi.SX, optional
        Further outputs of ``residual`` (e.g. the end state itself).
    hessian : callable, optional
        lam (SX) -> the Hessian of lam . F in d, written from the structure of F (default:
        ``casadi.hessian``).
    """

    def __init__(self, p: ca.SX, d: ca.SX, F: ca.SX, extra: ca.SX | None = None, hessian=None) -> None:
        lam = ca.SX.sym("lam", F.numel())
        J = ca.densify(ca.jacobian(F, d))
        H = ca.densify(ca.hessian(ca.dot(lam, F), d)[0] if hessian is None else hessian(lam))
        self.n, self.m = d.numel(), F.numel()
        kkt = ca.Function("kkt", [p, d, lam], [ca.densify(F), J, H], {"cse": True})
        jac = ca.Function("jacobian", [p, d], [ca.densify(F), J], {"cse": True})
        outs = [ca.densify(F)] + ([ca.densify(extra)] if extra is not None else [])
        res = ca.Function("residual", [p, d], outs, {"cse": True})
        self._kkt = Bound(kkt, [np.zeros(p.numel()), np.zeros(self.n), np.zeros(self.m)])
        self._jac = Bound(jac, [np.zeros(p.numel()), np.zeros(self.n)])
        self._res = Bound(res, [np.zeros(p.numel()), np.zeros(self.n)])

    def kkt(self, p, d, lam) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F (m,), J (m, n), H (n, n)) at (p, d, lam): views of the buffers, valid until the next ``kkt``."""
        F, Jt, H = self._kkt(p, d, lam)
        return F.reshape(-1), Jt.T, H  # column-major buffers: Jt is J^T; H is symmetric, so its buffer is H

    def jacobian(self, p, d) -> tuple[np.ndarray, np.ndarray]:
        """(F (m,), J (m, n)) at (p, d), fresh arrays."""
        F, Jt = self._jac(p, d)
        return F.ravel().copy(), Jt.T.copy()

    def residual(self, p, d) -> np.ndarray:
        """F (m,) at (p, d), a fresh array."""
        return self._res(p, d)[0].ravel().copy()

    def outputs(self, p, d) -> list[np.ndarray]:
        """F and the extra outputs at (p, d), as flat fresh arrays."""
        return [o.T.ravel().copy() for o in self._res(p, d)]


class _Linearised:
    """The SQP subproblem at d: min over p of d.p + 1/2 p^T W p s.t. J p = -F (W = I + H), null-space method.

    J^T = [Y Z] [R; 0] (QR); p = Y p_y + Z p_z with R^T p_y = -F, and p_z minimising the model on
    the null space of J, whose Hessian Z^T W Z is shifted by delta I, delta from SHIFT0 up by
    factors of 10, until its Cholesky factorisation succeeds (the inertia correction of Waechter &
    Biegler, on the reduced Hessian): the step is a descent direction of the model. (W itself is
    indefinite on most iterations: the multipliers are O(1).)
    """

    def __init__(self, d, F, J, H) -> None:
        m = J.shape[0]
        Q, R = np.linalg.qr(np.ascontiguousarray(J.T), mode="complete")
        self.Y, self.Z = Q[:, :m], Q[:, m:]
        diag = np.abs(np.diagonal(R))
        self.rank_ok = bool(diag.min() > RANK_TOL * max(1.0, diag.max()))
        self.Rinv = np.linalg.inv(R[:m]) if self.rank_ok else None
        self.J, self.H = J, H

    def land(self, F) -> np.ndarray:
        """The least change of d that lands the linearisation: -J^T (J J^T)^-1 F = -Y R^-T F."""
        if self.Rinv is None:
            return -self.J.T @ np.linalg.lstsq(self.J @ self.J.T, F, rcond=None)[0]
        return -self.Y @ (self.Rinv.T @ F)

    def step(self, d, F, shift0: float = 0.0) -> tuple[np.ndarray, np.ndarray, float]:
        """(p, lam, shift): the SQP step, the multipliers of the linearised constraints and the shift
        used (the search starts at a third of ``shift0``, the last one, as Waechter & Biegler's)."""
        Y, Z, H = self.Y, self.Z, self.H
        y = self.land(F)
        HZ = H @ Z
        Hz = Z.T @ HZ
        diag = Hz.reshape(-1)[::Hz.shape[0] + 1]  # a view of the diagonal
        diag += 1.0  # Z^T (I + H) Z, Z orthonormal
        g = Z.T @ d + (Z + HZ).T @ y
        shift = 0.0
        while True:
            try:
                np.linalg.cholesky(Hz)
                break
            except np.linalg.LinAlgError:
                new = max(SHIFT0, shift0 / 3.0) if shift == 0.0 else 10.0 * shift
                diag += new - shift
                shift = new
        p = y - Z @ np.linalg.solve(Hz, g)
        lam = -self.Rinv @ (Y.T @ (d + p + H @ p))
        return p, lam, shift


def _step(d, F, J, H, shift0: float) -> tuple[np.ndarray, np.ndarray, _Linearised, float]:
    """The SQP step, the new multipliers, the linearisation and the Hessian's shift (J rank
    deficient: a Gauss-Newton step towards F = 0)."""
    lin = _Linearised(d, F, J, H)
    if not lin.rank_ok:
        return lin.land(F), np.zeros(J.shape[0]), lin, shift0
    p, lam, shift = lin.step(d, F, shift0)
    return p, lam, lin, shift


def _acceptable(f, th, filt) -> bool:
    return all(f < fj or th < tj for fj, tj in filt)


def min_energy(problem: EndMap, p, d0, *, lam0=None, tol: float = 1e-12, max_iter: int = 80,
               stationarity: float | None = None, join=None) -> Shot:
    """min 1/2 |d|^2 s.t. F(p, d) = 0 from d0 (a local minimum; SQP with a filter line search).

    Parameters
    ----------
    problem : EndMap
    p : array_like
        The start (the parameter of F).
    d0 : array_like, shape (2N,)
        Initial displacements (need not land).
    lam0 : array_like, shape (m,), optional
        Initial multipliers (a warm start); default: least squares at d0.
    tol : float
        On the end error |F|_inf (and on the stationarity |d + J^T lam|_inf unless
        ``stationarity`` is given), relative to max(1, |d|_inf).
    max_iter : int
    stationarity : float, optional
        A looser tolerance on the stationarity, for a plan that must land exactly but need only
        be nearly shortest. Then also, when the line search stalls (STALL steps in a row shorter
        than ALPHA_STALL: a nearly flat valley of the energy, where the length changes little),
        Gauss-Newton steps towards F = 0 alone (least change of d) land the plan where it is:
        ``landed`` without ``converged``.
    join : array_like, shape (2N,), optional
        A local minimum already found (another start's): the SQP stops, ``joined``, once an iterate
        is within JOIN of it (relative to max(1, |join|_inf)), instead of converging to it again.

    Returns
    -------
    Shot
    """
    p = np.asarray(p, dtype=float)
    d = np.array(d0, dtype=float)
    F, J = problem.jacobian(p, d)
    lam = np.linalg.lstsq(J.T, -d, rcond=None)[0] if lam0 is None else np.array(lam0, dtype=float)
    f0 = 0.5 * float(d @ d)
    filt: list[tuple[float, float]] = [(ENERGY_CAP * f0, 0.0)] if f0 > 0 else []  # the cap: blocks f >= it at any |F|
    theta_max = 1e4 * max(1.0, float(np.abs(F).sum()))
    tol_s = tol if stationarity is None else stationarity
    it = stalls = 0
    shift = 0.0
    if join is not None:
        join = np.asarray(join, dtype=float)
        join_tol = JOIN * max(1.0, float(np.abs(join).max()))
    while True:
        F, J, H = problem.kkt(p, d, lam)
        scale = max(1.0, float(np.abs(d).max()))
        feasible = float(np.abs(F).max()) <= tol * scale
        stationary = float(np.abs(d + J.T @ lam).max()) <= tol_s * scale
        if (feasible and stationary) or it >= max_iter:
            return Shot(d, lam, feasible and stationary, it, float(np.abs(F).max()), feasible)
        if stationarity is not None and stationary and float(np.abs(F).max()) <= FINISH_RESIDUAL * scale:
            # stationary enough, nearly landed: Gauss-Newton steps (J only) land it, changing d by ~|F|
            d, k, F = _land(problem, p, d, tol * scale, filt[:1])
            landed = bool(np.abs(F).max() <= tol * scale)
            return Shot(d, lam, landed, it + k, float(np.abs(F).max()), landed)
        step, lam_new, lin, shift = _step(d, F, J, H, shift)
        d, alpha = _line_search(problem, p, d, F, J, lin, step, filt, theta_max)
        if alpha == 0.0:  # nowhere to go under the energy cap
            return Shot(d, lam, False, it + 1, float(np.abs(F).max()), feasible)
        lam = lam + alpha * (lam_new - lam)
        it += 1
        if join is not None and float(np.abs(d - join).max()) <= join_tol:
            return Shot(d, lam, False, it, float(np.abs(F).max()), False, joined=True)
        stalls = stalls + 1 if alpha < ALPHA_STALL and float(np.abs(F).max()) <= STALL_RESIDUAL * scale else 0
        if stationarity is not None and stalls >= STALL:
            d, k, F = _land(problem, p, d, tol * scale, filt[:1])
            return Shot(d, lam, False, it + k, float(np.abs(F).max()), bool(np.abs(F).max() <= tol * scale))


def _land(problem, p, d, tol: float, cap: list) -> tuple[np.ndarray, int, np.ndarray]:
    """Gauss-Newton steps towards F = 0 (least change of d) while |F| falls and the energy stays under
    the cap (the filter entry ``cap``); (d, steps taken, F)."""
    F, J = problem.jacobian(p, d)
    for k in range(FEASIBILITY_STEPS):
        if float(np.abs(F).max()) <= tol:
            return d, k, F
        trial = d - J.T @ np.linalg.lstsq(J @ J.T, F, rcond=None)[0]
        Ft, Jt = problem.jacobian(p, trial)
        if not (float(np.abs(Ft).sum()) < float(np.abs(F).sum()) and _acceptable(0.5 * float(trial @ trial), 1.0, cap)):
            return d, k, F
        d, F, J = trial, Ft, Jt
    return d, FEASIBILITY_STEPS, F


def _line_search(problem, p, d, F, J, lin, step, filt, theta_max) -> tuple[np.ndarray, float]:
    """The filter line search (with one second-order correction); the new d and the step length."""
    f0, th0 = 0.5 * float(d @ d), float(np.abs(F).sum())
    slope = float(d @ step)
    alpha = 1.0
    while alpha >= ALPHA_MIN:
        trial = d + alpha * step
        Ft = problem.residual(p, trial)
        ft, tht = 0.5 * float(trial @ trial), float(np.abs(Ft).sum())
        f_type = slope < 0 and alpha * (-slope) ** S_F > DELTA * th0**S_THETA
        ok = tht <= theta_max and _acceptable(ft, tht, filt)
        if ok and f_type:
            ok = ft <= f0 + ETA * alpha * slope
        elif ok:
            ok = tht <= (1 - GAMMA_THETA) * th0 or ft <= f0 - GAMMA_F * th0
        if not ok and alpha == 1.0 and tht >= th0 :  # second-order correction
            trial_c = trial + lin.land(Ft)
            Fc = problem.residual(p, trial_c)
            fc, thc = 0.5 * float(trial_c @ trial_c), float(np.abs(Fc).sum())
            if thc <= theta_max and _acceptable(fc, thc, filt) and (
                    thc <= (1 - GAMMA_THETA) * th0 or fc <= f0 - GAMMA_F * th0):
                filt.append((f0 - GAMMA_F * th0, (1 - GAMMA_THETA) * th0))
                return trial_c, 1.0
        if ok:
            if not (f_type and ft <= f0 + ETA * alpha * slope):
                filt.append((f0 - GAMMA_F * th0, (1 - GAMMA_THETA) * th0))
            return trial, alpha
        alpha *= 0.5
    # no acceptable step: a Gauss-Newton step towards F = 0 (least change of d), remembered in the filter,
    # unless it leaves the energy cap (then the step length 0: the SQP gives up, not landed)
    filt.append((f0 - GAMMA_F * th0, (1 - GAMMA_THETA) * th0))
    trial = d + lin.land(F)
    return (trial, 1.0) if _acceptable(0.5 * float(trial @ trial), 1.0, filt[:1]) else (d, 0.0)


__all__ = ["Bound", "EndMap", "Shot", "min_energy"]
