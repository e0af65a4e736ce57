"""derive/nilpotent.py on the rolling sphere and on (1) in disguise.

Symbolic, exact: the map pushes the nilpotent approximation's fields onto h1, h2 of (1) with zero
remainder; the approximation error has weighted order >= the coordinate's weight; the growth vector
is (2, 3, 5) at random points of the chart; the pipeline recovers a known answer on (1) under a
random change of coordinates.
"""

from __future__ import annotations

import random

import pytest
import sympy as sp

from derive import lie, nilpotent, sphere
from derive.model import X, h1, h2

W = sp.symbols("w1:6", real=True)


@pytest.fixture(scope="module")
def sphere_nil():
    return sphere.derive_sphere()


def _pushes_onto_normal_form(nil) -> list[sp.Expr]:
    J = nil.xi_of_z.jacobian(nil.z)
    at = dict(zip(X, nil.xi_of_z, strict=True))
    return [sp.expand(e) for Zh, h in zip(nil.Zhat, (h1, h2), strict=True)
            for e in J * Zh - h.subs(at, simultaneous=True)]


def test_sphere_map_pushes_approximation_onto_h1_h2(sphere_nil):
    assert sphere_nil.growth == (2, 3, 5)
    assert sphere_nil.weights == (1, 1, 2, 3, 3)
    assert _pushes_onto_normal_form(sphere_nil) == [0] * 10


def test_sphere_chart_fields_are_the_quaternion_kinematics():
    # d/dt of the Gibbs vector along q_dot = 1/2 (0, omega) * q, checked at a random unit quaternion
    F1, F2 = sphere.chart_fields()
    rng = random.Random(4)
    q = sp.Matrix([sp.Rational(rng.randint(-9, 9), 7) for _ in range(4)])
    qdot = {}
    for k, (a, b) in enumerate(((1, 0), (0, 1))):
        w = sphere.omega(a, b)
        qd = sphere.quat_mul((0, *w), q) / 2
        g_dot = [(qd[i + 1] * q[0] - q[i + 1] * qd[0]) / q[0] ** 2 for i in range(3)]
        qdot[k] = g_dot
    at = {sphere.g1: q[1] / q[0], sphere.g2: q[2] / q[0], sphere.g3: q[3] / q[0]}
    for k, F in enumerate((F1, F2)):
        assert [sp.simplify(F[i + 2].subs(at) - qdot[k][i]) for i in range(3)] == [0, 0, 0]


def test_sphere_approximation_error_has_its_homogeneous_order(sphere_nil):
    n = sphere_nil
    for Z, Zhat in zip(n.Z, n.Zhat, strict=True):
        for j, w in enumerate(n.weights):
            # privileged: nothing below degree w_j - 1; the error Z - Zhat starts at degree >= w_j
            assert nilpotent.lowest_weighted_degree(Z[j], n.z, n.weights, 4) >= w - 1
            assert nilpotent.lowest_weighted_degree(Z[j] - Zhat[j], n.z, n.weights, 4) >= w
            # Zhat is homogeneous of degree w_j - 1 (the fields have degree -1)
            assert sp.expand(Zhat[j] - nilpotent.weighted_part(Zhat[j], n.z, n.weights, w - 1)) == 0


def test_sphere_chart_round_trips_through_normal_form(sphere_nil):
    n = sphere_nil
    back = n.x_of_xi.subs(dict(zip(X, n.xi_of_x, strict=True)), simultaneous=True).applyfunc(sp.expand)
    assert list(back) == list(sphere.S)


def test_sphere_growth_vector_at_random_points():
    F1, F2 = sphere.chart_fields()
    rng = random.Random(12)
    for _ in range(4):
        point = [sp.Rational(rng.randint(-30, 30), 10) for _ in range(5)]
        assert nilpotent.growth_at((F1, F2), sphere.S, point) == (2, 3, 5)
        assert lie.growth_vector([F1, F2], list(sphere.S), 3, point) == (2, 3, 5)


def _disguise(seed: int, nonlinear: bool):
    """(1) in coordinates w with x = L (w + p(w)), p strictly triangular: polynomial both ways."""
    rnd = random.Random(seed)
    L = sp.eye(5)
    while True:  # a sparse random invertible L keeps the symbolic work small
        L = sp.Matrix(5, 5, lambda i, j: rnd.choice([0, 0, 0, 1, -1, 2]) if i != j else rnd.choice([1, 2, -1]))
        if L.det() != 0:
            break
    t = list(W)
    if nonlinear:
        t[2] += rnd.choice([1, -1]) * W[0] ** 2
        t[3] += rnd.choice([1, 2]) * W[0] * W[1]
        t[4] += rnd.choice([1, -2]) * W[2] * W[0]
    x_of_w = (L * sp.Matrix(t)).applyfunc(sp.expand)
    s = L.inv() * sp.Matrix(X)
    w_of_x: list[sp.Expr] = []
    for j in range(5):
        w_of_x.append(sp.expand(s[j] - (t[j] - W[j]).subs(dict(zip(W[:j], w_of_x, strict=True)), simultaneous=True)))
    J_inv = x_of_w.jacobian(W).inv().applyfunc(sp.expand)
    at = dict(zip(X, x_of_w, strict=True))
    fields = [(J_inv * h.subs(at, simultaneous=True)).applyfunc(sp.expand) for h in (h1, h2)]
    return fields, sp.Matrix(w_of_x)


@pytest.mark.parametrize("seed", [2, pytest.param(1, marks=pytest.mark.slow)])
def test_normal_form_under_linear_disguise_is_recovered_exactly(seed):
    # (1) is its own nilpotent approximation in privileged coordinates x: with a linear disguise
    # the pipeline must give back x itself
    fields, w_of_x = _disguise(seed, nonlinear=False)
    nil = nilpotent.nilpotent_pipeline(fields, W, (0,) * 5, (h1, h2), X)
    assert nil.growth == (2, 3, 5)
    composite = nil.xi_of_x.subs(dict(zip(W, w_of_x, strict=True)), simultaneous=True).applyfunc(sp.expand)
    assert list(composite) == list(X)
    assert _pushes_onto_normal_form(nil) == [0] * 10


@pytest.mark.slow  # ~10 s of SymPy on an idle core
def test_normal_form_under_polynomial_disguise_agrees_to_higher_order():
    # privileged coordinates are unique only up to terms of higher weighted order: the pipeline's
    # coordinates of (1) equal x plus terms of weighted degree > w_j, and its map is exact
    fields, w_of_x = _disguise(5, nonlinear=True)
    nil = nilpotent.nilpotent_pipeline(fields, W, (0,) * 5, (h1, h2), X)
    assert _pushes_onto_normal_form(nil) == [0] * 10
    composite = nil.xi_of_x.subs(dict(zip(W, w_of_x, strict=True)), simultaneous=True).applyfunc(sp.expand)
    for j, w in enumerate((1, 1, 2, 3, 3)):
        assert nilpotent.lowest_weighted_degree(composite[j] - X[j], X, (1, 1, 2, 3, 3), w) > w


def test_pipeline_refuses_a_system_without_the_growth():
    # two commuting fields: D2 = D1, no privileged coordinates of depth 3
    with pytest.raises(ValueError, match="span only 2 of 5"):
        nilpotent.nilpotent_pipeline((sp.Matrix([1, 0, 0, 0, 0]), sp.Matrix([0, 1, 0, 0, 0])), W, (0,) * 5,
                                     (h1, h2), X)
