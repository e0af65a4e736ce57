"""The switched law as a sampled-data hybrid controller with memory, written once.

``step(x, m, t) -> (u, m')`` is built here as one SymPy program (assignments + outputs) on
top of the static law of derive/law.py, and emitted like every other generated function:
NumPy (vectorised over a batch of states), CasADi and C, plus a scalar Python kernel
(math module, lazy conditionals) that DigitalController calls once per sample.

Protocol: the controller is called once per sample with the measured state x and its time
stamp t; the input it returns is applied ``delay`` samples later and held for one sample. The
memory m (MEMORY fields, all zeros = not started) holds the current phase, the inputs in
flight, the pre-rotation theta fixed at the first sample ((34) when not given), the cycle
count and the status.

The program is five stages, each a function below returning its assignments and a small
dataclass of the symbols later stages use:

1. ``_clock``: the hold time of the last sample (time stamps) and the state at the instant
   the new input starts, predicted from x with the exact hold flow of the inputs in flight
   (for a held u the flow of (1) is exactly x + h f(x, u)).
2. the law's coordinates (r, d, phi, z) of that state (derive/law.py).
3. ``_progress``: the phase's remaining time in closed form from the measured state, the
   and whether the phase is over:
   arrived (within its arrival tolerance), out of landing samples, or stopped by a watchdog
   (measured progress below a fraction of the commanded one, a mu1 phase off its set, the
   state out of the cycle's ball). Nothing the memory holds overrides the measured state.
4. ``_decide`` (only where a phase is over): the static law at the measured state with the
   cycle's tolerances and its hysteresis, the next phase, the cycle accounting and the
   status (reached / stalled / diverging / exhausted).
5. ``_act``: the input of the active phase, scaled to land on its set,
   never below the actuator's smallest input, within u_max.

Remaining times (unit inputs; tau < 0 means the set was passed and the input reverses):
  1 d -> 0:      tau = s x2_bar            (u_bar = (0, -s), exact under ZOH)
  2 r -> 0:      tau = s x1_bar            (u_bar = (-s, 0), exact)
  3 z1 far end:  tau = (r* - r)/(C s),     r*^3 = b x4_bar / ((3 pi/2) alpha)
  4 z2 at D2:    tau = -z2 / (g2 s),       g2 = z2_dot/mu1 (derived)
  5 travel:      tau = s (psi_target - psi) / k   (mu1 = 0, mu2 = s k)
  6 exit D:      tau = r_target - cos(gamma_c) x1_bar   (u_bar = (cos gamma_c, 0), exact)
  7 enlarge:     tau = (r_target - r) / |C|
"""

from __future__ import annotations

import sympy as sp

from derive.codegen.spec import Arg, LazySteps, Spec
from derive.digital._act import _act
from derive.digital._base import (
    DIGITAL_CONSTANTS,
    DIGITAL_OUTPUTS,
    DT_MAX,
    LAZY,
    MAX_DELAY,
    MEMORY,
    NM,
    STATUS,
    STATUS_TABLE,
    M,
    delay,
    dt,
    hold_flow,
    lag,
    t_in,
    theta_fixed,
    theta_in,
    tol,
    u_max,
    u_min,
    unit_input,
)
from derive.digital._clock import _actuator_estimate, _clock
from derive.digital._decide import _decide, _law_with_hysteresis, _tolerances
from derive.digital._progress import Coords, _progress, far_end_radius
from derive.dynamics import MuDynamics
from derive.law import LAW_OUTPUTS, d2_point, direction, eps_phi, eps_r, eps_z, law_program, theta
from derive.model import X, alpha, mu1, phi
from derive.transform import Figure8, Inverse, Steps


