"""The arguments of the generated functions that several catalogue entries share.

Every Arg names an input of a generated function and the symbols it binds: the vectors of
the model (1), (18), (27) and the design parameters of the law (derive/law.py). The catalogue
(derive/specs.py) and the phases (derive/phases.py) build their Specs on these.
"""

from __future__ import annotations

from derive.codegen.spec import Arg
from derive.law import d2_point, direction, eps_phi, eps_r, eps_z
from derive.model import MU, XI, U, X, alpha, d, mu2, phi, r, theta, z1, z2

A_X = Arg("x", X, "state (x1, x2, x3, x4, x5) of (1)")
A_U = Arg("u", U, "inputs (u1, u2) of (1)")
A_XI = Arg("xi", XI, "figure-8 coordinates (r, d, phi, z1, z2) of (18)")
A_MU = Arg("mu", MU, "new inputs (mu1, mu2) of (27)")
A_ALPHA = Arg("alpha", (alpha,), "aspect ratio alpha > 0 of the loop (14)", vector=False)
A_THETA = Arg("theta", (theta,), "pre-rotation angle theta of (34)", vector=False)
A_EPS = [Arg("eps_phi", (eps_phi,), "tolerance on phi for the switching sets D1, D2", vector=False),
         Arg("eps_r", (eps_r,), "tolerance on r (r <= eps_r counts as r = 0)", vector=False),
         Arg("eps_z", (eps_z,), "tolerance on z1, z2 (|z| <= eps_z counts as z = 0)", vector=False)]
A_PLAN = [Arg("direction", (direction,), "travel to the far end of D1 at psi = direction * pi (+-1), "
              "0: the law's cost chooses", vector=False),
          Arg("d2_point", (d2_point,), "steer z2 at psi = d2_point * pi/2 only (+-1), 0: the nearer point",
              vector=False)]
A_LAW = [A_X, A_ALPHA, A_THETA, *A_EPS, *A_PLAN]  # the inputs of the law and of u = K(x)

# along a travel only phi varies: r, d, z1, z2 are scalars so that NumPy evaluates their terms once
A_LOOP = [Arg("phi", (phi,), "path parameter phi of the loop (an array of samples)", vector=False),
          Arg("r", (r,), "loop size r >= 0", vector=False), Arg("d", (d,), "loop offset d", vector=False),
          Arg("z1", (z1,), "integral invariant z1", vector=False),
          Arg("z2", (z2,), "integral invariant z2", vector=False)]
A_MU2 = Arg("mu2", (mu2,), "tangential input mu2 = phi_dot of the travel (+-1)", vector=False)

__all__ = ["A_ALPHA", "A_EPS", "A_LAW", "A_LOOP", "A_MU", "A_MU2", "A_PLAN", "A_THETA", "A_U", "A_X", "A_XI"]
