"""Lie brackets, Philip Hall bases and controllability ranks (SymPy only).

Used to check the controllability structure of the cross-chained system of
Ishikawa & Astolfi, section II, eqs. (1)-(5).

Conventions
-----------
Vector fields are SymPy column matrices of shape ``(n, 1)`` whose entries
are expressions in the state symbols ``x``.  A *bracket word* is either an
``int`` ``i`` (the generator / field number ``i``, zero based) or a pair
``(a, b)`` of words, standing for the Lie bracket ``[a, b]``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from numbers import Integral

import sympy as sp

Word = int | tuple["Word", "Word"]


def _check_symbols(x: Sequence[sp.Symbol]) -> tuple[sp.Symbol, ...]:
    """Validate the state symbols and return them as a tuple."""
    if isinstance(x, (str, sp.Basic)) or not isinstance(x, Sequence):
        raise ValueError("x must be a sequence of sympy Symbols")
    syms = tuple(x)
    if not syms or not all(isinstance(s, sp.Symbol) for s in syms):
        raise ValueError("x must be a non-empty sequence of sympy Symbols")
    if len(set(syms)) != len(syms):
        raise ValueError("x must not contain repeated symbols")
    return syms


def _check_field(field: sp.Matrix, n: int, name: str) -> sp.Matrix:
    """Validate that ``field`` is an ``(n, 1)`` SymPy matrix."""
    if not isinstance(field, sp.MatrixBase) or field.shape != (n, 1):
        raise ValueError(f"{name} must be a sympy column Matrix of shape ({n}, 1)")
    return sp.Matrix(field)


def _check_fields(fields: Sequence[sp.Matrix], n: int) -> list[sp.Matrix]:
    """Validate a non-empty sequence of ``(n, 1)`` vector fields."""
    if isinstance(fields, sp.MatrixBase) or not isinstance(fields, Sequence):
        raise ValueError("fields must be a sequence of sympy Matrices")
    if not fields:
        raise ValueError("fields must not be empty")
    return [_check_field(f, n, f"fields[{i}]") for i, f in enumerate(fields)]


def _check_positive_int(value: int, name: str) -> int:
    """Validate a positive integer (``bool`` rejected)."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def lie_bracket(f: sp.Matrix, g: sp.Matrix, x: Sequence[sp.Symbol]) -> sp.Matrix:
    """Lie bracket of two vector fields.

    Uses the convention ``[f, g] = (dg/dx) f - (df/dx) g``, under which the
    cross-chained system gives ``[h1, h2] = (0, 0, 2, 4 x1, 4 x2)``, i.e. the
    ``+2`` printed in eq. (2) of the paper.

    Parameters
    ----------
    f, g : sympy.Matrix
        Column vector fields of shape ``(len(x), 1)``.
    x : sequence of sympy.Symbol
        State coordinates.

    Returns
    -------
    sympy.Matrix
        The bracket ``[f, g]`` with expanded entries.

    Raises
    ------
    ValueError
        If ``x``, ``f`` or ``g`` is malformed.
    """
    syms = _check_symbols(x)
    n = len(syms)
    f = _check_field(f, n, "f")
    g = _check_field(g, n, "g")
    result = g.jacobian(syms) * f - f.jacobian(syms) * g
    return result.applyfunc(sp.expand)


def bracket_word_length(word: Word) -> int:
    """Length (number of generators) of a bracket word.

    Parameters
    ----------
    word : int or tuple
        A generator index ``i >= 0`` or a pair ``(a, b)`` of words.

    Returns
    -------
    int
        Number of generator occurrences in ``word``.

    Raises
    ------
    ValueError
        If ``word`` is not a valid bracket word.
    """
    if isinstance(word, Integral) and not isinstance(word, bool):
        if word < 0:
            raise ValueError(f"word generator indices must be >= 0, got {word!r}")
        return 1
    if isinstance(word, tuple) and len(word) == 2:
        return bracket_word_length(word[0]) + bracket_word_length(word[1])
    raise ValueError(f"word must be an int or a pair of words, got {word!r}")