def _shared_trig(steps: Steps, outputs: list, angles) -> tuple[Steps, list]:
    """cos and sin of each angle computed once, right after it, and used by every later step (each
    step's own CSE would compute them again: ~15 calls a sample of the scalar kernel)."""
    for a in angles:
        k = next(i for i, (s, _) in enumerate(steps) if s == a)
        c, sn = sp.Symbol(f"cos_{a}", real=True), sp.Symbol(f"sin_{a}", real=True)
        sub = {sp.cos(a): c, sp.sin(a): sn}
        steps = [*steps[: k + 1], (c, sp.cos(a)), (sn, sp.sin(a)),
                 *[(s, e.subs(sub)) for s, e in steps[k + 1:]]]
        outputs = [e.subs(sub) for e in outputs]
    return steps, outputs


def digital_program(fig: Figure8, inv: Inverse, dyn: MuDynamics) -> tuple[Steps, list[sp.Expr]]:
    """Assignments and outputs (DIGITAL_OUTPUTS) of one controller step, for fig's gamma."""
    law_steps, law_out = law_program(fig, inv, dyn)
    sym = {str(s): s for s, _ in law_steps}
    clk_steps, clk = _clock()
    # the law at the state the new input starts from, in the pre-rotation of the first sample
    sub = {**dict(zip(X, clk.xp, strict=True)), theta: clk.theta}
    law_steps = [(s, e.subs(sub, simultaneous=True)) for s, e in law_steps]
    law_out = [e.subs(sub, simultaneous=True) for e in law_out]
    i_psi = [str(s) for s, _ in law_steps].index("psi_")  # xb, r, d, phi, z come before psi_
    coords = Coords(tuple(sym[f"xb{k}"] for k in range(1, 6)), sym["r_"], sym["d_"], sym["phi_"], sym["z2_"], sym)
    k4 = sp.Rational(3, 2) * sp.pi * alpha  # |x4 - z1| / r^3 at the far end (derived, see law.py)
    g2_d2 = sp.diff(dyn.xi_dot[4], mu1).subs(phi, fig.gamma_c + sp.pi / 2)  # z2_dot/mu1 at D2
    prog_steps, prog = _progress(clk, coords, fig, k4, g2_d2)
    tol_steps, tols = _tolerances(coords, prog, clk)
    hyst_steps, hyst = _law_with_hysteresis(law_steps[i_psi:], coords, prog, clk, tols)
    lo = dict(zip(LAW_OUTPUTS, [e.subs({eps_phi: tols.phi, eps_r: tols.r, eps_z: tols.z}) for e in law_out],
                  strict=True))
    dec_steps, dec = _decide(coords, prog, clk, lo, tols, hyst, fig, k4, g2_d2)
    est_steps, est = _actuator_estimate(clk.sums)
    act_steps, outputs = _act(coords, prog, clk, dec, fig, dyn, tols, est)
    lazy = tol_steps + hyst_steps + dec_steps + est_steps  # evaluated only where a phase is over
    steps = clk_steps + law_steps[:i_psi] + prog_steps + lazy + act_steps
    steps, outputs = _shared_trig(steps, outputs, (clk.theta, coords.phi))
    names = [str(s) for s, _ in steps]
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:  # one name, two values: the printers would overwrite one with the other
        raise ValueError(f"digital_program: steps assigned twice: {', '.join(clash)}")
    LAZY[fig.gamma_key] = (prog.over, {s for s, _ in lazy})
    return steps, outputs


# --- the generated function's arguments ------------------------------------------------------

