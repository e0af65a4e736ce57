"""Parsing: the argument types of every subcommand, the argparse parser of ``crosschain``, one-line usage errors.

Each argument type raises argparse.ArgumentTypeError; argparse prefixes the argument's name and
crosschain.cli.main prints the one line on stderr with exit status 2. Defaults and choices are read
from the library (the signatures of simulate and steer, the tuning objectives), not typed again.
"""

from __future__ import annotations

import argparse
import difflib
import inspect
import math
import re
from collections.abc import Callable

from crosschain import __version__, steer
from crosschain._core.validate import gamma_index
from crosschain._sim.simulate import METHODS, REACH_TOL
from crosschain.cli._output import FORMATS
from crosschain.tuning import OBJECTIVES

PROG = "crosschain"
MAX_N = 1_000_000  # largest --n of one montecarlo run: its states and results are held in memory
MAX_JOBS = 256  # largest --jobs: one process each
_CHOICE = re.compile(r"invalid choice: '(?P<got>[^']*)' \(choose from (?P<options>.*)\)")


# ---------------------------------------------------------------- argument types


def finite_float(text: str) -> float:
    """A finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def integer(text: str) -> int:
    """An integer, written as one (no '2.5', no '1e3')."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def positive_int(text: str) -> int:
    """An integer > 0."""
    value = integer(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def nonnegative_int(text: str) -> int:
    """An integer >= 0."""
    value = integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def vector(n: int, names: str = "") -> Callable[[str], tuple[float, ...]]:
    """The type of an argument of n comma-separated finite numbers (names, e.g. 'x,y,qw', in the message)."""
    what = f"{n} comma-separated numbers" + (f" {names}" if names else "")

    def parse(text: str) -> tuple[float, ...]:
        parts = [p.strip() for p in text.split(",")]
        if len(parts) != n:
            raise argparse.ArgumentTypeError(f"expected {what}, got {len(parts)}: {text!r}")
        values = []
        for p in parts:
            try:
                v = float(p)
            except ValueError:
                raise argparse.ArgumentTypeError(f"{p!r} is not a number") from None
            if not math.isfinite(v):
                raise argparse.ArgumentTypeError(f"contains NaN or infinity: {text!r}")
            values.append(v)
        return tuple(values)

    parse.__name__ = f"vector{n}"
    return parse


# ---------------------------------------------------------------- parser


class UsageError(Exception):
    """Bad command-line input: reported on one line, exit status 2."""


def suggestion(word: str, options) -> str:
    """'; did you mean X?' for the option closest to word (difflib), or '' when none is close."""
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f"; did you mean {close[0]}?" if close else ""


class _Parser(argparse.ArgumentParser):
    """argparse without the usage block: every error is one line, raised to main()."""

    def error(self, message: str):  # type: ignore[override]
        m = _CHOICE.search(message)
        if m:  # a typo'd subcommand or choice: name the nearest one
            options = re.findall(r"'([^']*)'", m.group("options"))
            message += suggestion(m.group("got"), options)
        raise UsageError(message)


def check_unknown(parser: argparse.ArgumentParser, command: str | None, extra: list[str]) -> None:
    """Raise UsageError for arguments no parser took, with the nearest option of the subcommand."""
    if not extra:
        return
    sub = _subparsers(parser).get(command, parser)
    options = [o for action in sub._actions for o in action.option_strings if o.startswith("--")]
    message = f"unrecognized arguments: {' '.join(extra)}"
    for word in extra:
        if word.startswith("-"):
            hint = suggestion(word.split("=", 1)[0], options)
            if hint:
                message += hint
                break
    raise UsageError(message)


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


# ---------------------------------------------------------------- argument types


def _count(text: str) -> int:
    """An integer in [1, MAX_N]."""
    value = positive_int(text)
    if value > MAX_N:
        raise argparse.ArgumentTypeError(f"must be <= {MAX_N:,} states per run (they are held in memory), "
                                         f"got {value:,}; split a larger study into runs with different --seed")
    return value


def _jobs(text: str) -> int:
    """An integer in [1, MAX_JOBS]."""
    value = positive_int(text)
    if value > MAX_JOBS:
        raise argparse.ArgumentTypeError(f"must be <= {MAX_JOBS} worker processes, got {value}")
    return value


def _gamma(text: str) -> float:
    """'0' or 'pi' (or a number equal to one of them)."""
    try:
        gi = gamma_index(text)
    except ValueError:
        try:
            gi = gamma_index(float(text))
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be 0 or pi, got {text!r}") from None
    return (0.0, math.pi)[gi]


_state = vector(5)  # x0 of (1)


def out_file(text: str) -> str:
    """A file name ending in .csv, .json or .npz (the format of --out)."""
    if not text.lower().endswith(FORMATS):
        raise argparse.ArgumentTypeError(f"the file must end in {', '.join(FORMATS)}, got {text!r}")
    return text


def _plan_sign(text: str) -> int:
    """-1, 0 or 1."""
    if text.strip() not in ("-1", "0", "1", "+1"):
        raise argparse.ArgumentTypeError(f"must be -1, 0 or 1, got {text!r}")
    return int(text)


# ---------------------------------------------------------------- parser


def _add_method(p: argparse.ArgumentParser, default: str | None = "hybrid") -> None:
    p.add_argument("--method", choices=METHODS, default=default,
                   help="event-driven exact phases (hybrid) or a zero-order hold (sampled); default hybrid")


def _add_plan(p: argparse.ArgumentParser, default: int | None = 0) -> None:
    p.add_argument("--direction", type=_plan_sign, default=default, metavar="{-1,0,1}",
                   help="travel to the far end of D1 at psi = direction * pi; 0 (default): the law's cost decides")
    p.add_argument("--d2-point", type=_plan_sign, default=default, metavar="{-1,0,1}",
                   help="steer z2 at psi = d2_point * pi/2 only; 0 (default): the nearer point of D2")


def _add_unit_input(p: argparse.ArgumentParser) -> None:
    p.add_argument("--unit-input", action="store_true",
                   help="the unit-input law u = K(x) / ||K(x)|| (Design.unit_input): the paper's path at "
                   "||u|| = 1 throughout (simulate: hybrid or sampled; montecarlo: hybrid)")


IDENTITY = "0,0,1,0,0,0"
_sphere_state = vector(6, "x,y,qw,qx,qy,qz")  # contact point and unit quaternion


def _add_sphere(subparsers) -> argparse.ArgumentParser:
    """The ``sphere`` subcommand: steer the rolling sphere from --q0 to --target."""
    p = subparsers.add_parser(
        "sphere", help="steer the rolling sphere (position and orientation) through the normal form (1)",
        description="Iterative steering of a sphere rolling without slipping or spinning: the error in the "
        "coordinates of (1) of its nilpotent approximation, steered by the switched law, applied exactly, "
        "repeated until under --tol. State: x,y,qw,qx,qy,qz (contact point, unit quaternion body -> space).")
    p.add_argument("--q0", type=_sphere_state, required=True, metavar="X,Y,QW,QX,QY,QZ", help="initial state")
    p.add_argument("--target", type=_sphere_state, default=_sphere_state(IDENTITY), metavar="X,Y,QW,QX,QY,QZ",
                   help=f"target state (default {IDENTITY}: identity at the origin)")
    p.add_argument("--radius", type=finite_float, default=1.0, help="radius rho > 0 (default 1)")
    _add_plan_options(p, tol="position / rho and angle tolerance", json="a JSON summary instead of the table",
                      plot="path, inputs and error against iteration", gif="the ball rolling")
    _add_plant_options(p)
    return p


def _add_plan_options(p: argparse.ArgumentParser, *, tol: str, json: str, plot: str, gif: str) -> None:
    """--dt, --tol (defaults read from crosschain.steer), --json, --out, --plot, --gif of a steering subcommand."""
    defaults = {k: v.default for k, v in inspect.signature(steer).parameters.items()}
    p.add_argument("--dt", type=finite_float, default=defaults["dt"], help="hold length of the law's inputs on the "
                   f"unit-size error (default {defaults['dt']:g})")
    p.add_argument("--tol", type=finite_float, default=defaults["tol"], help=f"{tol} (default {defaults['tol']:g})")
    p.add_argument("--json", action="store_true", help=f"print {json}")
    p.add_argument("--out", type=out_file, metavar="FILE", help="write the plan: t, u (held on [t[k], t[k+1])) "
                   "and q at t, as .csv, .json or .npz")
    p.add_argument("--plot", metavar="FILE", help=f"write {plot} (PNG)")
    p.add_argument("--gif", metavar="FILE", help=f"write an animation of {gif} (GIF)")


def _add_plant_options(p: argparse.ArgumentParser) -> None:
    """--plant, --segments, --noise, --seed: the open-loop plan, or the feedback against the MuJoCo ball-plate."""
    p.add_argument("--plant", choices=("kinematic", "mujoco"), default="kinematic",
                   help="kinematic: the open-loop plan on the exact model (default); mujoco (the sphere only): "
                   "crosschain.Steering against the MuJoCo ball-plate (needs crosschain[physics]), re-planned at "
                   "each segment's end")
    p.add_argument("--segments", type=positive_int, default=40, help="mujoco: most segments (default 40)")
    p.add_argument("--noise", type=finite_float, default=0.0,
                   help="mujoco: measurement noise std (position / rho and rad; default 0)")
    p.add_argument("--seed", type=int, default=0, help="mujoco: seed of the measurement noise (default 0)")


def numbers(text: str) -> tuple[float, ...]:
    """Comma-separated finite numbers, any count (the system checks the count: ValueError naming the option)."""
    return vector(len(text.split(",")))(text)


def parameter(text: str) -> tuple[str, float]:
    """NAME=VALUE, a system's parameter."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip().isidentifier():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE (e.g. h0=0.4), got {text!r}")
    return name.strip(), finite_float(value)


def _add_steer(subparsers) -> argparse.ArgumentParser:
    """The ``steer`` subcommand: any built-in system from --q0 to --target."""
    from crosschain.systems import MACHINES

    names = ", ".join(f"{k} ({','.join(cls().state_names)})" for k, cls in MACHINES.items())
    p = subparsers.add_parser(
        "steer", help="steer a machine of Fig. 1 (sphere, snake, trailer, body, monge) from --q0 to --target",
        description="Iterative steering through the normal form (1) of any built-in (2, 3, 5) system. States: "
        + names + ".")
    p.add_argument("--system", required=True, choices=tuple(MACHINES), help="which machine")
    p.add_argument("--q0", type=numbers, required=True, metavar="Q", help="initial state, comma-separated")
    p.add_argument("--target", type=numbers, required=True, metavar="Q", help="target state, comma-separated")
    p.add_argument("--param", type=parameter, action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter of the system (repeatable), e.g. --param h0=0.4; the others keep their defaults")
    _add_plan_options(p, tol="reached means system.distance(q, target) <= tol",
                      json="a JSON summary (with the plan t, u) instead of text",
                      plot="the error per iteration on a log scale", gif="the machine following the plan")
    _add_plant_options(p)
    return p


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of the ``crosschain`` command."""
    parser = _Parser(prog=PROG, description="Finite-time switched feedback for the cross-chained system "
                     "(Ishikawa & Astolfi), derived and checked against the paper.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="{paper,simulate,montecarlo,sphere,steer}")
    sub.required = True

    p = sub.add_parser("paper", help="reproduce Section IV: timeline versus the paper, Figs. 6-9",
                       description="Simulate x(0) of (51) with alpha = 1, gamma = pi (pre-rotation on), "
                       "print each event beside the paper's time with the cause of the difference, "
                       "and write Figs. 6-9, the time responses and the figure-8 loops as PNG and an "
                       "animation of the run as GIF.")
    p.add_argument("--out", default="out", metavar="DIR", help="directory of the figures (default out/)")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead of the table")
    p.add_argument("--no-plots", action="store_true", help="do not write the figures")
    _add_method(p)
    p.add_argument("--dt", type=positive_float, default=1e-3,
                   help="sampling period (sampled) or output resolution (hybrid) [s]; default 1e-3")

    p = sub.add_parser("simulate", help="simulate the closed loop from any state",
                       description="Simulate (1) under the switched feedback from --x0 and print its events.")
    p.add_argument("--x0", type=_state, required=True, metavar="A,B,C,D,E",
                   help="initial state of (1), five comma-separated numbers")
    p.add_argument("--alpha", type=positive_float, default=1.0, help="aspect ratio of the loop (14); default 1")
    p.add_argument("--gamma", type=_gamma, default=math.pi, metavar="{0,pi}",
                   help="final reference of phi (43); default pi")
    _add_method(p)
    p.add_argument("--dt", type=positive_float, default=1e-3, help="sampling period / output resolution [s]")
    p.add_argument("--t-max", type=positive_float, default=None,
                   help="time limit [s]; default: 1e4 (hybrid) or 100 (sampled) times 1 + the homogeneous size "
                   "of --x0 (crosschain.montecarlo.state_t_max; the reach time grows linearly with that size)")
    p.add_argument("--tol", type=positive_float, default=REACH_TOL,
                   help=f"reached means max|x_i| <= tol at the end; default {REACH_TOL:g}")
    p.add_argument("--no-prerotate", action="store_true", help="skip the pre-rotation (34)")
    _add_plan(p)
    _add_unit_input(p)
    p.add_argument("--tuned", nargs="?", const="time", default=None, choices=OBJECTIVES,
                   help="search alpha, gamma, theta and the plan for the shortest reach time from --x0, "
                   "raw (time, the default) or at peak input norm 1 (normalized) "
                   "(ignores --alpha, --gamma, --direction, --d2-point, --no-prerotate; with --unit-input it "
                   "searches the unit-input law)")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead of the table")
    p.add_argument("--out", type=out_file, metavar="FILE", help="write the trajectory: t, x, u (applied from "
                   "t on) and mode at every output sample, as .csv, .json or .npz")
    p.add_argument("--plot", metavar="FILE", help="write a 2x2 summary figure to FILE")

    p = sub.add_parser("montecarlo", help="random initial states: does every run reach the origin?",
                       description="Monte-Carlo check of finite-time convergence. Exit status 0 when every "
                       "run reaches the origin, 1 otherwise.")
    p.add_argument("--n", type=_count, default=None, metavar="N",
                   help=f"number of initial states, 1 to {MAX_N:,} (default 100)")
    p.add_argument("--seed", type=nonnegative_int, default=None, help="seed of numpy.random.default_rng (default 0)")
    p.add_argument("--box", type=positive_float, default=None, metavar="B",
                   help="the states are drawn uniformly from the box [-B, B]^5 (default B = 1)")
    p.add_argument("--alpha", type=positive_float, default=None, help="aspect ratio of the loop; default 1")
    p.add_argument("--gamma", type=_gamma, default=None, metavar="{0,pi}", help="final reference of phi; default pi")
    _add_method(p, default=None)
    p.add_argument("--dt", type=positive_float, default=None,
                   help="sampling period of --method sampled / output resolution of hybrid [s]; default 1e-3")
    _add_plan(p, default=None)
    _add_unit_input(p)
    p.add_argument("--jobs", type=_jobs, default=1, help=f"worker processes, 1 to {MAX_JOBS} (default 1)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on the Dask scheduler at ADDRESS (crosschain[dask]); the same report as locally")
    p.add_argument("--json", action="store_true", help="print the report(s) as JSON")
    p.add_argument("--suite", choices=("small", "full"), help="run a fixed suite of configurations instead")
    _add_sphere(sub)
    _add_steer(sub)
    return parser


_VALUED = ("--x0", "--alpha", "--box", "--dt", "--t-max", "--tol", "--gamma", "--seed", "--n", "--jobs", "--direction",
           "--d2-point", "--q0", "--target")


def fix_negative_values(argv: list[str]) -> list[str]:
    """Join ``--x0 -1.5,...`` into ``--x0=-1.5,...``: argparse would read the value as an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in _VALUED and i + 1 < len(argv) and argv[i + 1].startswith("-") \
                and argv[i + 1][1:2] not in ("", "-") and not argv[i + 1][1:2].isalpha():
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def parse(argv: list[str]) -> argparse.Namespace:
    """The parsed command line; UsageError (one line, with the nearest option on a typo) otherwise."""
    parser = build_parser()
    args, extra = parser.parse_known_args(fix_negative_values(argv))
    check_unknown(parser, args.command, extra)
    return args


__all__ = ["MAX_JOBS", "MAX_N", "PROG", "UsageError", "build_parser", "fix_negative_values", "out_file", "parse",
           "suggestion"]
