"""The three-link kinematic snake (Ishikawa [9]): three non-sliding wheels at the link centres.

Geometry: the head link (half-length h0) carries its wheel at (x, y) and points along theta; its
rear end is joint 1, behind which the middle link (half-length h1) points along theta + q1; its rear
end is joint 2, behind which the tail link (half-length h2) points along theta + q1 + q2. Each wheel
allows no velocity across its link. The inputs are the joint rates (q1_dot, q2_dot); the three
constraints solve for (x_dot, y_dot, theta_dot) by Cramer's rule, whose minor D vanishes where
the three wheel axles meet in a point or are parallel (the straight and the arc shapes).
"""

from __future__ import annotations

import sympy as sp

from derive.systems.model import Model, Param, kernel_fields, no_slip_rows, unit

x, y, theta, q1, q2 = STATE = sp.symbols("x y theta q1 q2", real=True)
h0, h1, h2 = sp.symbols("h0 h1 h2", positive=True)


def pfaffian() -> sp.Matrix:
    """The 3 x 5 constraint matrix W(q): W q_dot = 0 (head, middle, tail wheel)."""
    head = sp.Matrix([x, y])
    joint1 = head - h0 * unit(theta)
    middle = joint1 - h1 * unit(theta + q1)
    joint2 = joint1 - 2 * h1 * unit(theta + q1)
    tail = joint2 - h2 * unit(theta + q1 + q2)
    rows = [no_slip_rows(p, a, STATE) for p, a in ((head, theta), (middle, theta + q1), (tail, theta + q1 + q2))]
    return sp.Matrix(rows)


def model() -> Model:
    g1, g2, det = kernel_fields(pfaffian(), STATE, (3, 4), angles=(theta, q1, q2))
    return Model(
        name="snake", state=STATE, inputs=("q1_dot", "q2_dot"),
        params=(Param(h0, 0.5, "half-length of the head link (length units)"),
                Param(h1, 0.5, "half-length of the middle link"),
                Param(h2, 0.5, "half-length of the tail link")),
        g1=g1, g2=g2,
        reference=("Three-link kinematic snake of Ishikawa & Astolfi, Section I, ref. [9] (Ishikawa): a passive "
                   "non-sliding wheel at each link's centre; (x, y) the head wheel, theta the head's heading, q1 the "
                   "middle link's angle to the head, q2 the tail's to the middle link; inputs the joint rates; "
                   "h0, h1, h2 the half-lengths of the head, middle and tail links"),
        singular_set="D = h0 sin q2 - h1 sin(q1 - q2) - h2 sin q1 = 0 (the straight shape; for equal links every "
                     "arc shape q1 = q2)",
        singular_function=det, angles=(2, 3, 4), notes={"D": det})


__all__ = ["STATE", "model", "pfaffian"]
