"""Dispatch: one function per subcommand, calling the library and the renderers."""

from __future__ import annotations

import json
import math
import sys

from crosschain import Design, simulate, steer
from crosschain.cli._args import UsageError
from crosschain.cli._output import write_series
from crosschain.cli._render import (
    events_text,
    plan_series,
    print_json,
    steer_json,
    steer_text,
    system_plan_series,
    system_steer_json,
    system_steer_text,
    timeline_json,
    timeline_text,
    trajectory_json,
    trajectory_series,
)
from crosschain.montecarlo import state_t_max
from crosschain.paper import paper_figures, paper_run, paper_timeline
from crosschain.systems import RollingSphere


def cmd_paper(args) -> int:
    traj = paper_run(method=args.method, dt=args.dt)
    timeline = paper_timeline(traj)
    figures = [] if args.no_plots else paper_figures(traj, args.out)
    if args.json:
        print_json(timeline_json(traj, timeline, figures))
    else:
        print(timeline_text(traj, timeline, args.dt))
        if figures:
            print("\nfigures: " + ", ".join(str(p) for p in figures))
    return 0 if traj.reached else 1


def cmd_simulate(args) -> int:
    # the reach time grows linearly with the homogeneous size of x0: so does the default limit
    t_max = state_t_max(args.x0, args.method) if args.t_max is None else args.t_max
    if args.tuned:  # tuning is a study above simulate: it chooses the design, simulate runs it
        from crosschain.tuning import tune

        design = tune(args.x0, method=args.method, dt=args.dt, t_max=t_max, objective=args.tuned,
                      unit_input=args.unit_input).design
    else:  # theta None: (34) at x0
        design = Design(alpha=args.alpha, gamma=args.gamma, theta=0.0 if args.no_prerotate else None,
                        direction=args.direction, d2_point=args.d2_point, unit_input=args.unit_input)
    traj = simulate(args.x0, design=design, method=args.method, dt=args.dt, t_max=t_max, tol=args.tol)
    written = {}
    if args.plot:
        from crosschain.plots import summary_figure

        written["plot"] = summary_figure(traj, args.plot)
    if args.out:
        written["out"] = write_series(args.out, *trajectory_series(traj))
    if args.json:
        out = trajectory_json(traj)
        out["t_max"] = t_max
        print_json(out | {k: str(v) for k, v in written.items()})
    else:
        print(events_text(traj, args.dt, t_max))
        for what, path in written.items():
            print(f"{'figure' if what == 'plot' else 'trajectory'}: {path}")
    return 0 if traj.reached else 1


def cmd_montecarlo(args) -> int:
    fixed = {"--n": args.n, "--seed": args.seed, "--box": args.box, "--alpha": args.alpha,
             "--gamma": args.gamma, "--method": args.method, "--direction": args.direction,
             "--d2-point": args.d2_point, "--dt": args.dt, "--unit-input": args.unit_input or None}
    if args.suite is not None:
        given = [k for k, v in fixed.items() if v is not None]
        if given:
            raise UsageError(f"--suite runs fixed configurations; it does not take {', '.join(given)}")
    from crosschain.montecarlo import report_text, run_montecarlo, run_suite

    progress = not args.json and sys.stderr.isatty()
    if args.suite is not None:
        reports = list(run_suite(args.suite, args.jobs, progress, scheduler=args.scheduler))
    else:
        design = Design(alpha=1.0 if args.alpha is None else args.alpha,
                        gamma=math.pi if args.gamma is None else args.gamma, direction=args.direction or 0,
                        d2_point=args.d2_point or 0, unit_input=args.unit_input)
        reports = [run_montecarlo(
            100 if args.n is None else args.n, 0 if args.seed is None else args.seed,
            1.0 if args.box is None else args.box, design=design,
            method=args.method or "hybrid", jobs=args.jobs, progress=progress,
            dt=1e-3 if args.dt is None else args.dt, scheduler=args.scheduler)]
    if args.json:
        if args.suite is not None:
            print_json({"suite": args.suite, "reports": [r.to_dict() for r in reports]})
        else:
            print_json(reports[0].to_dict())
    else:
        print("\n\n".join(report_text(r) for r in reports))
    return 0 if all(r.success_rate == 1.0 for r in reports) else 1


def cmd_sphere(args) -> int:
    """``crosschain sphere``: 0 reached, 1 not reached (ValueError: bad input, exit 2 in main)."""

    ball = RollingSphere(radius=args.radius)
    result = steer(ball, args.q0, args.target, dt=args.dt, tol=args.tol)
    if args.plot:
        result.plot(path=args.plot)
    if args.gif:
        from crosschain.plots import animate_steer

        animate_steer(result, args.gif)
    if args.out:
        write_series(args.out, *plan_series(result))
    print(json.dumps(steer_json(result), indent=2) if args.json else steer_text(result))
    if args.out and not args.json:
        print(f"plan: {args.out}")
    return 0 if result.reached else 1


def cmd_steer(args) -> int:
    """``crosschain steer``: 0 reached, 1 not reached (ValueError: bad input, exit 2 in main)."""
    from crosschain.systems import MACHINES

    cls = MACHINES[args.system]
    params = dict(args.param)
    known = set(cls().params)
    unknown = sorted(set(params) - known)
    if unknown:
        raise UsageError(f"argument --param: {args.system} has no parameter {unknown[0]!r} "
                         f"(its parameters: {', '.join(sorted(known)) or 'none'})")
    system = cls(**params)
    q0, target = system.state(args.q0, "q0"), system.state(args.target, "q_target")
    result = steer(system, q0, target, dt=args.dt, tol=args.tol)
    if args.plot:
        from crosschain.plots import plot_iterations

        plot_iterations(system, result, path=args.plot)
    if args.gif:
        from crosschain.plots import animate_system

        animate_system(system, result, args.gif)
    if args.out:
        write_series(args.out, *system_plan_series(system, result))
    print(json.dumps(system_steer_json(system, result), indent=2) if args.json else system_steer_text(system, result))
    if args.out and not args.json:
        print(f"plan: {args.out}")
    return 0 if result.reached else 1


COMMANDS = {"paper": cmd_paper, "simulate": cmd_simulate, "montecarlo": cmd_montecarlo, "sphere": cmd_sphere,
            "steer": cmd_steer}

__all__ = ["COMMANDS", "cmd_montecarlo", "cmd_paper", "cmd_simulate", "cmd_sphere", "cmd_steer"]
