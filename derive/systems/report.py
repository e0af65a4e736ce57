"""The rows of the systems check (derive/systems/check.py), written as generated/systems/SYSTEMS.md and check.json."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import sympy as sp

from derive.codegen.printing import emitter_path, header, write_text
from derive.sphere import quaternion_rhs
from derive.systems import body, quoted, snake, trailer
from derive.systems.check import Row, det_at_points, fields_row, growth_counts, growth_exact, same
from derive.systems.model import hall_frame, kernel_fields


def snake_rows(m) -> list[Row]:
    q = quoted.snake_quoted()
    rows = [fields_row(m, "g1", q), fields_row(m, "g2", q)]
    D = m.notes["D"]
    ok = same(D, q["D"], m.state, m.state[2:])
    rows.append(Row("snake", "D (minor of (x, y, theta) in the wheel constraints)", q["source"], str(q["D"]), str(D),
                    "holds" if ok else "differs", "the denominator of both fields"))
    ok, shown = det_at_points(m, D, q["det"])
    rows.append(Row("snake", "det of the Hall frame", q["source"], str(q["det"]), "; ".join(shown),
                    "holds" if ok else "differs", "exact at 12 random rational points (h0, h1, h2 random too)"))
    x, y, th, q1, q2 = m.state
    for hs in ((0.5, 0.5, 0.5), (0.5, 1.0, 0.8)):
        par = dict(zip(m.param_symbols, hs, strict=True))
        Df = sp.lambdify((q1, q2), D.subs(par))

        def sample(rng, Df=Df):
            while True:
                s = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi, 3)])
                if abs(Df(s[3], s[4])) >= 0.05:
                    return s
        counts = growth_counts(m, par, sample)
        rows.append(Row("snake", f"growth off D = 0, (h0, h1, h2) = {hs}", q["source"], "(2, 3, 5) wherever D != 0",
                        str(counts), "holds" if set(counts) == {(2, 3, 5)} else "differs",
                        "200 random states with |D| >= 0.05"))
    # on D = 0 the joint-rate fields blow up: the frame of another pivot (inputs x_dot, theta_dot) is smooth there
    W = snake.pfaffian()
    f1, f2, minor = kernel_fields(W, m.state, (0, 2), angles=m.state[2:])
    eq = {snake.h0: 1, snake.h1: 1, snake.h2: 1}
    for name, pt in (("straight q1 = q2 = 0", (0, 0)), ("arc q1 = q2 = 0.6", (sp.Rational(3, 5), sp.Rational(3, 5)))):
        point = {x: 0, y: 0, th: 0, q1: pt[0], q2: pt[1]}
        fields = (f1.subs(eq), f2.subs(eq))
        minor_val = minor.subs(eq).subs(point)
        g = growth_exact(fields, m.state, point) if minor_val != 0 else ("minor 0",)
        rows.append(Row("snake", f"growth on D = 0, equal links, {name}", q["source"], "(2, 3, 4, 5)", str(g),
                        "holds" if g == (2, 3, 4, 5) else "differs",
                        "the kernel frame with x_dot, theta_dot as inputs (smooth there), 40-digit ranks"))
    return rows


def trailer_rows(m) -> list[Row]:
    q = quoted.trailer_quoted()
    rows = [fields_row(m, "g1", q), fields_row(m, "g2", q)]
    ok, shown = det_at_points(m, trailer.l1 * trailer.l2, q["det"])
    rows.append(Row("trailer", "det of the Hall frame", q["source"], str(q["det"]), "; ".join(shown),
                    "holds" if ok else "differs", "exact at 12 random rational points (offsets random too)"))
    sig = m.notes["sigma"]
    x1, x2, phi, t1, t2 = m.state
    aligned = all(sig.subs({phi: a, t1: b, t2: c}) == 0 for a, b, c in ((0, 0, 0), (1, 1, 1), (0, sp.pi, 0),
                                                                        (0, 0, sp.pi)))
    rows.append(Row("trailer", "Sigma contains every aligned configuration", q["source"], "b1, b2 in {0, pi}",
                    "Sigma = 0 at b1, b2 in {0, pi} (exact)", "holds" if aligned else "differs"))
    par = m.defaults
    jack = [float(sig.subs(par).subs({phi: 0, t1: -b1, t2: -b1 - b2})) for b1, b2 in ((math.pi / 2, math.pi / 2),
                                                                                     (-math.pi / 2, 0.0))]
    rows.append(Row("trailer", "jackknife angles are regular (defaults)", q["source"], "b1 = +-90 deg not in Sigma",
                    f"Sigma at (90, 90) deg, (-90, 0) deg: {jack[0]:.4g}, {jack[1]:.4g}",
                    "holds" if min(map(abs, jack)) > 0.01 else "differs"))
    at0 = sp.simplify(q["det"].subs(trailer.d0, 0))
    rows.append(Row("trailer", "(2, 3, 5) only if d0 != 0", q["source"], "det = 0 when d0 = 0",
                    f"det at d0 = 0: {at0}", "holds" if at0 == 0 else "differs", "det has the factor d0^2"))
    point = {x1: 0, x2: 0, phi: 0, t1: 0, t2: 0}
    g = growth_exact((m.g1.subs(par), m.g2.subs(par)), m.state, point)
    rows.append(Row("trailer", "growth at the aligned configuration (defaults)", q["source"], "(2, 3, 4, 5)", str(g),
                    "holds" if g == (2, 3, 4, 5) else "differs", "40-digit ranks"))
    for pars in (dict(par), {trailer.d0: 0.1, trailer.l1: 1.0, trailer.d1: 0.1, trailer.l2: 1.0}):
        sf = sp.lambdify(m.state, sig.subs(pars))

        def sample(rng, sf=sf):
            while True:
                b1, b2 = rng.uniform(-math.pi / 3, math.pi / 3, 2)
                ph = rng.uniform(-math.pi, math.pi)
                s = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), ph, ph - b1, ph - b1 - b2])
                if abs(sf(*s)) >= 0.02:
                    return s
        counts = growth_counts(m, pars, sample)
        vals = tuple(float(pars[s]) for s in m.param_symbols)
        rows.append(Row("trailer", f"growth off Sigma, (d0, l1, d1, l2) = {vals}", q["source"], "(2, 3, 5)",
                        str(counts), "holds" if set(counts) == {(2, 3, 5)} else "differs",
                        "200 random states, angles within +-60 deg, |Sigma| >= 0.02"))
    return rows


def body_rows(m) -> list[Row]:
    q = quoted.body_quoted()
    w = m.notes["omega"]
    ok = all(sp.simplify(a - b) == 0 for a, b in zip(w, q["omega"], strict=True))
    rows = [Row("body", "body rate from zero angular momentum", q["source"], _flat(q["omega"]), _flat(w),
                "holds" if ok else "differs", "J omega + I1 b1 u1 + I2 b2 u2 = 0 solved for omega")]
    H = hall_frame(*m.chart_g, m.chart_symbols).subs(dict.fromkeys(m.chart_symbols, 0))
    det = sp.factor(sp.simplify(H.det()))
    rows.append(Row("body", "det of the Hall frame (Gibbs chart, any attitude)", q["source"],
                    "nonzero while the wheel axes are not parallel", str(det),
                    "holds" if det.subs(body.alpha, 0) == 0 and det.subs(body.alpha, sp.pi / 2) != 0 else "differs",
                    "left-invariant fields: the same at every attitude; zero exactly when sin(alpha) = 0"))
    # the ZYX chart of models.md: R = Rz(psi) Ry(th) Rx(ph), body rate omega = E(th, ph) (psi, th, ph)_dot
    psi, th, ph = q["zyx"]
    E = sp.Matrix([[-sp.sin(th), 0, 1], [sp.cos(th) * sp.sin(ph), sp.cos(ph), 0],
                   [sp.cos(th) * sp.cos(ph), -sp.sin(ph), 0]])
    rates = sp.simplify(E.inv() * w.subs(body.alpha, sp.pi / 2))
    ks = [sp.Matrix([*rates.diff(u), 1 if u == body.u1 else 0, 0 if u == body.u1 else 1]) for u in (body.u1, body.u2)]
    ok = all(sp.simplify(a - b) == 0 for k, kq in zip(ks, (q["k1"], q["k2"]), strict=True)
             for a, b in zip(k, kq, strict=True))
    rows.append(Row("body", "fields in ZYX angles (psi, th, ph, r1, r2), b2 = e2", q["source"],
                    f"k1 = {_flat(q['k1'])}, k2 = {_flat(q['k2'])}", f"k1 = {_flat(ks[0])}, k2 = {_flat(ks[1])}",
                    "holds" if ok else "differs", "Euler rates E^-1 omega, E the body-rate matrix of ZYX angles"))
    Hz = hall_frame(ks[0], ks[1], (psi, th, ph, body.r1, body.r2))
    dz = sp.simplify(Hz.det())
    rows.append(Row("body", "det of the Hall frame in ZYX angles", q["source"], str(q["det_zyx"]), str(dz),
                    "holds" if sp.simplify(dz - q["det_zyx"]) == 0 else "differs"))
    return rows + equivalence_rows(m)


def equivalence_rows(m) -> list[Row]:
    """The body onto the sphere by the pipeline of derive/systems/equivalence.py, at the default parameters."""
    from derive.systems.equivalence import find_equivalence

    values = {p.symbol: sp.nsimplify(p.default) if p.symbol != body.alpha else sp.pi / 2 for p in m.params}
    r = find_equivalence(m, values)
    src = "issue 18; models.md §4"
    found = (f"u = M v with M = {r['M'].tolist()}, constant rotation C = {r['C'].tolist()} "
             f"(quaternion {list(r['c'])}): q_sphere = c * conj(q_body), p = M^-1 r")
    ok = r["blocks"] and r["rotation"] and r["translation"] and r["pushes"]
    return [Row("body", "maps onto the rolling sphere (rho = 1) by a linear input change and a constant rotation",
                src, "a linear input change and a constant rotation map it onto the rolling sphere", found,
                "holds" if ok else "differs",
                "found by matching the structure constants of the two Lie algebras at the identity (M, gauge "
                "m12 = 0), L = H_sphere H_body^-1 (its rotation block -C, C in SO(3); translation block M^-1); "
                "the map's push-forward of the body's fields is the sphere's, symbolically; default parameters")]


def monge_rows(m) -> list[Row]:
    q = quoted.monge_quoted()
    rows = [fields_row(m, "g1", q), fields_row(m, "g2", q)]
    det = sp.factor(hall_frame(m.g1, m.g2, m.state).det())
    rows.append(Row("monge", "singular set (det of the Hall frame)", q["source"], "none stated",
                    f"det = {det}: q = -1, where F''(q) = 1 + q = 0", "differs",
                    "the issue names no singular set; Cartan's condition F'' != 0 fails on the plane q = -1"))
    x, y, p, qq, z = m.state
    g = growth_exact((m.g1, m.g2), m.state, {x: 0, y: 0, p: 0, qq: -1, z: 0})
    rows.append(Row("monge", "growth at q = -1", "derived", "-", str(g), "holds" if g == (2, 3, 4, 5) else "differs",
                    "exact"))
    return rows


def sphere_rows() -> list[Row]:
    """The quaternion kinematics from the no-slip, no-spin constraints against derive/sphere.py and models.md."""
    q = quoted.sphere_quoted()
    rho = sp.Symbol("rho", positive=True)
    w = sp.Matrix(sp.symbols("w1:4", real=True))
    u1, u2 = sp.symbols("u1 u2", real=True)
    # the contact point of the ball moves with the centre velocity plus omega x (-rho e3); it must be at rest
    contact = sp.Matrix([u1, u2, 0]) + w.cross(sp.Matrix([0, 0, -rho]))
    sol = sp.solve([*contact[:2], w[2]], list(w), dict=True)[0]
    omega = sp.Matrix([sol[c] for c in w])
    ok_w = sp.simplify(omega - sp.Matrix([-u2, u1, 0]) / rho) == sp.zeros(3, 1)
    f = quaternion_rhs()
    h1, h2 = f.diff(sp.Symbol("u1", real=True)), f.diff(sp.Symbol("u2", real=True))
    ok = all(sp.simplify(a - b) == 0 for a, b in zip([*h1, *h2], [*q["g1"], *q["g2"]], strict=True))
    return [Row("sphere", "angular velocity from no slip, no spin", "derive/sphere.py (as now)",
                "omega = (-u2, u1, 0) / rho", _flat(omega), "holds" if ok_w else "differs"),
            Row("sphere", "quaternion fields h1, h2", q["source"], f"{_flat(q['g1'])}, {_flat(q['g2'])}",
                f"{_flat(h1)}, {_flat(h2)}", "holds" if ok else "differs")]


def _flat(M) -> str:
    return "(" + ", ".join(str(e) for e in M) + ")"


def all_rows(models: dict) -> list[Row]:
    return [*snake_rows(models["snake"]), *trailer_rows(models["trailer"]), *body_rows(models["body"]),
            *monge_rows(models["monge"]), *sphere_rows()]


EMITTER = emitter_path(__name__)


def write(out: Path, rows: list[Row], script: str = EMITTER) -> list[Path]:
    data = [r.as_dict() for r in rows]
    out = out / "systems"
    write_text(out / "check.json", json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    n_diff = sum(r.status == "differs" for r in rows)
    lines = [header(script, "<!--"), "# The machines of Fig. 1: derived against quoted", "",
             f"{len(rows)} checks, {len(rows) - n_diff} hold, {n_diff} differ. Each machine is derived in "
             "derive/systems/ from its own constraints; the quoted forms are those of the issue and of the "
             "literature note (derive/systems/quoted.py). The machine-readable table is `check.json`.", ""]
    for r in rows:
        if r.status == "differs":
            lines += [f"## {r.system}: {r.item}", "", f"- quoted ({r.source}): `{r.quoted}`",
                      f"- derived: `{r.derived}`", f"- why: {r.note}", ""]
    lines += ["## Rows that hold", "", "| system | item | derived | note |", "|---|---|---|---|"]
    for r in rows:
        if r.status == "holds":
            derived = r.derived if len(r.derived) <= 160 else r.derived[:157] + "..."
            lines.append(f"| {r.system} | {r.item} | `{derived}` | {r.note} |")
    write_text(out / "SYSTEMS.md", "\n".join(lines) + "\n")
    return [out / "check.json", out / "SYSTEMS.md"]  # generated/systems/: described by its own manifests


__all__ = ["EMITTER", "all_rows", "write"]
