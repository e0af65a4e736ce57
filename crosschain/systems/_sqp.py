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
RANK_TOL = 1e-10  # a Cholesky diagonal of J J^T below this (relative): J rank deficient, a Gauss-Newton step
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
        The KKT residual max(|d + J^T lam|, |F|) fell below the tolerance.
    iterations : int
    residual : float
        max |F| at d.
    """

    d: np.ndarray
    lam: np.ndarray
    converged: bool
    iterations: int
    residual: float

    @property
    def length(self) -> float:
        """sum_k |d_k|: the length of the plan in the inputs' plane."""
        return float(np.sum(np.hypot(self.d[0::2], self.d[1::2])))


class _Bound:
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
    """

    def __init__(self, p: ca.SX, d: ca.SX, F: ca.SX, extra: ca.SX | None = None) -> None:
        lam = ca.SX.sym("lam", F.numel())
        J = ca.densify(ca.jacobian(F, d))
        H = ca.densify(ca.hessian(ca.dot(lam, F), d)[0])
        self.n, self.m = d.numel(), F.numel()
        kkt = ca.Function("kkt", [p, d, lam], [ca.densify(F), J, H], {"cse": True})
        jac = ca.Function("jacobian", [p, d], [ca.densify(F), J], {"cse": True})
        outs = [ca.densify(F)] + ([ca.densify(extra)] if extra is not None else [])
        res = ca.Function("residual", [p, d], outs, {"cse": True})
        self._kkt = _Bound(kkt, [np.zeros(p.numel()), np.zeros(self.n), np.zeros(self.m)])
        self._jac = _Bound(jac, [np.zeros(p.numel()), np.zeros(self.n)])
        self._res = _Bound(res, [np.zeros(p.numel()), np.zeros(self.n)])

    def kkt(self, p, d, lam) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F (m,), J (m, n), H (n, n)) at (p, d, lam), fresh arrays."""
        F, Jt, H = self._kkt(p, d, lam)
        return F.ravel().copy(), Jt.T.copy(), H.copy()  # H is symmetric: its column-major copy is H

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
    """The SQP subproblem at d: min over p of d.p + 1/2 p^T W p s.t. J p = -F, W = I + H.

    When W is positive definite (most iterations: W = I + sum lam_i H_i with small multipliers),
    by its Cholesky factorisation (the range-space method: (J W^-1 J^T) lam = F - J W^-1 d,
    p = -W^-1 (d + J^T lam)). Otherwise by the null-space method (J^T = [Y Z] [R; 0], QR):
    p = Y p_y + Z p_z with R^T p_y = -F, and the reduced Hessian Z^T W Z shifted by delta I, delta
    from SHIFT0 up by factors of 10, until its Cholesky factorisation succeeds (the inertia
    correction of Waechter & Biegler): the step is a descent direction of the model either way.
    """

    def __init__(self, d, F, J, H) -> None:
        self.J, self.H = J, H
        self.JJt = J @ J.T
        try:  # J J^T = L L^T; J has full rank when no diagonal of L is negligible
            diag = np.abs(np.diagonal(np.linalg.cholesky(self.JJt)))
            self.rank_ok = bool(diag.min() > RANK_TOL * diag.max())
        except np.linalg.LinAlgError:
            self.rank_ok = False

    def land(self, F) -> np.ndarray:
        """The least change of d that lands the linearisation: -J^T (J J^T)^-1 F."""
        if not self.rank_ok:
            return -self.J.T @ np.linalg.lstsq(self.JJt, F, rcond=None)[0]
        return -self.J.T @ np.linalg.solve(self.JJt, F)

    def step(self, d, F) -> tuple[np.ndarray, np.ndarray]:
        """(p, lam): the SQP step and the multipliers of the linearised constraints."""
        J, H = self.J, self.H
        W = H.copy()
        W.reshape(-1)[::W.shape[0] + 1] += 1.0
        try:
            np.linalg.cholesky(W)
        except np.linalg.LinAlgError:
            return self._null_space_step(d, F)
        X = np.linalg.solve(W, np.column_stack([J.T, d]))  # W^-1 [J^T, d]
        lam = np.linalg.solve(J @ X[:, :-1], F - J @ X[:, -1])
        return -X[:, -1] - X[:, :-1] @ lam, lam

    def _null_space_step(self, d, F) -> tuple[np.ndarray, np.ndarray]:
        J, H = self.J, self.H
        m = J.shape[0]
        Q, R = np.linalg.qr(J.T, mode="complete")
        Y, Z, Rinv = Q[:, :m], Q[:, m:], np.linalg.inv(R[:m])
        y = -Y @ (Rinv.T @ F)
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
                new = SHIFT0 if shift == 0.0 else 10.0 * shift
                diag += new - shift
                shift = new
        p = y - Z @ np.linalg.solve(Hz, g)
        lam = -Rinv @ (Y.T @ (d + p + H @ p))
        return p, lam


def _step(d, F, J, H) -> tuple[np.ndarray, np.ndarray, _Linearised]:
    """The SQP step and the new multipliers (J rank deficient: a Gauss-Newton step towards F = 0)."""
    lin = _Linearised(d, F, J, H)
    if not lin.rank_ok:
        return lin.land(F), np.zeros(J.shape[0]), lin
    p, lam = lin.step(d, F)
    return p, lam, lin


def _acceptable(f, th, filt) -> bool:
    return all(f < fj or th < tj for fj, tj in filt)


def min_energy(problem: EndMap, p, d0, *, lam0=None, tol: float = 1e-12, max_iter: int = 80) -> Shot:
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
        On the KKT residual max(|d + J^T lam|_inf, |F|_inf), relative to max(1, |d|_inf).
    max_iter : int

    Returns
    -------
    Shot
    """
    p = np.asarray(p, dtype=float)
    d = np.array(d0, dtype=float)
    F, J = problem.jacobian(p, d)
    lam = np.linalg.lstsq(J.T, -d, rcond=None)[0] if lam0 is None else np.array(lam0, dtype=float)
    filt: list[tuple[float, float]] = []
    theta_max = 1e4 * max(1.0, float(np.abs(F).sum()))
    it = 0
    while True:
        F, J, H = problem.kkt(p, d, lam)
        scale = max(1.0, float(np.abs(d).max()))
        err = max(float(np.abs(d + J.T @ lam).max()), float(np.abs(F).max()))
        if err <= tol * scale or it == max_iter:
            return Shot(d, lam, err <= tol * scale, it, float(np.abs(F).max()))
        step, lam_new, lin = _step(d, F, J, H)
        d, alpha = _line_search(problem, p, d, F, J, lin, step, filt, theta_max)
        lam = lam + alpha * (lam_new - lam)
        it += 1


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
    # no acceptable step: a Gauss-Newton step towards F = 0 (least change of d), remembered in the filter
    filt.append((f0 - GAMMA_F * th0, (1 - GAMMA_THETA) * th0))
    return d + lin.land(F), 1.0


__all__ = ["EndMap", "Shot", "min_energy"]
