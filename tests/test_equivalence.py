"""The body maps onto the sphere: the pipeline finds the input change and the rotation (derive/systems/equivalence.py),
and the runtime agrees: the plan of one, through the map, is the plan of the other."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from crosschain.systems import MomentumWheelBody, RollingSphere, quat_conj, quat_mul
from derive.systems import body
from derive.systems.equivalence import find_equivalence


def _values(J1, J2, J3, I1, I2, alpha):
    return {body.J1: J1, body.J2: J2, body.J3: J3, body.I1: I1, body.I2: I2, body.alpha: alpha}


def test_the_pipeline_finds_the_map_at_the_defaults_and_the_runtime_follows_it():
    r = find_equivalence(body.model(), _values(1, sp.Rational(6, 5), sp.Rational(3, 2), sp.Rational(1, 10),
                                               sp.Rational(1, 10), sp.pi / 2))
    assert r["blocks"] and r["rotation"] and r["translation"] and r["pushes"]
    M, c = np.array(r["M"], dtype=float), np.array(r["c"], dtype=float).ravel()
    # the runtime's exact flows agree through the map: hold v on the sphere, M v on the body
    b, s = MomentumWheelBody(), RollingSphere(radius=1.0)
    rng = np.random.default_rng(3)
    qb = np.concatenate([(q := rng.normal(size=4)) / np.linalg.norm(q), rng.uniform(-1, 1, 2)])
    for _ in range(4):
        v, h = rng.uniform(-1, 1, 2), rng.uniform(0.1, 1.0)
        qs = np.concatenate([np.linalg.solve(M, qb[4:]), quat_mul(c, quat_conj(qb[:4]))])
        qb = b.flow(qb, M @ v, h)
        want = s.flow(qs, v, h)
        got = np.concatenate([np.linalg.solve(M, qb[4:]), quat_mul(c, quat_conj(qb[:4]))])
        # the same rotation: q and -q; both flows exact, rounding ~1e-15 per step
        sign = np.sign(np.dot(got[2:], want[2:]))
        np.testing.assert_allclose(got * np.r_[1, 1, sign, sign, sign, sign], want, atol=1e-12)


@pytest.mark.slow  # ~2 min: radicals everywhere (alpha = pi/3)
def test_the_pipeline_finds_the_map_for_oblique_wheels():
    r = find_equivalence(body.model(), _values(2, 1, 3, sp.Rational(3, 10), sp.Rational(1, 5), sp.pi / 3))
    assert r["blocks"] and r["rotation"] and r["translation"] and r["pushes"]
