"""The momentum-wheel body is the rolling sphere: found by the pipeline, not typed in.

Both systems are invariant on SO(3) x R^2 (the body's fields left-invariant, the sphere's
right-invariant), so in their Gibbs charts at the identity their Lie algebras are constant. The
pipeline:

1. structure constants: the brackets of every pair of the five Hall fields at the identity, in the
   Hall frame, for the sphere (rho = 1) and for the body with its inputs changed by an unknown
   M (u = M v, gauge m12 = 0: the sphere is symmetric under rotations of its inputs);
2. M: the solution of "body's constants = sphere's constants" (m11, m22 > 0);
3. L = H_sphere H_body^-1 at the identity, the Lie algebra isomorphism; its rotation block must be
   -C with C a rotation (det L_rot = -1: left- to right-invariant, hence R -> R^T) and its
   translation block M^-1;
4. the state map q_sphere = c * conj(q_body), p = M^-1 r (c the quaternion of C), checked
   symbolically: it pushes the body's fields (inputs M v) onto the sphere's.
"""

from __future__ import annotations

import itertools

import sympy as sp

from derive.sphere import chart_fields, quat_mul, quaternion_rhs
from derive.systems.model import bracket


def _structure(f1: sp.Matrix, f2: sp.Matrix, x) -> tuple[sp.Matrix, list[sp.Matrix]]:
    """(Hall frame at 0, [coefficients of [B_a, B_b] in the Hall frame at 0 for a < b])."""
    f12 = bracket(f1, f2, x)
    basis = [f1, f2, f12, bracket(f1, f12, x), bracket(f2, f12, x)]
    zero = dict.fromkeys(x, 0)
    H0 = sp.Matrix.hstack(*[b.subs(zero) for b in basis])
    coeffs = [sp.simplify(H0.LUsolve(bracket(basis[a], basis[b], x).subs(zero)))
              for a, b in itertools.combinations(range(5), 2)]
    return H0, coeffs


def _rotation_quaternion(C: sp.Matrix) -> sp.Matrix:
    """The unit quaternion (w >= 0) of a rotation matrix (C's trace > -1)."""
    w = sp.sqrt(1 + C.trace()) / 2
    return sp.Matrix([w, (C[2, 1] - C[1, 2]) / (4 * w), (C[0, 2] - C[2, 0]) / (4 * w), (C[1, 0] - C[0, 1]) / (4 * w)])


def find_equivalence(body_model, values: dict) -> dict:
    """Steps 1-4 at the parameter values ``values`` (exact numbers); returns M, C, c and the check."""
    K1, K2 = (k.subs(values) for k in body_model.chart_g)
    s = body_model.chart_symbols
    m11, m21, m22 = sp.symbols("m11 m21 m22", real=True)
    M = sp.Matrix([[m11, 0], [m21, m22]])
    Y1, Y2 = K1 * M[0, 0] + K2 * M[1, 0], K1 * M[0, 1] + K2 * M[1, 1]
    S1, S2 = chart_fields()
    w = sp.symbols("s1 s2 g1 g2 g3", real=True)
    Hs, cs = _structure(S1, S2, w)
    Hb, cb = _structure(Y1, Y2, s)
    eqs = [sp.numer(sp.together(a - b)) for A, B in zip(cb, cs, strict=True) for a, b in zip(A, B, strict=True)]
    eqs = [e for e in (sp.expand(e) for e in eqs) if e != 0]
    sols = [d for d in sp.solve(eqs, [m11, m21, m22], dict=True) if d[m11].is_positive and d[m22].is_positive]
    if not sols:
        raise ValueError("no linear input change maps the body's Lie algebra onto the sphere's")
    Ms = M.subs(sols[0])
    L = sp.simplify(Hs * sp.simplify(Hb.subs(sols[0])).inv())
    rot_b, tr_b, rot_s, tr_s = [0, 1, 2], [3, 4], [2, 3, 4], [0, 1]
    blocks_zero = L[rot_s, tr_b].is_zero_matrix and L[tr_s, rot_b].is_zero_matrix
    C = sp.simplify(-L[rot_s, rot_b])
    is_rotation = sp.simplify(C * C.T - sp.eye(3)).is_zero_matrix and sp.simplify(C.det() - 1) == 0
    translation_ok = sp.simplify(L[tr_s, tr_b] - Ms.inv()).is_zero_matrix
    c = sp.simplify(_rotation_quaternion(C))
    return {"M": Ms, "L": L, "C": C, "c": c, "blocks": blocks_zero, "rotation": is_rotation,
            "translation": translation_ok, "pushes": pushes_forward(body_model, values, Ms, c)}


def pushes_forward(body_model, values: dict, M: sp.Matrix, c: sp.Matrix) -> bool:
    """d/dt of (c * conj(q), M^-1 r) along the body's fields with u = M v equals the sphere's fields (rho = 1)."""
    q = body_model.state[:4]
    v1, v2 = sp.symbols("v1 v2", real=True)
    u = M * sp.Matrix([v1, v2])
    g1, g2 = (g.subs(values) for g in (body_model.g1, body_model.g2))
    qdot = (g1 * u[0] + g2 * u[1])[:4, 0]
    conj = (q[0], -q[1], -q[2], -q[3])
    qs = quat_mul(c, conj)
    qs_dot = quat_mul(c, (qdot[0], -qdot[1], -qdot[2], -qdot[3]))
    p_dot = M.inv() * u
    sphere = quaternion_rhs()
    qw, qx, qy, qz = sp.symbols("qw qx qy qz", real=True)
    rho, su1, su2 = sp.Symbol("rho", positive=True), sp.Symbol("u1", real=True), sp.Symbol("u2", real=True)
    want = sphere.subs({rho: 1, su1: v1, su2: v2}).subs(dict(zip((qw, qx, qy, qz), qs, strict=True)),
                                                        simultaneous=True)
    got = sp.Matrix([*p_dot, *qs_dot])
    return sp.simplify(sp.expand(got - want)).is_zero_matrix


__all__ = ["find_equivalence", "pushes_forward"]
