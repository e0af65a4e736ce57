"""derive/digital/_drift.py and _decide.close_sensitivity against the exact flow of (1).

The unit-input law's closing travel pre-aims its hold at the derived drift of a held travel sample
(c3 h^3 + c4 h^4 in z) and lands on gamma within floor / max|dE/dphi| of Case 2 + Case 1's end map:
both are checked here on the exact flow of a held input (flow_constant_input), at seeded points.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import crosschain
from derive.digital._decide import close_sensitivity
from derive.digital._drift import travel_drift
from derive.model import alpha, d, mu2, phi, r, z1, z2

from conftest import derived

GAMMAS = {"0": 0.0, "pi": np.pi}


@pytest.mark.parametrize("g", GAMMAS)
def test_a_held_travel_sample_drifts_z_as_derived(g):
    """One travel sample at the mid-sample phi from the loop, on the exact flow: z moves by the
    derived c3 h^3 + c4 h^4 within 3 % at h = 1e-2 (1.2 % measured: the next orders), and the
    drift scales as h^3 (a twice shorter sample drifts 8 x less, within 2 %)."""
    fig, _, dyn = derived()[g]
    (c31, c32), (c41, c42) = travel_drift(fig, dyn)
    rng = np.random.default_rng(5)
    for _ in range(3):
        a_v, r_v, d_v = rng.uniform(0.5, 2.5), rng.uniform(0.3, 1.5), rng.uniform(-1, 1)
        p_v, sgn = float(fig.gamma_c) + rng.uniform(-3, 3), rng.choice([-1.0, 1.0])
        drifts = []
        for h in (1e-2, 5e-3):
            at = {alpha: a_v, r: r_v, d: d_v, phi: p_v, z1: 0, z2: 0}
            x0 = np.array([float(e.subs(at)) for e in fig.x])
            v = [float(sp.diff(e, mu2).subs({**at, phi: p_v + sgn * h / 2})) * sgn * h for e in dyn.u_of_mu]
            xi = crosschain.to_xi(crosschain.flow_constant_input(x0, np.array(v), 1.0), a_v, GAMMAS[g])
            pred = [float(c3.subs(at)) * (sgn * h) ** 3 + float(c4.subs(at)) * (sgn * h) ** 4
                    for c3, c4 in ((c31, c41), (c32, c42))]
            scale = max(abs(p) for p in pred)
            assert np.abs(xi[3:] - pred).max() <= 0.03 * scale
            drifts.append(xi[3:])
        big = np.abs(drifts[0]).argmax()
        assert drifts[0][big] / drifts[1][big] == pytest.approx(8.0, rel=0.02)


@pytest.mark.parametrize("g", GAMMAS)
def test_case_2_then_case_1_end_as_derived_off_gamma(g):
    """From x(r, d, gamma + delta, 0, 0), Case 2 (x1 to 0 along h1) then Case 1 (x2 to 0 along h2)
    on the exact flow end at |x3..x5| = max|dE/dphi| |delta| to first order (within 1 % at delta
    = 1e-5: the second order), and at the origin from delta = 0 (to rounding)."""
    fig, _, _ = derived()[g]
    sens = close_sensitivity(fig)
    rng = np.random.default_rng(6)
    for _ in range(3):
        a_v, r_v, d_v = rng.uniform(0.5, 2.5), rng.uniform(0.3, 1.5), rng.uniform(-1, 1)
        ends = []
        for delta in (0.0, 1e-5):
            at = {alpha: a_v, r: r_v, d: d_v, phi: float(fig.gamma_c) + delta, z1: 0, z2: 0}
            x = np.array([float(e.subs(at)) for e in fig.x])
            x = crosschain.flow_constant_input(x, np.array([-x[0], 0.0]), 1.0)  # Case 2
            x = crosschain.flow_constant_input(x, np.array([0.0, -x[1]]), 1.0)  # Case 1
            ends.append(np.abs(x).max())
        assert ends[0] <= 1e-14
        assert ends[1] == pytest.approx(float(sens.subs({alpha: a_v, r: r_v, d: d_v})) * 1e-5, rel=0.01)
