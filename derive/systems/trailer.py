"""Two off-axle trailers behind a unicycle tractor (Vendittelli & Oriolo [17]).

Geometry: the tractor's axle midpoint (x1, x2), heading phi; hitch 1 at d0 behind the axle; the
first trailer's axle at l1 behind hitch 1, heading theta1; hitch 2 at d1 behind that axle; the second
trailer's axle at l2 behind hitch 2, heading theta2. Each axle rolls without sliding sideways;
the inputs are the tractor's forward speed v and yaw rate omega.
"""

from __future__ import annotations

import sympy as sp

from derive.systems.model import Model, Param, no_slip_rows, solve_linear, unit

x1, x2, phi, theta1, theta2 = STATE = sp.symbols("x1 x2 phi theta1 theta2", real=True)
d0, l1, d1, l2 = sp.symbols("d0 l1 d1 l2", positive=True)


def pfaffian() -> sp.Matrix:
    """The 3 x 5 constraint matrix: no sideways velocity at the tractor's and the trailers' axles."""
    axle0 = sp.Matrix([x1, x2])
    axle1 = axle0 - d0 * unit(phi) - l1 * unit(theta1)
    axle2 = axle1 - d1 * unit(theta1) - l2 * unit(theta2)
    return sp.Matrix([no_slip_rows(p, a, STATE) for p, a in ((axle0, phi), (axle1, theta1), (axle2, theta2))])


def model() -> Model:
    """The fields: the constraints and the two input definitions, solved by Cramer's rule."""
    # rows: the three constraints, then v = e(phi) . (x1_dot, x2_dot) and omega = phi_dot
    A = sp.Matrix.vstack(pfaffian(), sp.Matrix([[sp.cos(phi), sp.sin(phi), 0, 0, 0], [0, 0, 1, 0, 0]]))
    B = sp.Matrix([[0, 0], [0, 0], [0, 0], [1, 0], [0, 1]])
    sol, det = solve_linear(A, B, STATE, (phi, theta1, theta2))
    g1, g2 = sol[:, 0] / det, sol[:, 1] / det
    b1, b2 = phi - theta1, theta1 - theta2
    sigma = d1**2 * (d0 + l1 * sp.cos(b1)) * sp.sin(b2) - l1**2 * (l2 + d1 * sp.cos(b2)) * sp.sin(b1)
    return Model(
        name="trailer", state=STATE, inputs=("v", "omega"),
        params=(Param(d0, 0.3, "tractor axle -> hitch 1 (length units)"),
                Param(l1, 1.0, "hitch 1 -> axle of trailer 1"),
                Param(d1, 0.3, "axle of trailer 1 -> hitch 2"),
                Param(l2, 1.0, "hitch 2 -> axle of trailer 2")),
        g1=g1, g2=g2,
        reference=("Unicycle with two off-axle trailers, Ishikawa & Astolfi, Section I, ref. [17] (Vendittelli & "
                   "Oriolo; the form of Zuyev & Grushkovskaya, arXiv:2403.03341, eqs. (2)-(3)): (x1, x2) the "
                   "tractor's axle midpoint, phi its heading, theta1, theta2 the trailers' headings; inputs the "
                   "forward speed v and yaw rate omega; offsets d0 (tractor axle -> hitch 1), l1 (hitch 1 -> "
                   "trailer-1 axle), d1 (trailer-1 axle -> hitch 2), l2 (hitch 2 -> trailer-2 axle)"),
        singular_set="Sigma: d1^2 (d0 + l1 cos b1) sin b2 = l1^2 (l2 + d1 cos b2) sin b1, b1 = phi - theta1, "
                     "b2 = theta1 - theta2 (every aligned configuration; everywhere when d0 = 0)",
        singular_function=d0**2 * sigma, angles=(2, 3, 4), notes={"sigma": sigma})


__all__ = ["STATE", "model", "pfaffian"]
