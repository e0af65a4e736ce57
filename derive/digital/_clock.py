"""Stage 1 of the digital step: the clock, the actuator and the noise as measured, and the state at the
instant the new input starts."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.digital._base import (
    BIAS_MAX,
    BIAS_SIGNIFICANT,
    GAIN_MAX,
    GAIN_MIN,
    HALF,
    MEM,
    N_FIT,
    N_NOISE,
    PRIOR_WEIGHT,
    SUM_ROUNDING,
    W_PRIOR,
    _clip,
    _is,
    _pw,
    _syms,
    delay,
    dt,
    hold_flow,
    t_in,
    theta_fixed,
    theta_in,
    u_min,
)
from derive.model import X
from derive.transform import Steps

# --- stage 1: the clock, the actuator and the state at the instant the new input starts -----

@dataclass(frozen=True)
class Clock:
    started: sp.Symbol  # 1 after the first sample
    h_prev: sp.Symbol  # the measured hold time of the last sample (dt before the first)
    xp: tuple[sp.Symbol, ...]  # the state when the new input starts: x advanced over the inputs in flight
    theta: sp.Symbol  # the pre-rotation in use
    gain: tuple[sp.Symbol, sp.Symbol]  # the measured actuator: u applied = gain u sent + bias
    bias: tuple[sp.Symbol, sp.Symbol]
    sums: dict  # the least-squares sums behind them, by memory field
    innov: tuple[sp.Symbol, sp.Symbol]  # x1, x2 measured minus predicted from the last sample
    noise: tuple[sp.Symbol, sp.Symbol]  # the innovations' variance and lag-1 covariance
    sigma: sp.Symbol  # the measured noise (standard deviation)


def _actuator_sums(started, h_prev, applied) -> tuple[Steps, tuple, dict]:
    """The sums of the actuator's least squares (see :func:`_actuator_estimate`), one sample more."""
    m = MEM
    on = sp.Eq(started, 1)
    steps: Steps = []
    sums, weights = {}, []
    for i in (1, 2):
        w = sp.Symbol(f"wgt{i}_", real=True)
        a, dx = applied[i - 1], X[i - 1] - m[f"x{i}_prev"]
        steps.append((w, 1 / (a**2 + W_PRIOR**2)))
        for name, inc in (("saa", (a * h_prev) ** 2), ("sa", a * h_prev**2), ("s11", h_prev**2),
                          ("sxa", dx * a * h_prev), ("sx", dx * h_prev), ("sxx", dx**2)):
            sym = sp.Symbol(f"{name}{i}n_", real=True)
            steps.append((sym, _pw((m[f"{name}{i}"] + w * inc, on), (0, True))))
            sums[f"{name}{i}"] = sym
        weights.append(w)
    return steps, tuple(weights), sums


def _actuator_estimate(sums: dict) -> tuple[Steps, dict]:
    """The actuator's gains and biases, measured: over the last sample x1, x2 moved by (g_i a_i + b_i) h
    exactly ((1): x1' = u1, x2' = u2), a the input sent ``delay`` samples before it.

    Weighted least squares over the whole run (an actuator's gain and bias are constants, and the
    small inputs of the last cycles carry too little information to replace what the first cycle
    measured), each sample weighted by 1 / (a^2 + W_PRIOR^2): an untold jitter of the hold time errs
    in proportion to a, so the small inputs say most about b. The prior (g, b) = (1, 0) weighs
    PRIOR_WEIGHT of a sample: it only makes the fit solvable while the inputs have not varied (it
    picks the solution nearest to it along the direction the data do not determine), and its pull
    on what the data do determine stays below their rounding (a prior of half a sample pulled a gain
    of 0.8 to 0.8007 and made up a bias of 8e-6 that the residual, exact on an exact plant, called
    significant). A gain differs from 1, a bias from 0, once it is beyond BIAS_SIGNIFICANT of its
    standard errors (from the fit's weighted residual): under a noise that hides them
    (or an untold jitter, for the bias) they stay at the prior. Solved where a
    phase ends (the lazy block); memory keeps g - 1 and b, so that a zero memory is the prior.
    """
    m = MEM
    prior = PRIOR_WEIGHT * dt**2
    fitted = m["n_samp"] >= N_FIT
    steps: Steps = []
    out = {}
    for i in (1, 2):
        saa, sa, s11, sxa, sx = (sums[f"{n}{i}"] for n in ("saa", "sa", "s11", "sxa", "sx"))  # sxx below
        det, g, b, s2, se, seg, gu, bu = _syms(f"det{i}_ graw{i}_ braw{i}_ s2{i}_ se{i}_ seg{i}_ g{i}h_ b{i}h_")
        steps += [
            (det, (saa + prior) * (s11 + prior) - sa**2),
            (g, ((sxa + prior) * (s11 + prior) - sa * sx) / det),
            (b, ((saa + prior) * sx - sa * (sxa + prior)) / det),
            # their standard errors, from the weighted residual of the fit (sum w (dx - (g a + b) h)^2)
            # (never below the rounding of the sums it is a difference of: on an exact plant it is zero
            # but for that rounding, and a gain 1 + 1e-15 is no gain error)
            (s2, sp.Max(sums[f"sxx{i}"] - g * sxa - b * sx, SUM_ROUNDING * sums[f"sxx{i}"])
             / sp.Max(m["n_samp"] - 2, 1)),
            (se, sp.sqrt(s2 * (saa + prior) / det)),
            (seg, sp.sqrt(s2 * (s11 + prior) / det)),
            # a fit through N_FIT - 1 samples or fewer has too few residual degrees of freedom to say
            # what is significant (through 2 it is exact whatever the noise): the prior until then
            (gu, _pw((_clip(g, GAIN_MIN, GAIN_MAX), (sp.Abs(g - 1) > BIAS_SIGNIFICANT * seg) & fitted), (1, True))),
            # a bias below half the input quantum is what the quantized actuator can neither express
            # nor be told from its rounding (a deterministic error the standard errors do not see)
            (bu, _pw((_clip(b, -BIAS_MAX, BIAS_MAX), (sp.Abs(b) > sp.Max(BIAS_SIGNIFICANT * se, u_min / 2)) & fitted),
                     (0, True))),
        ]
        out[f"dg{i}"], out[f"b{i}"] = gu - 1, bu
    return steps, out


