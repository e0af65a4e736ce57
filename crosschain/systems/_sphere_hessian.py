"""The Hessian of lam . F for the sphere's end map, from the product structure of its rolls (SX).

The end attitude of N rolls is q_N = r_N * ... * r_1 * q_0 (Hamilton products, r_k the unit
quaternion of roll k, a function of its displacement (a_k, b_k) alone), and the end position is
linear in the displacements, so only <Lam, q_N> (Lam = (0, lam_qx, lam_qy, lam_qz)) has second
derivatives. With P_k = r_k ... r_1 q_0, S_k = conj(r_{k+1}) ... conj(r_N) Lam and the prefix
products Pi_k = r_k ... r_1 (unit), the block of pieces i < j is

    d2 <Lam, q_N> / d theta_i d theta_j = <conj(Pi_{j-1}) (dr_j^* S_j), conj(Pi_i) (dr_i P_{i-1})>

(<a, p b> = <conj(p) a, b> for the left product by p, and r_j-1 ... r_i+1 = Pi_{j-1} conj(Pi_i)): one
4-vector per piece and input on each side, and a dot product per pair, instead of automatic
differentiation through the whole chain (16 pieces: ~17,000 instructions of CasADi's VM against
~24,000 with ``casadi.hessian``, the same values to rounding).
"""

from __future__ import annotations

import casadi as ca

SMALL_TURN = 1e-12  # |d|^2 below this: the rotation's half-angle terms by their Taylor series (no 0/0)


def half_turn(phi, s=None):
    """exp(phi / 2) as a unit quaternion (cos(|phi|/2), sin(|phi|/2) phi / |phi|) of an SX 3-vector phi
    (s: |phi|^2 when the caller has it), its half-angle terms by their Taylor series near 0 (no 0/0)."""
    s = ca.sumsqr(phi) if s is None else s
    big = s > SMALL_TURN
    r = ca.sqrt(ca.if_else(big, s, 1.0))
    c = ca.if_else(big, ca.cos(r / 2), 1 - s / 8)
    k = ca.if_else(big, ca.sin(r / 2) / r, 0.5 - s / 48)  # sin(|phi|/2) / |phi|
    return ca.vertcat(c, k * phi)


def turn(a, b):
    """The unit quaternion of the roll by (a, b) (radius 1): the half turn about (-b, a, 0), SX."""
    return half_turn(ca.vertcat(-b, a, 0), a * a + b * b)


def _mul(r, q):
    """The Hamilton product r * q of SX 4-vectors."""
    return ca.vertcat(r[0] * q[0] - r[1] * q[1] - r[2] * q[2] - r[3] * q[3],
                      r[0] * q[1] + r[1] * q[0] + r[2] * q[3] - r[3] * q[2],
                      r[0] * q[2] - r[1] * q[3] + r[2] * q[0] + r[3] * q[1],
                      r[0] * q[3] + r[1] * q[2] - r[2] * q[1] + r[3] * q[0])


def _conj(r):
    return ca.vertcat(r[0], -r[1], -r[2], -r[3])


def end_hessian(q0, d, lam):
    """d2 (lam . F) / d d2 (2N, 2N) of the end map F = (x, y, qx, qy, qz) of the rolls d from the
    error state q0 (6,) (crosschain.systems._landing.sphere_end_map), SX."""
    rolls = [turn(d[2 * k], d[2 * k + 1]) for k in range(d.numel() // 2)]
    return product_hessian(rolls, q0[2:6], ca.vertcat(0, lam[2], lam[3], lam[4]), d)


def product_hessian(r, p0, Lam, d):
    """d2 <Lam, r_N * ... * r_1 * p0> / d d2 (2N, 2N), r_k an SX 4-vector of the sides d[2k:2k+2] alone, SX."""
    pieces = d.numel() // 2
    ab = [d[2 * k:2 * k + 2] for k in range(pieces)]
    dr = [ca.jacobian(r[k], ab[k]) for k in range(pieces)]  # (4, 2): the roll's own derivatives
    P, Pi = [p0], [ca.vertcat(1, 0, 0, 0)]  # before piece k: P[k], Pi[k]
    for k in range(pieces):
        P.append(_mul(r[k], P[k]))
        Pi.append(_mul(r[k], Pi[k]))
    S = [None] * (pieces + 1)  # after piece k: S[k + 1]
    S[pieces] = Lam
    for k in range(pieces, 0, -1):
        S[k - 1] = _mul(_conj(r[k - 1]), S[k])
    X = [[_mul(_conj(Pi[k + 1]), _mul(dr[k][:, t], P[k])) for t in range(2)] for k in range(pieces)]
    U = [[_mul(_conj(Pi[k]), _mul(_conj(dr[k][:, t]), S[k + 1])) for t in range(2)] for k in range(pieces)]
    H = ca.SX.zeros(2 * pieces, 2 * pieces)
    for k in range(pieces):
        for t in range(2):
            second = ca.jacobian(dr[k][:, t], ab[k])  # (4, 2)
            for t2 in range(2):
                H[2 * k + t, 2 * k + t2] = ca.dot(S[k + 1], _mul(second[:, t2], P[k]))
    for i in range(pieces):
        for j in range(i + 1, pieces):
            for t in range(2):
                for t2 in range(2):
                    H[2 * i + t, 2 * j + t2] = H[2 * j + t2, 2 * i + t] = ca.dot(U[j][t2], X[i][t])
    return H


__all__ = ["SMALL_TURN", "end_hessian", "half_turn", "product_hessian", "turn"]
