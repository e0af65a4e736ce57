"""The nilpotent approximation of a (2, 3, 5) system at a target and its polynomial map onto (1), numerically.

The stages of derive/nilpotent.py (Bellaïche's privileged coordinates, the nilpotent approximation,
the weighted-homogeneous map onto (1)), evaluated from the 2-jets of the system's two fields at the
target instead of derived symbolically, so that a new target costs a millisecond:

1. jets: X_i, D X_i, D^2 X_i at s = 0 of the chart at the target, by CasADi AD of
   ``system.casadi_fields()`` (one Function per system, built once);
2. the Hall frame A = [X1, X2, [X1,X2], [X1,[X1,X2]], [X2,[X1,X2]]] at the target ([f,g] = Dg f - Df g),
   weights (1, 1, 2, 3, 3); linearly adapted coordinates y = A^-1 s;
3. privileged coordinates z: z_j = y_j for j <= 3, z_j = y_j + c_j(y1, y2) (a quadratic form) for
   j = 4, 5, with c_j solving Y_a Y_b z_j = 0 at the target (a, b in {1, 2}): nonholonomic order 3;
4. the nilpotent approximation: component j of the fields in z, its part of weighted degree w_j - 1
   (a 2-jet of the fields fixes it: every y of total degree 3 has weighted order >= 3 in z);
5. xi = psi(z), weighted homogeneous, with psi_* Zhat_i = h_i of (1) (no input change: the nilpotent
   (2, 3, 5) algebra is free), solved weight level by weight level, each level a linear system.

The map s -> xi = psi(z(A^-1 s)) is a polynomial of degree 3; its inverse is solved level by level.
In xi the system is (1) plus terms of weighted order >= w_j in component j: the error that the
Lafferriere-Sussmann iteration (crosschain.systems._iteration) contracts.
"""

from __future__ import annotations

import functools
import math
import threading
from dataclasses import dataclass

import numpy as np

from crosschain._generated.numpy_kernels import crosschain_vector_fields
from crosschain.systems import _wpoly as wp
from crosschain.systems._system import model_of

LEVELS = ((0, 1), (2,), (3, 4))  # the coordinates of weight 1, 2, 3
JET_ROUNDING = 1e-9  # jet coefficients below this fraction of the largest are rounding of exact zeros
FALLBACK_RADIUS = 1.5  # homogeneous size of the local domain where the 2-jet has no term beyond the approximation
H_DEGREE = 2  # the weighted degree of the fields h_i of (1): h_i,j has degree w_j - 1 <= 2
_JETS_LOCK = threading.Lock()
SOLVE_RTOL = 1e-9  # residual of a level's linear system, relative to its rounding scale, above which no map exists



def _build_jets(system):
    import casadi as ca  # imported on first use: ``import crosschain`` stays free of CasADi

    fields = system.casadi_fields()
    s = ca.MX.sym("s", 5)
    q_ref = ca.MX.sym("q_ref", fields.size1_in(1), fields.size2_in(1))
    F = fields(s, q_ref)
    F = ca.reshape(F, 2, 5).T if F.shape == (10, 1) else F  # (5, 2), or its rows flattened
    outs = [F]
    for i in range(2):
        J = ca.jacobian(F[:, i], s)
        outs += [J, ca.jacobian(ca.vec(J), s)]
    return ca.Function("jets", [s, q_ref], outs)


def jets_function(system):
    """(s, q_ref) -> (F (5, 2), D X1 (5, 5), D^2 X1 (25, 5), D X2, D^2 X2), built once per fields
    (``System._fields_key``: equal systems share it), else once per system object."""
    return model_of(system, ("jets",), lambda: _build_jets(system))


def _bound_jets(system):
    """``jets_function`` evaluated into NumPy buffers (no DM conversions), built once like it."""
    import casadi as ca

    from crosschain.systems._sqp import Bound

    fn = jets_function(system)
    args = [ca.MX.sym(f"x{i}", *fn.size_in(i)) for i in range(2)]
    dense = ca.Function("jets_dense", args, [ca.densify(o) for o in fn(*args)])  # buffers hold dense outputs
    return Bound(dense, [np.zeros(fn.numel_in(i)) for i in range(2)])