def hall_basis(n_generators: int, depth: int) -> list[Word]:
    """Philip Hall basis of the free Lie algebra up to a bracket length.

    The basis ``H`` is totally ordered by length first; words of equal
    length are ordered by generation, i.e. lexicographically by the
    positions of ``(u, v)`` in ``H`` (generators ``0 < 1 < ... < n-1``).
    A word ``w = (u, v)`` of length ``>= 2`` belongs to ``H`` iff

    1. ``u, v`` are in ``H`` and ``u < v``;
    2. ``v`` is a generator, or ``v = (v1, v2)`` with ``v1 <= u``.

    (This is the P. Hall convention of Murray, Li & Sastry.  The variant
    "``u < v`` and ``u = (u1, u2)`` implies ``u2 <= v``" over-counts, e.g. it
    gives 4 words of length 4 on 2 generators instead of Witt's 3.)  The
    number of words of length ``k`` equals Witt's dimension
    ``(1/k) sum_{d | k} mu(d) n**(k/d)``.

    Parameters
    ----------
    n_generators : int
        Number of generators (``>= 1``).
    depth : int
        Maximal bracket length (``>= 1``).

    Returns
    -------
    list of Word
        Hall words ordered as described; ``(0, 1)`` is ``[h1, h2]``.

    Raises
    ------
    ValueError
        If ``n_generators`` or ``depth`` is not a positive integer.
    """
    n_gen = _check_positive_int(n_generators, "n_generators")
    depth = _check_positive_int(depth, "depth")
    basis: list[Word] = list(range(n_gen))
    position: dict[Word, int] = {w: i for i, w in enumerate(basis)}
    by_length: dict[int, list[Word]] = {1: list(basis)}
    for length in range(2, depth + 1):
        new: list[Word] = []
        for u in list(basis):
            len_u = bracket_word_length(u)
            if len_u >= length:
                break
            for v in by_length.get(length - len_u, []):
                if position[u] >= position[v]:
                    continue
                if isinstance(v, tuple) and position[v[0]] > position[u]:
                    continue
                new.append((u, v))
        for w in new:
            position[w] = len(basis)
            basis.append(w)
        by_length[length] = new
    return basis


def evaluate_word(
    word: Word, fields: Sequence[sp.Matrix], x: Sequence[sp.Symbol]
) -> sp.Matrix:
    """Evaluate a bracket word on concrete vector fields.

    Parameters
    ----------
    word : int or tuple
        Bracket word; generator ``i`` stands for ``fields[i]``.
    fields : sequence of sympy.Matrix
        Column vector fields of shape ``(len(x), 1)``.
    x : sequence of sympy.Symbol
        State coordinates.

    Returns
    -------
    sympy.Matrix
        The vector field represented by ``word``.

    Raises
    ------
    ValueError
        If ``word`` is malformed or refers to a missing field.
    """
    syms = _check_symbols(x)
    flds = _check_fields(fields, len(syms))
    bracket_word_length(word)
    return _evaluate(word, flds, syms, {})


def _evaluate(
    word: Word,
    fields: list[sp.Matrix],
    x: tuple[sp.Symbol, ...],
    cache: dict[Word, sp.Matrix],
) -> sp.Matrix:
    """Evaluate an already validated word, memoising sub-brackets."""
    if word in cache:
        return cache[word]
    if isinstance(word, tuple):
        value = lie_bracket(
            _evaluate(word[0], fields, x, cache),
            _evaluate(word[1], fields, x, cache),
            x,
        )
    else:
        if word >= len(fields):
            raise ValueError(
                f"word uses generator {word} but only {len(fields)} fields given"
            )
        value = fields[word]
    cache[word] = value
    return value


def _point_substitution(
    point: Mapping[sp.Symbol, object] | Sequence[object], x: tuple[sp.Symbol, ...]
) -> dict[sp.Symbol, sp.Expr]:
    """Turn ``point`` into an exact (rational) substitution dictionary."""
    if isinstance(point, Mapping):
        if set(point) != set(x):
            raise ValueError("point must assign a value to every symbol of x")
        values = [point[s] for s in x]
    elif isinstance(point, (str, bytes)) or not hasattr(point, "__len__"):
        raise ValueError("point must be a dict or a sequence of numbers")
    else:
        values = list(point)
        if len(values) != len(x):
            raise ValueError(f"point must have {len(x)} entries, got {len(values)}")
    subs: dict[sp.Symbol, sp.Expr] = {}
    for s, value in zip(x, values, strict=False):
        try:
            num = sp.sympify(value)
        except (sp.SympifyError, TypeError) as exc:
            raise ValueError(f"point value for {s} is not a number") from exc
        if not (num.is_number and num.is_real):
            raise ValueError(f"point value for {s} must be a real number")
        subs[s] = sp.Rational(num) if num.is_Float else num
    return subs


