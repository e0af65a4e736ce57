"""Command-line interface: ``crosschain paper | simulate | montecarlo | sphere`` (``--version``).

``paper`` reproduces Section IV (:mod:`crosschain.paper`): it simulates x(0)
of (51) with alpha = 1 and gamma = pi, prints each event of the run beside the
time the paper reports, explains every difference with numbers taken from the
trajectory, and writes Figs. 6-9 with the other figures of crosschain.plots.
``simulate`` does the same for any state (``--out`` writes its trajectory); ``montecarlo`` runs the
randomised check of :mod:`crosschain.montecarlo`; ``sphere`` steers the rolling sphere (``--out``
writes its plan).

The package only parses (``_args``), dispatches (``_commands``), renders (``_render``) and
writes series (``_output``); the computation lives in the library.

Bad input prints one line, ``crosschain: error: <message>``, on stderr and
exits with status 2 (a typo'd option or subcommand names the nearest one). A
run that does not reach the origin exits with 1, and its report names what stopped it.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from crosschain.cli._args import MAX_N, PROG, UsageError, build_parser, parse
from crosschain.cli._commands import COMMANDS


def _fail(message: str, status: int) -> int:
    message = " ".join(str(message).split())  # one line, whatever the exception held
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``crosschain`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 success, 1 a run did not reach the origin (or failed),
        2 bad input (one line on stderr).
    """
    args_in = list(sys.argv[1:] if argv is None else argv)
    try:
        try:
            args = parse(args_in)
        except SystemExit as exc:  # --help, --version: printed by argparse
            return int(exc.code or 0)
        return COMMANDS[args.command](args)
    except UsageError as exc:
        return _fail(str(exc), 2)
    except ValueError as exc:  # the library names the argument and what was wrong
        return _fail(str(exc), 2)
    except MemoryError:  # never a traceback: name what to make smaller
        return _fail("out of memory: ask for less (a smaller --n, a larger --dt or a shorter --t-max)", 2)
    except BrokenPipeError:  # output piped into e.g. head: stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except (RuntimeError, ImportError, OSError) as exc:
        return _fail(str(exc), 1)


__all__ = ["MAX_N", "build_parser", "main"]
