"""Exact end maps of the momentum-wheel body and Monge's system: their plans land by the SQP on their own motion.

The body: under held wheel rates u the body rate omega = u1 w1 + u2 w2 is constant in the body
frame (w_i = -I_i J^-1 b_i, zero total angular momentum), so a piece of wheel displacement
(a, b) = h u turns the attitude by the right factor exp((a w1 + b w2) / 2) and the wheels by (a, b)
exactly (``MomentumWheelBody.flow``). The error state e = conj(q_t) * q, r - r_t obeys the same
equations (a left factor commutes with right products), so the end error (the vector part of e,
r - r_t) is a product of N quaternions and a sum: zero exactly when the body is on the target
(e = +-1 are the same attitude).

Monge's system x' = u1, y' = p u1, p' = q u1, q' = u2, z' = F(q) u1, F(q) = q^2/2 + q^3/6: its fields
are triangular, so the flow of a held input is a polynomial in the hold (derived in
derive/systems/model.py, ``triangular_flow``, and generated), and the end of a plan is that flow
composed over its pieces: a polynomial of the start and the sides.

``crosschain.systems._landing`` lands a seed plan on either with ``min_energy``: a local shortest
plan of the machine itself, not a least change of its seed as on the generic RK4 model.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from crosschain._model.rotation import quat_conj, quat_mul
from crosschain.systems._sphere_hessian import _conj, half_turn, product_hessian
from crosschain.systems._sphere_hessian import _mul as hamilton  # a * b of SX 4-vectors
from crosschain.systems._sqp import EndMap
from crosschain.systems._system import model_of


def body_axes(body) -> tuple[np.ndarray, np.ndarray]:
    """(w1, w2): the body rate (body frame) per unit rate of each wheel, read off the generated fields:
    at the identity attitude q' = (0, omega) / 2, so w_i is twice the vector part of field i there
    (-I_i J^-1 b_i, zero total angular momentum)."""
    F = np.asarray(body.fields(np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])), dtype=float)
    return 2.0 * F[1:4, 0], 2.0 * F[1:4, 1]


def body_end_function(body, pieces: int) -> ca.Function:
    """(p, d) -> the end error (e_x, e_y, e_z, r1 - r1_t, r2 - r2_t) after ``pieces`` wheel displacements d,
    from the error state p = (e, r - r_t) (6,); built once per body parameters."""

    def build() -> ca.Function:
        w1, w2 = (ca.DM(w) for w in body_axes(body))
        p = ca.SX.sym("p", 6)
        d = ca.SX.sym("d", 2 * pieces)
        e, wheels = p[:4], p[4:]
        for k in range(pieces):
            a, b = d[2 * k], d[2 * k + 1]
            e = hamilton(e, half_turn(a * w1 + b * w2))
            wheels = wheels + ca.vertcat(a, b)
        return ca.Function("body_end", [p, d], [ca.vertcat(e[1], e[2], e[3], wheels)])

    return model_of(body, (pieces, "body end"), build)


def body_end_map(body, pieces: int) -> EndMap:
    """``body_end_function`` with its Jacobian and the Hessian of lam . F from the product structure of the turns
    (crosschain.systems._sphere_hessian) for ``min_energy``; built once per body parameters."""

    def build() -> EndMap:
        p, d = ca.SX.sym("p", 6), ca.SX.sym("d", 2 * pieces)
        w1, w2 = (ca.DM(w) for w in body_axes(body))

        def hessian(lam):
            # e_N = e_0 t_1 ... t_N, so conj(e_N) = conj(t_N) ... conj(t_1) conj(e_0) (the sphere's left products)
            # and lam . vec(e_N) = <(0, -lam), conj(e_N)>; the wheels are linear in d
            turns = [_conj(half_turn(d[2 * k] * w1 + d[2 * k + 1] * w2)) for k in range(pieces)]
            return product_hessian(turns, _conj(p[:4]), ca.vertcat(0, -lam[0], -lam[1], -lam[2]), d)

        return EndMap(p, d, body_end_function(body, pieces)(p, d), hessian=hessian)

    return model_of(body, (pieces, "body end map"), build)


def body_error_state(q, q_target) -> np.ndarray:
    """(conj(q_t) * q, r - r_t): the start of the body's end map."""
    q, qt = np.asarray(q, dtype=float), np.asarray(q_target, dtype=float)
    return np.concatenate([quat_mul(quat_conj(qt[:4]), q[:4]), q[4:] - qt[4:]])


def monge_end_function(system, pieces: int) -> ca.Function:
    """(p, d) -> end - aim after ``pieces`` sides d from p = (start, aim) (10,): the derived held flow of
    Monge's system (its generated ``flow``, a polynomial of the start, the inputs and the hold) composed
    over the pieces, side k a unit hold of the inputs d_k; built once."""

    def build() -> ca.Function:
        flow = system._kernels.casadi("flow")
        p = ca.SX.sym("p", 10)
        d = ca.SX.sym("d", 2 * pieces)
        x = p[:5]
        for k in range(pieces):
            x = flow(x, d[2 * k:2 * k + 2], 1.0)
        return ca.Function("monge_end", [p, d], [x - p[5:]])

    return model_of(system, (pieces, "monge end"), build)


def monge_end_map(system, pieces: int) -> EndMap:
    """``monge_end_function`` with its Jacobian and Hessian for ``min_energy``; built once."""

    def build() -> EndMap:
        p, d = ca.SX.sym("p", 10), ca.SX.sym("d", 2 * pieces)
        return EndMap(p, d, monge_end_function(system, pieces)(p, d))

    return model_of(system, (pieces, "monge end map"), build)


__all__ = ["body_axes", "body_end_function", "body_end_map", "body_error_state", "monge_end_function",
           "monge_end_map"]
