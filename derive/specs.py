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
from derive.args import A_ALPHA, A_LAW, A_MU, A_PLAN, A_THETA, A_U, A_X, A_XI
from derive.codegen.spec import Spec
from derive.digital import DIGITAL_OUTPUTS, MEMORY, digital_specs
from derive.law import LAW_CONSTANTS, LAW_OUTPUTS, PLAN_COST_NAMES, RATE_NAMES, switched_law, switching_rates
from derive.model import X, f, h1, h2, theta
from derive.phases import PHASE_CONSTANTS, loop_constants, phase_specs, travel_norm_specs
from derive.sphere import sphere_specs
from derive.transform import r_steps, rotation_block, xi_steps

GKEY = {"0": "g0", "pi": "gpi"}  # gamma (43) -> suffix of the function names
U_SLICE = slice(LAW_OUTPUTS.index("u1"), LAW_OUTPUTS.index("u2") + 1)  # u = K(x) among the law's outputs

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
    program = switched_law(figs[g], invs[g], dyns[g])
    law_prog, law = program.steps, program.outputs
    return [
        Spec(f"crosschain_law_{k}", A_LAW, law, (len(law),),
             f"Switched state feedback of Section III-D (corrected), gamma = {g}.",
             "(" + ", ".join(LAW_OUTPUTS) + ")", singular=True, steps=law_prog),
        Spec(f"crosschain_feedback_{k}", A_LAW, law[U_SLICE], (2,),
             f"The complete static feedback u = K(x), gamma = {g}.", "(u1, u2)", singular=True,
             steps=law_prog, numpy_slice_of=(f"crosschain_law_{k}", U_SLICE.start, U_SLICE.stop)),
    ]


def rate_and_cost_specs(figs, invs, dyns) -> list[Spec]:
    """Generated functions of the law besides the law itself: its rates and its plan cost."""
    specs = []
    for g, key in GKEY.items():
        rates = switching_rates(figs[g], dyns[g])
        specs.append(Spec(
            f"crosschain_rates_{key}", [A_ALPHA], [rates[n] for n in RATE_NAMES], (len(RATE_NAMES),),
            f"Derived rates of the law at the switching sets, gamma = {g} (derive/law.py switching_rates).",
            "(" + ", ".join(RATE_NAMES) + ")"))
        law = switched_law(figs[g], invs[g], dyns[g])
        specs.append(Spec(
            f"crosschain_plan_cost_{key}", [A_X, A_ALPHA, A_THETA, *A_PLAN], list(law.plan.costs),
            (len(law.plan.costs),),
            f"The law's estimated time of each plan at x and its choice, gamma = {g} (the steps of "
            f"crosschain_law_{key} that choose: 0 near, 1 consistent, 2 grow the loop first).",
            "(" + ", ".join(PLAN_COST_NAMES) + ")", singular=True, steps=[*law.coordinates.steps, *law.plan.steps]))
    return specs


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
           "per_gamma", "rate_and_cost_specs", "system_specs", "transform_specs"]
