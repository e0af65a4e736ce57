"""The generic landing's model: RK4 on a system's fields in the chart at the aim, and its Jacobian (CasADi).

Used by ``crosschain.systems._landing.land_chart`` (its Gauss-Newton steps' Jacobian: a model's
error slows the steps, the rollout decides) and by ``crosschain.systems._refine``.
"""

from __future__ import annotations

import casadi as ca

from crosschain.systems._system import model_of

SUBSTEPS = 4  # RK4 steps a piece in the generic model (its Jacobian only: accuracy sets the rate, not the result)


def chart_model(system, pieces: int) -> ca.Function:
    """(s0, aim, d) -> s_end: RK4 (SUBSTEPS a piece) on the fields in the chart at the aim, built once per system."""

    def build() -> ca.Function:
        fields = system.casadi_fields()
        if not fields.is_a("SXFunction"):
            fields = fields.expand()
        s0 = ca.SX.sym("s0", 5)
        aim = ca.SX.sym("aim", fields.size1_in(1), fields.size2_in(1))
        d = ca.SX.sym("d", 2 * pieces)

        def rate(s, a):
            F = fields(s, aim)
            F = ca.reshape(F, 2, 5).T if F.shape == (10, 1) else F  # (5, 2), or its rows flattened
            return ca.mtimes(F, a)

        s, h = s0, 1.0 / SUBSTEPS
        for k in range(pieces):
            a = d[2 * k:2 * k + 2]
            for _ in range(SUBSTEPS):
                k1 = rate(s, a)
                k2 = rate(s + 0.5 * h * k1, a)
                k3 = rate(s + 0.5 * h * k2, a)
                k4 = rate(s + h * k3, a)
                s = s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        return ca.Function("chart_model", [s0, aim, d], [s], {"cse": True})

    return model_of(system, (pieces, "model"), build)


def chart_jacobian(system, pieces: int) -> ca.Function:
    """(s0, aim, d) -> (s_end, d s_end / d d) of ``chart_model``."""

    def build() -> ca.Function:
        model = chart_model(system, pieces)
        s0, aim, d = (ca.SX.sym(n, *model.size_in(i)) for i, n in enumerate(("s0", "aim", "d")))
        s = model(s0, aim, d)
        return ca.Function("chart_jacobian", [s0, aim, d], [s, ca.densify(ca.jacobian(s, d))], {"cse": True})

    return model_of(system, (pieces, "jacobian"), build)


__all__ = ["SUBSTEPS", "chart_jacobian", "chart_model"]
