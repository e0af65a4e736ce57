"""Every public function of crosschain rejects bad input with a ValueError naming the argument.

The table is built per argument kind: arrays of states/inputs, real scalars,
alpha, gamma, method, dt and t_max. Each row calls one public callable of
``crosschain.__all__`` with one argument replaced by a bad value and the
others valid, and asserts that the message names that argument.
``Trajectory`` and ``LawOutput`` are result containers (dataclasses the
library fills, no validation by design); the remaining names are constants.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import crosschain
from crosschain.systems import RollingSphere

X0 = list(crosschain.PAPER_X0)
XI0 = [1.0, 0.2, -0.5, 0.1, -0.3]
K = crosschain.SwitchedFeedback(alpha=1.0, gamma=math.pi)
XB = np.tile(X0, (3, 1))  # a batch of three states


@functools.cache
def cfeedback():
    """The compiled feedback (gcc, cached by source digest), built on first use."""
    return crosschain.CFeedback(gamma=math.pi)


# each public callable: a function of keyword arguments and the valid arguments
CALLS = {
    "f": (lambda x, u: crosschain.f(x, u), {"x": X0, "u": [1.0, 0.5]}),
    "brackets": (lambda x: crosschain.brackets(x), {"x": X0}),
    "flow_constant_input": (lambda x, u, t: crosschain.flow_constant_input(x, u, t),
                            {"x": X0, "u": [1.0, 0.5], "t": 0.1}),
    "to_xi": (lambda x, alpha, gamma: crosschain.to_xi(x, alpha, gamma), {"x": X0, "alpha": 1.0, "gamma": math.pi}),
    "to_x": (lambda xi, alpha, gamma: crosschain.to_x(xi, alpha, gamma), {"xi": XI0, "alpha": 1.0, "gamma": 0.0}),
    "jacobian": (lambda xi, alpha, gamma: crosschain.jacobian(xi, alpha, gamma),
                 {"xi": XI0, "alpha": 1.0, "gamma": 0.0}),
    "xi_dot": (lambda xi, mu, alpha, gamma: crosschain.xi_dot(xi, mu, alpha, gamma),
               {"xi": XI0, "mu": [1.0, 0.0], "alpha": 1.0, "gamma": math.pi}),
    "mu_to_u": (lambda xi, mu, alpha: crosschain.mu_to_u(xi, mu, alpha), {"xi": XI0, "mu": [1.0, 0.0], "alpha": 1.0}),
    "rotate": (lambda x, theta: crosschain.rotate(x, theta), {"x": X0, "theta": 0.3}),
    "prerotation_angle": (lambda x0: crosschain.prerotation_angle(x0), {"x0": X0}),
    # t_max small: the valid call is cheap; the bad argument is rejected before any simulation
    "simulate": (lambda x0, alpha, gamma, method, dt, t_max, direction, d2_point, tol: crosschain.simulate(
        x0, alpha=alpha, gamma=gamma, method=method, dt=dt, t_max=t_max, direction=direction, d2_point=d2_point,
        tol=tol, dense=False),
        {"x0": X0, "alpha": 1.0, "gamma": math.pi, "method": "hybrid", "dt": 1e-3, "t_max": 0.01,
         "direction": 0, "d2_point": 0, "tol": 1e-6}),
    "SwitchedFeedback": (lambda alpha, gamma, theta, tol, scale, direction, d2_point: crosschain.SwitchedFeedback(
        alpha=alpha, gamma=gamma, theta=theta, tol=tol, scale=scale, direction=direction, d2_point=d2_point),
        {"alpha": 1.0, "gamma": 0.0, "theta": 0.0, "tol": 1e-9, "scale": 1.0, "direction": 1, "d2_point": -1}),
    "SwitchedFeedback.for_initial_state": (
        lambda x0, alpha, gamma, direction, d2_point: crosschain.SwitchedFeedback.for_initial_state(
            x0, alpha=alpha, gamma=gamma, direction=direction, d2_point=d2_point),
        {"x0": X0, "alpha": 1.0, "gamma": math.pi, "direction": 0, "d2_point": 1}),
    "SwitchedFeedback.__call__": (lambda x: K(x), {"x": X0}),
    "Design": (lambda alpha, gamma, theta, direction, d2_point: crosschain.Design(
        alpha=alpha, gamma=gamma, theta=theta, direction=direction, d2_point=d2_point),
        {"alpha": 2.0, "gamma": 0.0, "theta": 0.5, "direction": 1, "d2_point": -1}),
    "Design.for_state": (lambda x0: crosschain.Design().for_state(x0), {"x0": X0}),
    "Gamma.of": (lambda gamma: crosschain.Gamma.of(gamma), {"gamma": "pi"}),
    "SwitchedFeedback.law": (lambda x: K.law(x), {"x": X0}),
    "SwitchedFeedback.case": (lambda x: K.case(x), {"x": X0}),
    "SwitchedFeedback.with_eps": (lambda eps_phi, eps_r, eps_z: K.with_eps(eps_phi, eps_r, eps_z),
                                  {"eps_phi": 1e-9, "eps_r": 1e-9, "eps_z": 1e-9}),
    "CFeedback": (lambda gamma, alpha, theta, tol, scale, direction, d2_point: crosschain.CFeedback(
        gamma=gamma, alpha=alpha, theta=theta, tol=tol, scale=scale, direction=direction, d2_point=d2_point),
        {"gamma": 0.0, "alpha": 1.0, "theta": 0.0, "tol": 1e-9, "scale": 1.0, "direction": -1, "d2_point": 0}),
    "CFeedback.__call__": (lambda x: cfeedback()(x), {"x": X0}),
    "CFeedback.call_batch": (lambda X: cfeedback().call_batch(X), {"X": XB}),
    "casadi_batch": (lambda name, x, u, parallelization, compiled: crosschain.casadi_batch(
        name, x, u, parallelization=parallelization, compiled=compiled),
        {"name": "crosschain_f", "x": XB, "u": [1.0, 0.5], "parallelization": "serial", "compiled": False}),
    "compile_library": (lambda build_dir: crosschain.compile_library(build_dir), {"build_dir": None}),
    "compiled_function": (lambda name, library: crosschain.compiled_function(name, library),
                          {"name": "crosschain_f", "library": None}),
    "feedback_function": (lambda gamma: crosschain.feedback_function(gamma), {"gamma": math.pi}),
    "load_function": (lambda name: crosschain.load_function(name), {"name": "crosschain_f"}),
    # the rolling sphere: a state one global phase away, so the valid call is cheap
    "steer": (lambda q0, q_target, dt, tol: crosschain.steer(RollingSphere(), q0, q_target, dt=dt, tol=tol),
              {"q0": [1.0, 0.0, 1.0, 0.0, 0.0, 0.0], "q_target": [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], "dt": 1e-2,
               "tol": 1e-8}),
    "plan_next": (lambda q, q_target, dt, tol: crosschain.plan_next(RollingSphere(), q, q_target, dt=dt, tol=tol),
                  {"q": [1.0, 0.0, 1.0, 0.0, 0.0, 0.0], "q_target": [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], "dt": 1e-2,
                   "tol": 1e-8}),
    "DigitalController": (lambda dt, alpha, gamma, tol: crosschain.DigitalController(dt, alpha=alpha, gamma=gamma,
                                                                                      tol=tol),
                          {"dt": 1e-2, "alpha": 1.0, "gamma": math.pi, "tol": 1e-6}),
    "switching_events": (lambda x: crosschain.switching_events(K, x), {"x": X0}),
    # t_max small: the valid call is one short solve_ivp phase
    "solve_switched": (lambda x0, t_max, tol, method, rtol, atol: crosschain.solve_switched(
        K, x0, t_max=t_max, tol=tol, method=method, rtol=rtol, atol=atol),
        {"x0": X0, "t_max": 0.01, "tol": 1e-6, "method": "DOP853", "rtol": 1e-9, "atol": 1e-9}),
    "as_nlsys": (lambda ctrl: crosschain.as_nlsys(ctrl), {"ctrl": crosschain.DigitalController(1e-2)}),
    "CDigitalController": (lambda dt, alpha, gamma, tol: crosschain.CDigitalController(dt, alpha=alpha, gamma=gamma,
                                                                                        tol=tol),
                           {"dt": 1e-2, "alpha": 1.0, "gamma": math.pi, "tol": 1e-6}),
    "digital_step_batch": (lambda X, dt, alpha, gamma, tol, theta, direction, d2_point: crosschain.digital_step_batch(
        X, np.zeros((3, len(crosschain.DigitalController(1e-2).memory))), dt=dt, alpha=alpha, gamma=gamma, tol=tol,
        theta=theta, direction=direction, d2_point=d2_point),
        {"X": XB, "dt": 1e-2, "alpha": 1.0, "gamma": math.pi, "tol": 1e-6, "theta": 0.0, "direction": 0,
         "d2_point": 0}),
}
NOT_CALLABLE = {"ALPHA_RANGE", "MODE_NAMES", "PAPER_EVENT_TIMES", "PAPER_X0"}
VOCABULARY = {"Mode"}  # an IntEnum of the generated mode table: Mode(v) is a lookup, tested in test_simulate
CONTAINERS = {"Trajectory", "LawOutput", "SteerResult", "Segment", "SwitchingPhase", "EventSolution"}
LENGTH = {"x": 5, "x0": 5, "xi": 5, "u": 2, "mu": 2, "q0": 6, "q_target": 6, "q": 6}
BATCH = {"X"}  # a batch of states, shape (n, 5) only
SINGLE_ONLY = {"x0", "q0", "q_target"}  # one state, shape (5,) only


def bad_batches() -> list[tuple[str, object]]:
    nan = XB.copy()
    nan[1, 2] = math.nan
    inf = XB.copy()
    inf[2, 4] = -math.inf
    return [("nan", nan), ("inf", inf), ("one state", X0), ("4 columns", XB[:, :4]), ("3-d", XB[None]),
            ("strings", np.full((3, 5), "a")), ("None", None), ("object array", XB.astype(object)),
            ("booleans", np.ones((3, 5), dtype=bool)), ("complex", XB.astype(complex)),
            ("ragged", [X0, X0[:4]])]


BAD_NAME = [("unknown", "crosschain_nope"), ("None", None), ("int", 3), ("list", ["crosschain_f"])]
BAD_PATH = [("int", 123), ("list", ["/tmp"]), ("object", object())]
BAD_FLAG = [("string", "yes"), ("None", None), ("int", 2), ("float", 1.0)]


def bad_arrays(name: str) -> list[tuple[str, object]]:
    if name in BATCH:
        return bad_batches()
    n = LENGTH[name]
    good = [0.5] * n
    rows = [
        ("nan", [math.nan, *good[1:]]),
        ("+inf", [*good[:-1], math.inf]),
        ("-inf", [-math.inf, *good[1:]]),
        ("short", good[:-1]),
        ("long", [*good, 0.5]),
        ("scalar", 0.5),
        ("3-d", np.zeros((2, 2, n))),
        ("string", "1,2,3,4,5"[: 2 * n - 1]),
        ("strings", ["a"] * n),
        ("None", None),
        ("object array", np.array(good, dtype=object)),
        ("booleans", [True] * n),
        ("ragged", [[0.5] * n, [0.5]]),
        ("complex", np.ones(n, dtype=complex)),
    ]
    if name in SINGLE_ONLY:
        rows.append(("batch", np.zeros((2, n))))
    return rows


BAD_REAL = [("nan", math.nan), ("+inf", math.inf), ("-inf", -math.inf), ("string", "1.0"), ("None", None),
            ("boolean", True), ("list", [1.0]), ("array", np.array([1.0])), ("object", object()),
            ("complex", 1j)]
BAD_POSITIVE = [*BAD_REAL, ("zero", 0.0), ("negative", -1.0)]
# alpha: also outside the supported range ALPHA_RANGE = [0.01, 50], where the law is tested
BAD_ALPHA = [*BAD_POSITIVE, ("huge", 1e300), ("denormal", 5e-324), ("above the range", 51.0), ("below", 1e-3)]
# tolerances: also absurdly large (a switching set or a reach tolerance of 1e308 accepts anything)
BAD_TOL = [*BAD_POSITIVE, ("huge", 1e308)]
BAD_GAMMA = [*BAD_REAL, ("one", 1.0), ("-pi", -math.pi), ("2 pi", 2 * math.pi), ("pi/2", math.pi / 2),
             ("'tau'", "tau")]
BAD_PLAN = [("two", 2), ("-2", -2), ("half", 0.5), ("nan", math.nan), ("inf", math.inf), ("string", "1"),
            ("None", None), ("boolean", True), ("list", [1]), ("complex", 1j)]
BAD_METHOD = [("unknown", "euler"), ("None", None), ("int", 1), ("upper case", "HYBRID")]
KIND = {"alpha": BAD_ALPHA, "dt": [*BAD_POSITIVE, ("tiny", 1e-300)], "t_max": BAD_POSITIVE, "tol": BAD_TOL,
        "scale": [*BAD_POSITIVE, ("huge", 1e300)],  # above 1 + MAX_SIZE: the law cannot steer that size
        "eps_phi": BAD_POSITIVE, "eps_r": BAD_POSITIVE, "eps_z": BAD_POSITIVE,
        "theta": BAD_REAL, "gamma": BAD_GAMMA, "direction": BAD_PLAN, "d2_point": BAD_PLAN, "method": BAD_METHOD,
        "name": BAD_NAME,
        "build_dir": BAD_PATH, "library": BAD_PATH, "compiled": BAD_FLAG,
        "parallelization": [("unknown", "process"), ("None", None), ("int", 1)],
        "rtol": BAD_POSITIVE, "atol": BAD_POSITIVE,
        # a hold time: any finite real (negative flows backwards), or a 1-D array of them
        "t": [*(b for b in BAD_REAL if b[0] not in ("list", "array")), ("2-d", np.zeros((2, 2)))],
        "ctrl": [("object", object()), ("None", None), ("int", 3), ("static law", K)]}


NEW_LIMITS = {"huge", "denormal", "above the range", "below"}


def _cfeedback_takes_design() -> bool:
    import inspect

    return "design" in inspect.signature(crosschain.CFeedback).parameters


CFEEDBACK_TAKES_DESIGN = _cfeedback_takes_design()


def table():
    rows = []
    for fname, (_fn, good) in CALLS.items():
        for arg in good:
            if fname == "casadi_batch" and arg == "x":
                bads = bad_batches()  # x must stay the batched input of the call
            else:
                bads = bad_arrays(arg) if arg in LENGTH or arg in BATCH else KIND[arg]
            for label, value in bads:
                if fname == "casadi_batch" and label == "one state":
                    continue  # a (5,) x is valid there: an input shared by the whole batch
                if fname in ("Design", "digital_step_batch") and arg == "theta" and value is None:
                    continue  # theta None means (34) at the first state
                if fname == "CFeedback" and label in NEW_LIMITS and not CFEEDBACK_TAKES_DESIGN:
                    continue  # the range checks arrive with CFeedback(design=...) (branch r2, INTERFACES.md)
                tid = f"{fname}-{arg}-{label}"
                rows.append(pytest.param(fname, arg, value, id=tid))
    return rows


def test_table_covers_every_public_callable():
    """A new public function must be added to the table (or listed as constant/container)."""
    covered = {name.split(".")[0] for name in CALLS} | NOT_CALLABLE | CONTAINERS | VOCABULARY
    assert set(crosschain.__all__) == covered
    for name in NOT_CALLABLE:
        assert not callable(getattr(crosschain, name))


@pytest.mark.parametrize("fname", sorted(CALLS))
def test_valid_call_works(fname):
    """The baseline of every row: with all arguments valid, the call succeeds."""
    fn, good = CALLS[fname]
    fn(**good)


@pytest.mark.parametrize(("fname", "arg", "value"), table())
def test_rejects_with_named_value_error(fname, arg, value):
    fn, good = CALLS[fname]
    kwargs = dict(good)
    kwargs[arg] = value
    with pytest.raises(ValueError) as err:
        fn(**kwargs)
    assert arg in str(err.value), str(err.value)


@pytest.mark.parametrize("fname", ["to_x", "jacobian", "xi_dot", "mu_to_u"])
def test_negative_r_is_rejected(fname):
    """r >= 0 (the loop size): a negative first component of xi is not a figure-8 coordinate."""
    fn, good = CALLS[fname]
    kwargs = dict(good)
    kwargs["xi"] = [-1.0, 0.0, 0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="xi"):
        fn(**kwargs)


def test_batch_mismatch_names_the_second_argument():
    with pytest.raises(ValueError, match="u"):
        crosschain.f(np.zeros((3, 5)), np.zeros((2, 2)))


@pytest.mark.parametrize(("kw", "value"), [
    ("dense", "x"), ("dense", None), ("max_phases", -1), ("max_phases", 2.7), ("max_phases", "5"),
    ("max_phases", math.nan), ("max_phases", True), ("design", "fast"), ("design", {"alpha": 1.0}),
    ("feedback", 1), ("feedback", crosschain.Design())])
def test_simulate_rejects_bad_flags(kw, value):
    """dense must be a boolean, max_phases a positive integer, design a Design, feedback a SwitchedFeedback."""
    kwargs = {"t_max": 0.01, "dense": False, kw: value}
    with pytest.raises(ValueError, match=kw):
        crosschain.simulate(X0, **kwargs)


def test_huge_integer_alpha_is_a_value_error():
    """An int too large for a float is bad input, not an OverflowError."""
    with pytest.raises(ValueError, match="alpha"):
        crosschain.to_xi(X0, alpha=10**400)


@pytest.mark.parametrize("call", [
    lambda: crosschain.SwitchedFeedback(math.pi),  # positional: it would silently be alpha = pi
    lambda: crosschain.Design(1.0),
    lambda: crosschain.simulate(X0, 1.0),
    lambda: crosschain.SwitchedFeedback.for_initial_state(X0, 1.0),
])
def test_design_parameters_are_keyword_only(call):
    with pytest.raises(TypeError):
        call()


@pytest.mark.parametrize("call", [
    lambda d: crosschain.simulate(X0, design=d, alpha=2.0, t_max=0.01),
    lambda d: crosschain.simulate(X0, design=d, feedback=K, t_max=0.01),
    lambda d: crosschain.SwitchedFeedback(design=d.for_state(X0), gamma=0.0),
    lambda d: crosschain.SwitchedFeedback.for_initial_state(X0, design=d, direction=1),
])
def test_a_design_and_loose_design_keywords_are_exclusive(call):
    """Either one design object or its fields, never both (which would win is not obvious)."""
    with pytest.raises(ValueError, match=r"design|feedback"):
        call(crosschain.Design(alpha=0.5))


@pytest.mark.parametrize("x0", [[1e200] * 5, [-1e8, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1e300]])
def test_simulate_rejects_states_beyond_double_precision(x0):
    """1e200 raised OverflowError; (-1e8, 0, 0, 0, 0) was 'reached' 8.6e8 away: both are rejected now."""
    with pytest.raises(ValueError, match="x0"):
        crosschain.simulate(x0, t_max=0.01)