def digital_specs(figs, invs, dyns) -> list:
    """The controller step for both gamma: crosschain_digital_step_g0 / _gpi."""
    args = [Arg("x", X, "measured state (x1, ..., x5) of (1)"),
            Arg("m", M, f"controller memory ({', '.join(MEMORY)}); all zeros = not started"),
            Arg("t", (t_in,), "time stamp of the measurement (s); without one, t_prev + dt", vector=False),
            Arg("alpha", (alpha,), "aspect ratio alpha > 0 of the loop (14)", vector=False),
            Arg("dt", (dt,), "sampling period > 0 (u is held for dt)", vector=False),
            Arg("tol", (tol,), "done once max|x_i| <= tol; u = 0 from then on", vector=False),
            Arg("u_max", (u_max,), "|u_i| <= u_max by slowing down; 0: no limit", vector=False),
            Arg("u_min", (u_min,), "the smallest |u_i| the actuator expresses (a quantum); 0: none", vector=False),
            Arg("theta", (theta_in,), "pre-rotation angle, used when theta_fixed = 1", vector=False),
            Arg("theta_fixed", (theta_fixed,), "1: use theta; 0: (34) from the first sample", vector=False),
            Arg("direction", (direction,), "plan input of the law (see crosschain_law_*)", vector=False),
            Arg("d2_point", (d2_point,), "plan input of the law (see crosschain_law_*)", vector=False),
            Arg("delay", (delay,), "samples between the measurement and the start of its input (0, 1, 2)",
                vector=False),
            Arg("lag", (lag,), "time constant of a first-order actuator lag (s) to invert; 0: none", vector=False),
            Arg("unit_input", (unit_input,), "1: the unit-input law u = K/||K|| (samples on the unit clock); "
                "0: the paper's", vector=False)]
    out = []
    for g, k in (("0", "g0"), ("pi", "gpi")):
        steps, outputs = digital_program(figs[g], invs[g], dyns[g])
        out.append(Spec(f"crosschain_digital_step_{k}", args, outputs, (len(outputs),),
                        f"One sample of the digital controller (Section III-D as a sampled-data hybrid "
                        f"controller with memory), gamma = {g}.", "(" + ", ".join(DIGITAL_OUTPUTS) + ")",
                        singular=True, steps=steps, lazy=LazySteps(LAZY[g][0], frozenset(LAZY[g][1]))))
    return out


# --- the steps a plain loop runs: no delay, no lag, no quantum, one law -------------------------

PLAIN = {delay: sp.Integer(0), lag: sp.Integer(0), u_min: sp.Integer(0)}  # the defaults of DigitalController


def plain_spec(spec: Spec, unit: int) -> Spec:
    """spec with delay = lag = u_min = 0 and unit_input = unit substituted (and without those
    arguments): the same program on the path a controller runs when it is told no delay, lag or
    quantum, without the prediction of the inputs in flight, the lag's inversion, the quantizer and
    the other law's steps (46 of the 194 statements a sample for the paper's law). A step that becomes a constant or
    another symbol is substituted into the later ones and dropped. Printed as scalar Python only
    (the C step costs 0.5 us with them all)."""
    sub: dict = {**PLAIN, unit_input: sp.Integer(unit)}
    steps = []
    for s, e in spec.steps:
        e = sp.sympify(e).xreplace(sub)
        if isinstance(e, (sp.Symbol, sp.Number)):
            sub[s] = e
        else:
            steps.append((s, e))
    outputs = [sp.sympify(e).xreplace(sub) for e in spec.outputs]
    args = [a for a in spec.args if a.symbols[0] not in PLAIN and a.symbols[0] != unit_input]
    lazy = None if spec.lazy is None else LazySteps(spec.lazy.flag, spec.lazy.symbols - set(sub))
    law = "the unit-input law" if unit else "the paper's law"
    return Spec(f"{spec.name}_{'plain_unit' if unit else 'plain'}", args, outputs, spec.out_shape,
                f"{spec.summary} No delay, lag or input quantum (delay = lag = u_min = 0), {law}.", spec.out_doc,
                singular=spec.singular, steps=steps, lazy=lazy)


__all__ = [
    "DIGITAL_CONSTANTS",
    "DIGITAL_OUTPUTS",
    "DT_MAX",
    "LAZY",
    "MAX_DELAY",
    "MEMORY",
    "NM",
    "STATUS",
    "STATUS_TABLE",
    "M",
    "digital_program",
    "digital_specs",
    "far_end_radius",
    "hold_flow",
    "plain_spec",
]
