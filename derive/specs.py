"""The catalogue of generated functions: every function derive/ emits, in emission order.

Each entry of :data:`CATALOGUE` is a function ``(figs, invs, dyns) -> list[Spec]`` that
receives the derivation of both values of gamma (dicts keyed by ``"0"`` and ``"pi"``:
the figure-8 transform, its inverse (Lemma 1) and the mu-dynamics (26)). A branch that
adds generated functions writes such a function in its own derive module and appends
it to :data:`CATALOGUE` (one line). The order of the catalogue is the order of the
functions in generated/numpy_kernels.py and generated/c/crosschain.c, so appending
keeps the existing files byte-identical.

:data:`CONSTANTS` lists the module-level tuples emitted beside the NumPy kernels.
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp

from derive import lie
from derive.codegen import Arg, Spec
from derive.digital import DIGITAL_OUTPUTS, MEMORY, digital_specs
from derive.law import (
    LAW_CONSTANTS,
    LAW_OUTPUTS,
    d2_point,
    direction,
    eps_phi,
    eps_r,
    eps_z,
    law_program,
    rate_and_cost_specs,
)
from derive.model import MU, XI, U, X, alpha, f, h1, h2, theta
from derive.phases import PHASE_CONSTANTS, loop_constants, phase_specs, travel_norm_specs
from derive.sphere import sphere_specs
from derive.transform import r_steps, rotation_block, xi_steps

GKEY = {"0": "g0", "pi": "gpi"}  # gamma (43) -> suffix of the function names
U_SLICE = slice(LAW_OUTPUTS.index("u1"), LAW_OUTPUTS.index("u2") + 1)  # u = K(x) among the law's outputs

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

SpecSource = Callable[[dict, dict, dict], list[Spec]]


def system_specs(figs, invs, dyns) -> list[Spec]:
    """The functions that do not depend on gamma: (1), its brackets, (27), (36)-(38), r of Lemma 1."""
    H = sp.Matrix.hstack(h1, h2)
    h3 = lie.lie_bracket(h1, h2, X)
    B = sp.Matrix.hstack(h3, lie.lie_bracket(h1, h3, X), lie.lie_bracket(h2, h3, X))
    r_prog, r_x = r_steps(sp.Matrix(X), invs["0"])
    return [
        Spec("crosschain_f", [A_X, A_U], list(f), (5,), "Right-hand side of (1).", "x_dot"),
        Spec("crosschain_vector_fields", [A_X], list(H), (5, 2), "Vector fields h1, h2 of (1) as "
             "columns.", "[h1 h2]"),
        Spec("crosschain_brackets", [A_X], list(B), (5, 3), "Lie brackets h3, h4, h5 of (2)-(4) "
             "as columns (derived).", "[h3 h4 h5]"),
        Spec("crosschain_mu_to_u", [A_XI, A_MU, A_ALPHA], list(dyns["0"].u_of_mu), (2,),
             "Feedback transformation (27): u from mu (derived; the same for both gamma).",
             "(u1, u2)"),
        Spec("crosschain_jacobian_det", [A_XI, A_ALPHA], [figs["0"].det_jacobian], (),
             "det dx/dxi, zero iff r = 0.", "determinant"),
        Spec("crosschain_rotate", [A_X, A_THETA], list(rotation_block(theta) * sp.Matrix(X)), (5,),
             "Pre-rotation (36)-(38): x_bar = Rot_theta^-1 x.", "x_bar"),
        Spec("crosschain_inverse_r", [A_X, A_ALPHA], [r_x], (),
             "r of Lemma 1: the positive root of (21) (closed form + 2 Newton steps).",
             "r >= 0", singular=True, steps=r_prog),
    ]


def transform_specs(figs, invs, dyns, g: str) -> list[Spec]:
    """The transform (13)-(17), its Jacobian, its inverse (Lemma 1) and the mu-dynamics (26) for one gamma."""
    k, fig, inv, dyn = GKEY[g], figs[g], invs[g], dyns[g]
    r_prog, r_x = r_steps(sp.Matrix(X), invs["0"])  # r of Lemma 1 does not depend on gamma: one program
    xi_prog, xi_out = xi_steps(fig, inv, sp.Matrix(X), r_x)
    return [
        Spec(f"crosschain_xi_to_x_{k}", [A_XI, A_ALPHA], list(fig.x), (5,),
             f"Forward transform (13)-(17), gamma = {g}.", "x"),
        Spec(f"crosschain_jacobian_{k}", [A_XI, A_ALPHA], list(fig.jacobian), (5, 5),
             f"Jacobian dx/dxi of the forward transform, gamma = {g}.", "dx/dxi (row i, col j)"),
        Spec(f"crosschain_x_to_xi_{k}", [A_X, A_ALPHA], list(xi_out), (5,),
             f"Inverse transform, Lemma 1, gamma = {g} (x not in D).", "(r, d, phi, z1, z2)",
             singular=True, steps=r_prog + xi_prog),
        Spec(f"crosschain_xi_dot_{k}", [A_XI, A_MU, A_ALPHA], list(dyn.xi_dot), (5,),
             f"mu-dynamics (26), derived (see ERRATA.md), gamma = {g}.", "xi_dot"),
    ]


def controller_specs(figs, invs, dyns, g: str) -> list[Spec]:
    """The switched law of Section III-D (all its outputs) and u = K(x) alone, for one gamma."""
    k = GKEY[g]
    law_prog, law = law_program(figs[g], invs[g], dyns[g])
    return [
        Spec(f"crosschain_law_{k}", A_LAW, law, (len(law),),
             f"Switched state feedback of Section III-D (corrected), gamma = {g}.",
             "(" + ", ".join(LAW_OUTPUTS) + ")", singular=True, steps=law_prog),
        Spec(f"crosschain_feedback_{k}", A_LAW, law[U_SLICE], (2,),
             f"The complete static feedback u = K(x), gamma = {g}.", "(u1, u2)", singular=True,
             steps=law_prog, numpy_slice_of=(f"crosschain_law_{k}", U_SLICE.start, U_SLICE.stop)),
    ]


def per_gamma(*parts: Callable[..., list[Spec]]) -> SpecSource:
    """A catalogue entry calling each ``part(figs, invs, dyns, g)`` for gamma = 0, then gamma = pi."""

    def specs(figs, invs, dyns) -> list[Spec]:
        return [s for g in GKEY for part in parts for s in part(figs, invs, dyns, g)]

    specs.__name__ = "per_gamma(" + ", ".join(p.__name__ for p in parts) + ")"
    return specs


# Append a ``(figs, invs, dyns) -> list[Spec]`` here to generate more functions.
CATALOGUE: list[SpecSource] = [
    system_specs,
    per_gamma(transform_specs, controller_specs),
    rate_and_cost_specs,  # the law's switching-set rates and plan cost (derive/law.py)
    phase_specs,  # derive/phases.py: the closed-form phases (crosschain._sim.hybrid)
    sphere_specs,  # the rolling sphere of Fig. 1 through its nilpotent approximation (derive/sphere.py)
    digital_specs,  # the sampled-data controller's step (derive/digital.py, crosschain._law.digital)
    travel_norm_specs,  # ||u|| along a travel: the unit-input law's travel time (derive/phases.py)
]

# name -> (value, comment): tuples emitted into numpy_kernels.py for the runtime to read
CONSTANTS: dict[str, tuple[tuple, str]] = {  # derive/law.py, derive/phases.py, derive/digital.py
    **LAW_CONSTANTS, **PHASE_CONSTANTS,
    "DIGITAL_OUTPUTS": (DIGITAL_OUTPUTS, "order of the outputs of crosschain_digital_step_*"),
    "DIGITAL_MEMORY": (MEMORY, "fields of the digital controller's memory vector"),
}


def build_constants(figs, dyns) -> dict[str, tuple[tuple, str]]:
    """:data:`CONSTANTS` and the constants read off the derivation (the travel's monomials)."""
    return {**CONSTANTS, **loop_constants(figs, dyns)}


def build_specs(figs, invs, dyns) -> list[Spec]:
    """Every generated function, in the order of :data:`CATALOGUE`; names must be unique."""
    specs = [s for source in CATALOGUE for s in source(figs, invs, dyns)]
    seen: set[str] = set()
    for s in specs:
        if s.name in seen:
            raise ValueError(f"catalogue: two generated functions are named {s.name}")
        seen.add(s.name)
    return specs


__all__ = ["CATALOGUE", "CONSTANTS", "GKEY", "U_SLICE", "build_constants", "build_specs", "controller_specs",
           "per_gamma", "system_specs", "transform_specs"]
