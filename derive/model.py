"""The system (1) and the symbols every derivation stage shares.

This module is the single definition of the model: the vector fields h1, h2
of (1) are the only formulas typed from the paper that the derivation
trusts. Everything else is computed from them.
"""

from __future__ import annotations

import sympy as sp

x1, x2, x3, x4, x5 = X = sp.symbols("x1:6", real=True)
u1, u2 = U = sp.symbols("u1:3", real=True)
r = sp.Symbol("r", nonnegative=True)
d, phi, z1, z2 = sp.symbols("d phi z1 z2", real=True)
XI = (r, d, phi, z1, z2)
alpha = sp.Symbol("alpha", positive=True)
mu1, mu2 = MU = sp.symbols("mu1:3", real=True)
theta = sp.Symbol("theta", real=True)

# (1): xdot = h1(x) u1 + h2(x) u2
h1 = sp.Matrix([1, 0, -x2, -x3 - x1 * x2, -x2**2])
h2 = sp.Matrix([0, 1, x1, x1**2, -x3 + x1 * x2])
f = h1 * u1 + h2 * u2

# gamma (43) names the final reference of phi; the derivation works with the
# representative that (44) implies (phi + pi = 0 at the target, i.e. -pi) and
# keeps phi in the branch (gamma_c - pi, gamma_c + pi].
GAMMAS = {"0": sp.Integer(0), "pi": -sp.pi}
