"""Cartan's Monge system z' = F(y''), F(q) = q^2/2 + q^3/6: the classical (2, 3, 5) example.

Curves x -> (y(x), z(x)) with z' = F(y''): on (x, y, p, q, z), p = y', q = y'', the Pfaffian system
dy - p dx = 0, dp - q dx = 0, dz - F(q) dx = 0; the free velocities are x_dot and q_dot.
"""

from __future__ import annotations

import sympy as sp

from derive.systems.model import Model, kernel_fields, triangular_flow

x, y, p, q, z = STATE = sp.symbols("x y p q z", real=True)


def F(v):
    """The Monge function of the issue: F(q) = q^2/2 + q^3/6."""
    return v**2 / 2 + v**3 / 6


def pfaffian() -> sp.Matrix:
    """Rows of dy - p dx, dp - q dx, dz - F(q) dx in (dx, dy, dp, dq, dz)."""
    return sp.Matrix([[-p, 1, 0, 0, 0], [-q, 0, 1, 0, 0], [-F(q), 0, 0, 0, 1]])


def model() -> Model:
    g1, g2, _ = kernel_fields(pfaffian(), STATE, (0, 3))
    return Model(
        name="monge", state=STATE, inputs=("x_dot", "q_dot"), params=(), g1=g1, g2=g2,
        reference=("Cartan's Monge system z' = F(y''), F(q) = q^2/2 + q^3/6 (Cartan 1910; not nilpotent): "
                   "(x, y, p, q, z) with p = y', q = y''; inputs x_dot and q_dot; no parameters"),
        singular_set="F''(q) = 1 + q = 0 (q = -1)", singular_function=sp.diff(F(q), q, 2),
        flow=triangular_flow(g1, g2, STATE))


__all__ = ["STATE", "F", "model", "pfaffian"]