def _noise(started, h_prev, applied, gain, bias) -> tuple[Steps, tuple, tuple, sp.Symbol, dict]:
    """The measurement noise, measured: x1 and x2 follow x_k = x_{k-1} + (g a + b) h exactly, so the
    innovations e_k = n_k - n_{k-1} + w_k of white noise n and a white disturbance w (untold jitter)
    have c0 = E[e_k^2] = 2 sigma^2 + E[w^2] and c1 = E[e_k e_{k-1}] = -sigma^2, while gain, bias, lag
    and delay errors correlate positively: sigma^2 = 2 max(0, -c1 - c0/4) is sigma^2 for noise alone
    and 0 where the disturbance dominates (its sample c1 is ~c0/sqrt(n))."""
    m = MEM
    on = sp.Eq(started, 1)
    innov = _syms("e1n_ e2n_")
    c0, c1, sig_hat = _syms("nc0_ nc1_ sighat_")
    lam = 1 - sp.Rational(1, N_NOISE)
    steps: Steps = [(innov[i], _pw((X[i] - m[f"x{i + 1}_prev"] - (gain[i] * applied[i] + bias[i]) * h_prev, on),
                                   (0, True))) for i in range(2)]
    # the samples behind the actuator's fit (its residual's degrees of freedom)
    n_samp = sp.Symbol("nsamp_", real=True)
    steps.append((n_samp, _pw((m["n_samp"] + 1, on), (0, True))))
    steps += [(c0, _pw((lam * m["noise_c0"] + (1 - lam) * (innov[0] ** 2 + innov[1] ** 2) / 2, on), (0, True))),
              (c1, _pw((lam * m["noise_c1"] + (1 - lam) * (innov[0] * m["e1_prev"] + innov[1] * m["e2_prev"]) / 2,
                        on), (0, True))),
              (sig_hat, sp.sqrt(2 * sp.Max(0, -c1 - c0 / 4)))]
    return steps, innov, (c0, c1), sig_hat, {"n_samp": n_samp}


def _clock() -> tuple[Steps, Clock]:
    started, h_prev, th = _syms("started_b_ hprev_ th_")
    ya, xp, applied = _syms("ya1:6"), _syms("xp1:6"), _syms("ap1:3")
    m = MEM
    steps: Steps = [
        (started, _pw((1, _is(m["started"])), (0, True))),
        # the time stamps measure the hold of the last sample; a non-increasing one counts as dt
        (h_prev, _pw((t_in - m["t_prev"], sp.Eq(started, 1) & (t_in > m["t_prev"])), (dt, True))),
    ]
    # the input held over the last sample: the one sent `delay` samples before it
    steps += [(applied[i], _pw((m[f"q3_u{i + 1}"], delay > sp.Rational(3, 2)), (m[f"q2_u{i + 1}"], delay > HALF),
                               (m[f"q1_u{i + 1}"], True))) for i in range(2)]
    act_steps, _, sums = _actuator_sums(started, h_prev, applied)
    # the actuator as measured at the last phase end (memory holds g - 1 and b: zeros are the prior)
    gain = (1 + m["dg1"], 1 + m["dg2"])
    bias = (m["b1"], m["b2"])
    noise_steps, innov, noise, sig_hat, noise_sums = _noise(started, h_prev, applied, gain, bias)
    sums = {**sums, **noise_sums}
    steps += act_steps + noise_steps
    # delay samples: the inputs sent at the last `delay` samples are applied before the new one,
    # for dt each (the later hold times are not known yet), the oldest first, by the measured actuator
    older = hold_flow(X, [gain[i] * m[f"q2_u{i + 1}"] + bias[i] for i in range(2)], dt)
    steps += [(ya[i], _pw((older[i], delay > sp.Rational(3, 2)), (X[i], True))) for i in range(5)]
    newer = hold_flow(ya, [gain[i] * m[f"q1_u{i + 1}"] + bias[i] for i in range(2)], dt)
    steps += [(xp[i], _pw((newer[i], delay > HALF), (ya[i], True))) for i in range(5)]
    # (34) at the first sample unless theta is given; 0 where x1 = x2 = 0
    steps.append((th, _pw((m["theta"], sp.Eq(started, 1)), (theta_in, _is(theta_fixed)),
                          (sp.atan2(xp[1], xp[0]), (xp[0] ** 2 + xp[1] ** 2) > 0), (0, True))))
    return steps, Clock(started, h_prev, xp, th, gain, bias, sums, innov, noise, sig_hat)