def growth_vector(
    fields: Sequence[sp.Matrix],
    x: Sequence[sp.Symbol],
    depth: int,
    point: Mapping[sp.Symbol, object] | Sequence[object] | None = None,
) -> tuple[int, ...]:
    """Ranks of the nested distributions ``D1 ⊂ D2 ⊂ ...``.

    ``D_k`` is spanned by the Hall words (see :func:`hall_basis`) of length
    ``<= k`` evaluated on ``fields``.

    Parameters
    ----------
    fields : sequence of sympy.Matrix
        The generating vector fields.
    x : sequence of sympy.Symbol
        State coordinates.
    depth : int
        Maximal bracket length considered.
    point : dict or sequence of numbers, optional
        If ``None`` the generic rank of the symbolic matrix is returned;
        otherwise the rank at this point (floats are converted exactly to
        rationals, so the rank is exact at that point).

    Returns
    -------
    tuple of int
        ``(rank D1, rank D2, ...)``, stopping at full rank ``len(x)`` or at
        ``depth``.

    Raises
    ------
    ValueError
        If any argument is malformed.
    """
    syms = _check_symbols(x)
    flds = _check_fields(fields, len(syms))
    depth = _check_positive_int(depth, "depth")
    subs = None if point is None else _point_substitution(point, syms)
    cache: dict[Word, sp.Matrix] = {}
    columns: list[sp.Matrix] = []
    ranks: list[int] = []
    words = hall_basis(len(flds), depth)
    for k in range(1, depth + 1):
        for w in words:
            if bracket_word_length(w) == k:
                col = _evaluate(w, flds, syms, cache)
                if subs is not None:
                    col = col.subs(subs)
                columns.append(col.applyfunc(sp.expand))
        rank = sp.Matrix.hstack(*columns).rank(simplify=True)
        ranks.append(int(rank))
        if rank == len(syms):
            break
    return tuple(ranks)


def larc_determinant(fields: Sequence[sp.Matrix], x: Sequence[sp.Symbol]) -> sp.Expr:
    """Determinant of ``[h1 ... hn]`` for exactly ``n = len(x)`` fields.

    Parameters
    ----------
    fields : sequence of sympy.Matrix
        Exactly ``len(x)`` column vector fields.
    x : sequence of sympy.Symbol
        State coordinates.

    Returns
    -------
    sympy.Expr
        The simplified determinant (nonzero means LARC holds there).

    Raises
    ------
    ValueError
        If the number or shape of ``fields`` is wrong.
    """
    syms = _check_symbols(x)
    flds = _check_fields(fields, len(syms))
    if len(flds) != len(syms):
        raise ValueError(
            f"fields must contain exactly {len(syms)} fields, got {len(flds)}"
        )
    return sp.factor(sp.Matrix.hstack(*flds).det(method="berkowitz"))


def _label(word: Word) -> str:
    """Human-readable label such as ``[h1,[h1,h2]]``."""
    if isinstance(word, tuple):
        return f"[{_label(word[0])},{_label(word[1])}]"
    return f"h{word + 1}"


def bracket_table(
    fields: Sequence[sp.Matrix], x: Sequence[sp.Symbol], depth: int
) -> list[tuple[Word, str, sp.Matrix]]:
    """Table of Hall words, their labels and their values.

    Parameters
    ----------
    fields : sequence of sympy.Matrix
        The generating vector fields (labelled ``h1, h2, ...``).
    x : sequence of sympy.Symbol
        State coordinates.
    depth : int
        Maximal bracket length.

    Returns
    -------
    list of tuple
        ``(word, label, vector)`` for every Hall word up to ``depth``, e.g.
        ``((0, 1), "[h1,h2]", Matrix(...))``.

    Raises
    ------
    ValueError
        If any argument is malformed.
    """
    syms = _check_symbols(x)
    flds = _check_fields(fields, len(syms))
    depth = _check_positive_int(depth, "depth")
    cache: dict[Word, sp.Matrix] = {}
    return [
        (w, _label(w), _evaluate(w, flds, syms, cache))
        for w in hall_basis(len(flds), depth)
    ]
