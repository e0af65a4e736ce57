"""Tests for derive.lie (Lie brackets, Hall basis, growth vectors)."""

from __future__ import annotations

import random
from itertools import product

import numpy as np
import pytest
import sympy as sp

from derive.lie import (
    bracket_table,
    bracket_word_length,
    evaluate_word,
    growth_vector,
    hall_basis,
    larc_determinant,
    lie_bracket,
)

X3 = sp.symbols("x1:4")
X5 = sp.symbols("x1:6")
x1, x2, x3, x4, x5 = X5
H1 = sp.Matrix([1, 0, -x2, -x3 - x1 * x2, -(x2**2)])
H2 = sp.Matrix([0, 1, x1, x1**2, -x3 + x1 * x2])
CROSS = [H1, H2]


def col(*entries: object) -> sp.Matrix:
    return sp.Matrix(entries)


def is_zero(v: sp.Matrix) -> bool:
    return all(sp.expand(e) == 0 for e in v)


def random_field(rng: random.Random, syms: tuple[sp.Symbol, ...]) -> sp.Matrix:
    monomials = [sp.Integer(1), *syms, *(a * b for a, b in product(syms, repeat=2))]
    return sp.Matrix(
        [sum(rng.randint(-3, 3) * m for m in monomials) for _ in range(len(syms))]
    )