def field_jets(system, q_ref) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F (5, 2), D (2, 5, 5), H (2, 5, 5, 5)) at the target: X_i, dX_i,a/ds_b, d2X_i,a/ds_b ds_c."""
    q_ref = np.asarray(q_ref, dtype=float).ravel(order="F")
    with _JETS_LOCK:  # one set of buffers per fields
        out = [o.T.copy() for o in model_of(system, ("jets bound",), lambda: _bound_jets(system))(np.zeros(5), q_ref)]
    F = out[0]
    D = np.stack([out[1], out[3]])
    # vec(J) is column-major: row a + 5 b of the Hessian block is d/ds of J[a, b]
    H = np.stack([out[2].reshape(5, 5, 5, order="F"), out[4].reshape(5, 5, 5, order="F")])
    return F, D, H


def hall_frame_from_jets(F, D, H) -> np.ndarray:
    """[X1, X2, [X1,X2], [X1,[X1,X2]], [X2,[X1,X2]]] at the point, from the 2-jets."""
    X1, X2 = F[:, 0], F[:, 1]
    D1, D2 = D
    X12 = D2 @ X1 - D1 @ X2

    def d_x12(v):  # D[X1,X2] v
        return (np.einsum("abc,c->ab", H[1], v) @ X1 + D2 @ (D1 @ v)
                - np.einsum("abc,c->ab", H[0], v) @ X2 - D1 @ (D2 @ v))

    return np.column_stack([X1, X2, X12, d_x12(X1) - D1 @ X12, d_x12(X2) - D2 @ X12])


def frame_regularity(A: np.ndarray) -> float:
    """|det A| / prod |A_k|: 1 for orthogonal columns, 0 where the frame is singular."""
    norms = np.linalg.norm(A, axis=0)
    if not np.all(np.isfinite(A)) or np.any(norms == 0):
        return 0.0
    return float(abs(np.linalg.det(A / norms)))


def _normal_form_polynomials() -> list[list[np.ndarray]]:
    """h_i,j of (1) in the ring, fitted exactly to the generated fields (weighted degree <= 2)."""
    coef = wp.fit(lambda x: crosschain_vector_fields(x).reshape(len(x), 10), degree_max=H_DEGREE)  # rows (j, i)
    return [[coef[2 * j + i] for j in range(5)] for i in range(2)]


_H = _normal_form_polynomials()


def _lower_monomials() -> list[tuple[int, int]]:
    """(j, v) for each monomial k > 0: monomial k = monomial j times z_v (j earlier: of lower degree)."""
    index = {tuple(e): k for k, e in enumerate(wp.EXPONENTS)}
    out = []
    for e in wp.EXPONENTS[1:]:
        v = int(np.flatnonzero(e)[0])
        out.append((index[tuple(e - np.eye(5, dtype=int)[v])], v))
    return out


_LOWER = _lower_monomials()
_LINEAR = [int(np.flatnonzero((wp.EXPONENTS == np.eye(5, dtype=int)[v]).all(axis=1))[0]) for v in range(5)]  # z_v's


def _substituted_monomials(subs, degree_max: int = 2) -> np.ndarray:
    """(15, 15): row k the monomial k of (subs[0], ..., subs[4]) in the ring, each one product of a lower
    one, up to weighted degree ``degree_max`` (the rows above it zero: the h_i,j of (1) have degree <= 2):
    p(subs) = p @ this for every such p (the substitutions without constant terms)."""
    out = np.zeros((wp.N_MONOMIALS, wp.N_MONOMIALS))
    out[0] = wp.constant(1.0)
    for k, (j, v) in enumerate(_LOWER, start=1):
        if wp.DEGREES[k] > degree_max:
            break  # the monomials are ordered by degree
        out[k] = wp.mul(out[j], subs[v])
    return out


_CONSTANT_ONLY = _substituted_monomials(np.zeros((5, wp.N_MONOMIALS)))  # the monomials of psi = 0: the constant 1


def approximation_radius(DY: np.ndarray, HY: np.ndarray) -> float:
    """min over the jet's terms of weighted degree d >= w_j in component j of |c|^(-1 / (d - w_j + 1)).

    In the adapted coordinates y the approximation keeps, in component j, the part of degree w_j - 1;
    a term c y^m of degree d >= w_j is of the error, and equals a term of the approximation's degree
    at the size |c|^(-1 / (d - w_j + 1)). The smallest such size is the scale of the local domain.
    """
    w = np.array(wp.WEIGHTS, dtype=float)
    radius = math.inf
    terms = ((np.abs(DY), w[None, None, :]), (np.abs(HY) / 2, w[None, None, :, None] + w[None, None, None, :]))
    for coef, degree in terms:
        excess = degree - w.reshape((1, 5) + (1,) * (coef.ndim - 2)) + 1
        keep = (excess > 0) & (coef > JET_ROUNDING * coef.max())  # a rounded zero is no term
        if keep.any():
            radius = min(radius, float(np.min(coef[keep] ** (-1.0 / np.broadcast_to(excess, coef.shape)[keep]))))
    return radius


def _approximation(D, H, A, A_inv):
    """(corrections c (2, 3), Zhat[i][j] in the ring, approximation radius) from the jets in the chart."""
    DY = A_inv @ D @ A
    # A_inv H(A., A.): one factor at a time (a single four-operand einsum runs its 5^7 products, ~0.4 ms)
    HY = np.einsum("iaed,df->iaef", np.einsum("iacd,ce->iaed", np.einsum("ab,ibcd->iacd", A_inv, H), A), A)
    # privileged corrections of z4, z5 (coefficients of y1^2, y1 y2, y2^2): Y_a Y_b z_j = 0 at 0
    c = np.array([[-DY[0, j, 0] / 2, -DY[1, j, 0], -DY[1, j, 1] / 2] for j in (3, 4)])
    z = np.stack([wp.variable(v) for v in range(5)])
    quad = wp.mul(z[[0, 0, 1]], z[[0, 1, 1]])  # z1^2, z1 z2, z2^2
    y = z.copy()
    y[3:] -= c @ quad
    yy = wp.mul(y[:, None, :], y[None, :, :])  # (5, 5, 15)
    Y = (np.eye(5)[:2, :, None] * wp.constant(1.0) + np.einsum("ikb,bm->ikm", DY, y)
         + 0.5 * np.einsum("ikbc,bcm->ikm", HY, yy))  # (2, 5, 15): Y_i,k(y(z))
    # d z_j / d y_k in the ring (z_j = y_j + c_j(y1, y2); y1 = z1, y2 = z2)
    dz = np.eye(5)[:, :, None] * wp.constant(1.0)
    dz[3:, 0] += 2 * c[:, [0]] * z[0] + c[:, [1]] * z[1]
    dz[3:, 1] += c[:, [1]] * z[0] + 2 * c[:, [2]] * z[1]
    Z = wp.mul(dz[None, :, :, :], Y[:, None, :, :]).sum(axis=2)  # (2, 5, 15): sum_k dz_j/dy_k Y_i,k
    Zhat = [[wp.part(Z[i, j], wp.WEIGHTS[j] - 1) for j in range(5)] for i in range(2)]
    return c, Zhat, approximation_radius(DY, HY)


def _map_onto_normal_form(Zhat) -> np.ndarray:
    """psi (5, 15): the weighted-homogeneous map with psi_* Zhat_i = h_i, level by level."""
    # L[i] @ p... : row m of L[i] is the Lie derivative Zhat_i z^m in the ring
    L = np.stack([sum(wp.mul(wp.DIFF[k], Zhat[i][k][None, :]) for k in range(5)) for i in range(2)])
    psi = np.zeros((5, wp.N_MONOMIALS))
    for level in LEVELS:
        w = wp.WEIGHTS[level[0]]
        monos = np.flatnonzero(wp.DEGREES == w)
        rows = np.flatnonzero(wp.DEGREES == w - 1)
        block = L[:, monos][:, :, rows]  # (2, unknowns of one component, equations of one component)
        n_u, n_e = len(monos), len(rows)
        M = np.zeros((2 * len(level) * n_e, len(level) * n_u))
        b = np.zeros(2 * len(level) * n_e)
        # the heavier components still 0: h_i,j does not involve them (the first level: psi = 0, only the constant)
        mono = _substituted_monomials(psi, H_DEGREE) if psi.any() else _CONSTANT_ONLY
        for i in range(2):
            for a, j in enumerate(level):
                r0 = (i * len(level) + a) * n_e
                M[r0:r0 + n_e, a * n_u:(a + 1) * n_u] = block[i].T
                b[r0:r0 + n_e] = (_H[i][j] @ mono)[rows]
        sol, _, rank, _ = np.linalg.lstsq(M, b, rcond=None)  # rank: matrix_rank's threshold, eps max(M.shape) s_max
        scale = np.linalg.norm(M) * np.linalg.norm(sol) + np.linalg.norm(b)  # rounding of M sol: eps |M| |sol|
        if rank < M.shape[1] or np.linalg.norm(M @ sol - b) > SOLVE_RTOL * scale:
            raise ValueError(f"no weighted-homogeneous map onto (1) at weight {w}: the point is not a regular "
                             "(2, 3, 5) point of the fields")
        for a, j in enumerate(level):
            psi[j, monos] = sol[a * n_u:(a + 1) * n_u]
    return psi


@dataclass(frozen=True)
class LocalMap:
    """The chart of a system at a target mapped onto (1): xi = psi(z(A^-1 s)).

    Attributes
    ----------
    A : numpy.ndarray, shape (5, 5)
        The Hall frame at the target in the chart (columns X1, X2, [X1,X2], [X1,[X1,X2]], [X2,[X1,X2]]).
    A_inv : numpy.ndarray, shape (5, 5)
    corrections : numpy.ndarray, shape (2, 3)
        z_j = y_j + c1 y1^2 + c2 y1 y2 + c3 y2^2 for j = 4, 5.
    psi : numpy.ndarray, shape (5, 15)
        xi_j = sum_m psi[j, m] z^m over the monomials of crosschain.systems._wpoly.
    regularity : float
        |det A| / prod |A_k| (0 on the singular set).
    gain : numpy.ndarray, shape (5,)
        max_i |d s_i / d xi_j| at the target: the chart displacement of a unit of xi_j (to first order).
    radius : float
        The homogeneous size at which the 2-jet's terms beyond the approximation equal its own
        (:func:`approximation_radius`): the scale of the local iteration's domain (inf when the
        2-jet holds no such term, e.g. polynomial fields of low degree).
    """

    A: np.ndarray
    A_inv: np.ndarray
    corrections: np.ndarray
    psi: np.ndarray
    regularity: float
    gain: np.ndarray
    radius: float = math.inf

    @property
    def local_radius(self) -> float:
        """``radius``, or FALLBACK_RADIUS where the 2-jet shows none (the size the law's own scale suits)."""
        return self.radius if math.isfinite(self.radius) else FALLBACK_RADIUS

    def privileged(self, s) -> np.ndarray:
        """z of chart points s, shape (..., 5)."""
        y = np.asarray(s, dtype=float) @ self.A_inv.T
        z = y.copy()
        quad = np.stack([y[..., 0] ** 2, y[..., 0] * y[..., 1], y[..., 1] ** 2], axis=-1)
        z[..., 3:] += quad @ self.corrections.T
        return z

    def to_xi(self, s) -> np.ndarray:
        """The coordinates of (1) of chart points s, shape (..., 5)."""
        return wp.monomials(self.privileged(s)) @ self.psi.T

    def from_xi(self, xi) -> np.ndarray:
        """Chart points of states xi of (1) (the exact polynomial inverse), shape (..., 5)."""
        xi = np.asarray(xi, dtype=float)
        z = np.zeros_like(xi)
        for level, rows, inverse in self._levels:
            rest = _monomial_products(z) @ rows.T  # the level's own variables are still 0
            z[..., level] = (xi[..., level] - rest) @ inverse.T
        y = z.copy()
        quad = np.stack([z[..., 0] ** 2, z[..., 0] * z[..., 1], z[..., 1] ** 2], axis=-1)
        y[..., 3:] -= quad @ self.corrections.T
        return y @ self.A.T

    @functools.cached_property
    def _levels(self) -> list[tuple[list[int], np.ndarray, np.ndarray]]:
        """(coordinates, their rows of psi, the inverse of their linear block) of each weight level."""
        return [(list(level), self.psi[list(level)],
                 np.linalg.inv(self.psi[np.ix_(level, [_LINEAR[v] for v in level])])) for level in LEVELS]


def _monomial_products(z: np.ndarray) -> np.ndarray:
    """``wp.monomials`` of points z (..., 5) by one product a monomial (a lower one times a variable): the
    same values to rounding at a tenth of the cost of the powers (the inverse map's levels; to_xi keeps
    ``wp.monomials``)."""
    out = np.empty((*z.shape[:-1], wp.N_MONOMIALS))
    out[..., 0] = 1.0
    for k, (j, v) in enumerate(_LOWER, start=1):
        out[..., k] = out[..., j] * z[..., v]
    return out


def map_from_jets(F, D, H) -> LocalMap:
    """The LocalMap of fields with the 2-jets (F, D, H) at the target (see :func:`field_jets`)."""
    A = hall_frame_from_jets(F, D, H)
    reg = frame_regularity(A)
    cond = np.linalg.cond(A)
    if reg == 0.0 or not np.isfinite(cond) or cond > 1e14:
        raise ValueError("the Hall frame is singular at the target: not a (2, 3, 5) point")
    A_inv = np.linalg.inv(A)
    c, Zhat, radius = _approximation(D, H, A, A_inv)
    psi = _map_onto_normal_form(Zhat)
    lin = np.zeros((5, 5))  # d xi / d z at 0: block diagonal over the weight levels
    for level in LEVELS:
        lin[np.ix_(level, level)] = psi[np.ix_(level, [_LINEAR[v] for v in level])]
    gain = np.abs(A @ np.linalg.inv(lin)).max(axis=0)
    return LocalMap(A=A, A_inv=A_inv, corrections=c, psi=psi, regularity=reg, gain=gain, radius=radius)


def local_map(system, q_target) -> LocalMap:
    """The LocalMap of ``system`` at ``q_target`` (chart ``system.to_chart(., q_target)``)."""
    return map_from_jets(*field_jets(system, q_target))


__all__ = ["LocalMap", "approximation_radius", "field_jets", "frame_regularity", "hall_frame_from_jets",
           "jets_function", "local_map", "map_from_jets"]
