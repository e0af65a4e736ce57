"""Trigonometric polynomials as Laurent polynomials in z = e^(i a): exact, canonical and fast.

The fields of the snake and of the trailer are polynomials in the sines and cosines of their
angles (the snake's after clearing its one denominator D). Written in z_a = e^(i a) and
y_a = 1/z_a, every such polynomial has one normal form (no monomial holds both z_a and y_a), so
two trigonometric expressions are equal exactly when their normal forms are; d/da is the
derivation i (z_a d/dz_a - y_a d/dy_a). Brackets and determinants run in a sparse polynomial ring
(sympy.polys.rings over the Gaussian rationals), orders of magnitude faster than on expressions.

A field with components P / D^k (k >= 0, one fixed denominator D) is the pair (numerators, k)
(:class:`FieldAlgebra`); derivatives keep that form, so a bracket of fields with denominator D has
a known power of D below it.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp
from sympy.polys.domains import QQ_I
from sympy.polys.rings import PolyElement, ring

I_UNIT = QQ_I(0, 1)


class TrigRing:
    """Polynomials in the state coordinates (angles through z, y) and the parameters."""

    def __init__(self, coords: Sequence[sp.Symbol], angles: Sequence[sp.Symbol], params: Sequence[sp.Symbol]):
        self.coords = tuple(coords)
        self.angles = tuple(a for a in coords if a in set(angles))
        self.plain = tuple(c for c in coords if c not in set(self.angles)) + tuple(params)
        self._zsym = {a: sp.Symbol(f"z_{a}") for a in self.angles}
        self._ysym = {a: sp.Symbol(f"y_{a}") for a in self.angles}
        self.R, *gens = ring([*self._zsym.values(), *self._ysym.values(), *self.plain], QQ_I)
        k = len(self.angles)
        self.z = dict(zip(self.angles, gens[:k], strict=True))
        self.y = dict(zip(self.angles, gens[k:2 * k], strict=True))
        self.gen = dict(zip(self.plain, gens[2 * k:], strict=True))
        self._pairs = [(gens.index(self.z[a]), gens.index(self.y[a])) for a in self.angles]

    def normal(self, p: PolyElement) -> PolyElement:
        """The normal form: z_a y_a = 1 cancelled in every monomial."""
        out = self.R.zero
        for mono, coeff in p.terms():
            m = list(mono)
            for iz, iy in self._pairs:
                c = min(m[iz], m[iy])
                m[iz] -= c
                m[iy] -= c
            out += self.R({tuple(m): coeff})
        return out

    def from_expr(self, expr) -> PolyElement:
        """A polynomial expression in sin, cos of the angles (of integer combinations) and the rest."""
        e = sp.expand(sp.expand_trig(sp.sympify(expr)))
        rep = {}
        for a in self.angles:
            z, y = self._zsym[a], self._ysym[a]
            rep[sp.sin(a)] = (z - y) / (2 * sp.I)
            rep[sp.cos(a)] = (z + y) / 2
            rep[sp.tan(a)] = sp.nan  # a tangent is not a polynomial: refused below
        e = sp.expand(e.xreplace(rep))
        if e.has(sp.nan) or any(e.has(a) for a in self.angles):
            raise ValueError(f"not a trigonometric polynomial in {self.angles}: {expr}")
        return self.normal(self.R.from_expr(e))

    def diff(self, p: PolyElement, coord: sp.Symbol) -> PolyElement:
        """d p / d coord (an angle through z, y; a plain coordinate directly)."""
        if coord in self.z:
            z, y = self.z[coord], self.y[coord]
            return self.normal((z * p.diff(z) - y * p.diff(y)) * self.R(I_UNIT))
        if coord in self.gen:
            return p.diff(self.gen[coord])
        raise ValueError(f"{coord} is not a coordinate of the ring")

    def to_expr(self, p: PolyElement) -> sp.Expr:
        """Back to a real trigonometric expression: conjugate monomials pair into cos and sin of
        integer combinations of the angles (exact; the imaginary part must vanish)."""
        p = self.normal(p)
        k = len(self.angles)
        terms = {}
        for mono, coeff in p.terms():
            freq = tuple(mono[i] - mono[i + k] for i in range(k))
            rest = mono[2 * k:]
            terms[(freq, rest)] = terms.get((freq, rest), QQ_I(0)) + coeff
        out = sp.Integer(0)
        for (freq, rest), coeff in terms.items():
            arg = sum((f * a for f, a in zip(freq, self.angles, strict=True)), sp.Integer(0))
            c = sp.Rational(coeff.x.numerator, coeff.x.denominator) + sp.I * sp.Rational(coeff.y.numerator,
                                                                                       coeff.y.denominator)
            mono = sp.Mul(*[s**e for s, e in zip(self.plain, rest, strict=True)])
            out += mono * c * (sp.cos(arg) + sp.I * sp.sin(arg))
        out = sp.expand(out)
        real, imag = (sp.expand(part) for part in out.as_real_imag())
        if imag != 0:
            raise ValueError("not a real trigonometric polynomial")
        return real

    def exquo(self, p: PolyElement, d: PolyElement) -> PolyElement | None:
        """p / d when d divides p in the Laurent ring, else None."""
        if d == 0:
            raise ValueError("division by zero")
        try:
            shift_p, P = self._to_poly(p)
            shift_d, Dp = self._to_poly(d)
            Q = P.exquo(Dp)
        except Exception:  # ExactQuotientFailed
            return None
        return self._from_poly(Q, [a - b for a, b in zip(shift_p, shift_d, strict=True)])

    def _to_poly(self, p: PolyElement) -> tuple[list[int], PolyElement]:
        """(shift, P): p = P(z) * prod z_a^(-shift_a), P with y_a replaced by 1/z_a and no negative powers."""
        p = self.normal(p)
        shift = [max([m[iy] for m in p.monoms()] or [0]) for _, iy in self._pairs]
        out = self.R.zero
        for mono, coeff in p.terms():
            m = list(mono)
            for (iz, iy), s in zip(self._pairs, shift, strict=True):
                m[iz] = m[iz] - m[iy] + s
                m[iy] = 0
            out += self.R({tuple(m): coeff})
        return shift, out

    def _from_poly(self, P: PolyElement, shift: Sequence[int]) -> PolyElement:
        out = self.R.zero
        for mono, coeff in P.terms():
            m = list(mono)
            for (iz, iy), s in zip(self._pairs, shift, strict=True):
                e = m[iz] - s
                m[iz], m[iy] = (e, 0) if e >= 0 else (0, -e)
            out += self.R({tuple(m): coeff})
        return out


class FieldAlgebra:
    """Vector fields whose components are P / D^k, and their brackets [f, g] = Dg f - Df g."""

    def __init__(self, tr: TrigRing, den: PolyElement | None = None):
        self.tr = tr
        self.den = den if den is not None else tr.R.one

    def field(self, comps: Sequence, power: int = 0) -> tuple[list[PolyElement], int]:
        """A field from expressions (numerators over den^power)."""
        return [self.tr.from_expr(c) for c in comps], power

    def _d(self, v: tuple[list[PolyElement], int], coord) -> tuple[list[PolyElement], int]:
        nums, k = v
        dD = self.tr.diff(self.den, coord)
        return [self.tr.diff(p, coord) * self.den - k * p * dD for p in nums], k + 1

    def bracket(self, f, g):
        """[f, g] over den^(kf + kg + 1)."""
        (fn, kf), (gn, kg) = f, g
        n = len(fn)
        out = [self.tr.R.zero] * n
        for m, coord in enumerate(self.tr.coords):
            dg, _ = self._d(g, coord)
            df, _ = self._d(f, coord)
            for j in range(n):
                out[j] += dg[j] * fn[m] - df[j] * gn[m]
        return [self.tr.normal(p) for p in out], kf + kg + 1

    def to_exprs(self, v, den_expr) -> list[sp.Expr]:
        nums, k = v
        return [self.tr.to_expr(p) / den_expr**k for p in nums]


__all__ = ["FieldAlgebra", "TrigRing"]