def witt(n: int, k: int) -> int:
    return sum(sp.mobius(d) * n ** (k // d) for d in sp.divisors(k)) // k


# ---------------------------------------------------------------- brackets
@pytest.mark.parametrize(
    ("f", "g", "syms", "expected"),
    [
        (col(1, 0, 0), col(0, 1, X3[0]), X3, col(0, 0, 1)),
        (col(1, 0, -X3[1]), col(0, 1, X3[0]), X3, col(0, 0, 2)),  # Brockett
        (col(X3[1], 0, 0), col(0, 1, 0), X3, col(-1, 0, 0)),
        (col(1, 0, X3[1]), col(0, 1, 0), X3, col(0, 0, -1)),  # chained form
    ],
)
def test_hand_worked_brackets(f, g, syms, expected):
    assert lie_bracket(f, g, syms) == expected


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_antisymmetry_and_jacobi(seed):
    rng = random.Random(seed)
    f, g, h = (random_field(rng, X3) for _ in range(3))
    assert not is_zero(lie_bracket(f, g, X3))  # the test is not vacuous
    assert is_zero(lie_bracket(f, g, X3) + lie_bracket(g, f, X3))
    jacobi = (
        lie_bracket(f, lie_bracket(g, h, X3), X3)
        + lie_bracket(g, lie_bracket(h, f, X3), X3)
        + lie_bracket(h, lie_bracket(f, g, X3), X3)
    )
    assert is_zero(jacobi)


# -------------------------------------------------------------- Hall basis
@pytest.mark.parametrize(
    ("n_gen", "depth", "counts"),
    [(2, 5, (2, 1, 2, 3, 6)), (2, 6, (2, 1, 2, 3, 6, 9)), (3, 5, (3, 3, 8, 18, 48))],
)
def test_hall_basis_sizes_match_witt(n_gen, depth, counts):
    basis = hall_basis(n_gen, depth)
    got = tuple(
        sum(bracket_word_length(w) == k for w in basis) for k in range(1, depth + 1)
    )
    assert got == counts
    assert got == tuple(witt(n_gen, k) for k in range(1, depth + 1))


@pytest.mark.parametrize(("n_gen", "depth"), [(2, 6), (3, 5)])
def test_hall_conditions_hold(n_gen, depth):
    basis = hall_basis(n_gen, depth)
    pos = {w: i for i, w in enumerate(basis)}
    assert len(pos) == len(basis)
    lengths = [bracket_word_length(w) for w in basis]
    assert lengths == sorted(lengths)
    assert basis[:n_gen] == list(range(n_gen))
    for w in basis[n_gen:]:
        u, v = w
        assert u in pos and v in pos and pos[u] < pos[v]
        if isinstance(v, tuple):
            assert pos[v[0]] <= pos[u]


def _expand_free(word):
    """Word -> {tuple of letters: coeff} in the free associative algebra."""
    if isinstance(word, int):
        return {(word,): 1}
    a, b = _expand_free(word[0]), _expand_free(word[1])
    out: dict[tuple[int, ...], int] = {}
    for (p, cp), (q, cq) in product(a.items(), b.items()):
        out[p + q] = out.get(p + q, 0) + cp * cq
        out[q + p] = out.get(q + p, 0) - cp * cq
    return out


@pytest.mark.parametrize(("n_gen", "depth"), [(2, 6), (3, 4)])
def test_hall_words_are_independent_in_free_algebra(n_gen, depth):
    basis = hall_basis(n_gen, depth)
    for k in range(2, depth + 1):
        polys = [_expand_free(w) for w in basis if bracket_word_length(w) == k]
        monos = sorted({m for p in polys for m in p})
        mat = sp.Matrix([[p.get(m, 0) for m in monos] for p in polys])
        assert mat.rank() == len(polys) == witt(n_gen, k)


def test_hall_basis_low_order_words():
    assert hall_basis(2, 3) == [0, 1, (0, 1), (0, (0, 1)), (1, (0, 1))]


# ---------------------------------------------------------- growth vectors
BROCKETT = [col(1, 0, -X3[1]), col(0, 1, X3[0])]
UNICYCLE = [col(1, 0, X3[1]), col(0, 1, 0)]
X4 = sp.symbols("x1:5")
CHAINED4 = [col(1, 0, X4[1], X4[2]), col(0, 1, 0, 0)]
GROWTH_CASES = [
    ("brockett", BROCKETT, X3, 4, (2, 3)),
    ("unicycle", UNICYCLE, X3, 4, (2, 3)),
    ("chained4", CHAINED4, X4, 5, (2, 3, 4)),
    ("cross-chained", CROSS, X5, 6, (2, 3, 5)),
    ("integrable", [col(1, 0, 0), col(0, 1, 0)], X3, 3, (2, 2, 2)),
    ("depth-cut", CROSS, X5, 2, (2, 3)),
]


@pytest.mark.parametrize(
    ("fields", "syms", "depth", "expected"),
    [c[1:] for c in GROWTH_CASES],
    ids=[c[0] for c in GROWTH_CASES],
)
def test_growth_vector_symbolic_and_at_random_point(fields, syms, depth, expected):
    assert growth_vector(fields, syms, depth) == expected
    point = np.random.default_rng(0).normal(size=len(syms))
    assert growth_vector(fields, syms, depth, point=point) == expected
    as_dict = dict(zip(syms, point.tolist(), strict=False))
    assert growth_vector(fields, syms, depth, point=as_dict) == expected


def test_growth_vector_rank_drop_at_singular_point():
    y = sp.symbols("y1:3")
    fields = [col(1, 0), col(0, y[0])]
    assert growth_vector(fields, y, 3) == (2,)
    assert growth_vector(fields, y, 3, point=(0, 5)) == (1, 2)


# ----------------------------------------------------- cross-chained system
def test_cross_chained_brackets_match_paper_eqs_2_to_4():
    h3 = lie_bracket(H1, H2, X5)
    h4 = lie_bracket(H1, h3, X5)
    h5 = lie_bracket(H2, h3, X5)
    assert h3 == col(0, 0, 2, 4 * x1, 4 * x2)
    assert h4 == col(0, 0, 0, 6, 0)
    assert h5 == col(0, 0, 0, 0, 6)
    assert evaluate_word((1, (0, 1)), CROSS, X5) == h5


def test_cross_chained_larc_determinant_is_nonzero_constant():
    h3 = lie_bracket(H1, H2, X5)
    det = larc_determinant(
        [H1, H2, h3, lie_bracket(H1, h3, X5), lie_bracket(H2, h3, X5)], X5
    )
    assert det.free_symbols == set()
    assert det.is_number and det != 0
    assert det == 72


@pytest.mark.parametrize(
    "word",
    [
        (0, (0, (0, 1))),
        (1, (0, (0, 1))),
        (0, (1, (0, 1))),
        (1, (1, (0, 1))),
        ((0, 1), (0, (0, 1))),
        ((0, 1), (1, (0, 1))),
    ],
)
def test_cross_chained_higher_brackets_vanish(word):
    assert is_zero(evaluate_word(word, CROSS, X5))


def test_bracket_table_labels_and_values():
    table = bracket_table(CROSS, X5, 3)
    labels = [label for _, label, _ in table]
    assert labels == ["h1", "h2", "[h1,h2]", "[h1,[h1,h2]]", "[h2,[h1,h2]]"]
    assert table[2][2] == col(0, 0, 2, 4 * x1, 4 * x2)
    assert all(evaluate_word(w, CROSS, X5) == v for w, _, v in table)


# ------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: lie_bracket(col(1, 0), col(0, 1, 0), X3), "f"),
        (lambda: lie_bracket(col(1, 0, 0), [0, 1, 0], X3), "g"),
        (lambda: lie_bracket(col(1, 0, 0), col(0, 1, 0), "xyz"), "x"),
        (lambda: hall_basis(0, 3), "n_generators"),
        (lambda: hall_basis(2, True), "depth"),
        (lambda: bracket_word_length((0, 1, 2)), "word"),
        (lambda: bracket_word_length(-1), "word"),
        (lambda: evaluate_word((0, 2), CROSS, X5), "word"),
        (lambda: evaluate_word(0, [], X5), "fields"),
        (lambda: growth_vector(CROSS, X5, 0), "depth"),
        (lambda: growth_vector(CROSS, X5, 3, point=(1, 2)), "point"),
        (lambda: growth_vector(CROSS, X5, 3, point={x1: 0}), "point"),
        (lambda: growth_vector(CROSS, X5, 3, point=[0, 0, 0, 0, "a"]), "point"),
        (lambda: larc_determinant(CROSS, X5), "fields"),
        (lambda: bracket_table(CROSS, X5, -1), "depth"),
    ],
)
def test_bad_input_raises_value_error_naming_argument(call, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        call()
