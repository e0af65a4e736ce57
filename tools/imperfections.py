"""``make robustness``, the machine's half: the digital controller under each imperfection of a real machine.

For each imperfection (tools/imperfect.py; told ones are passed to the controller: ``delay=``,
``lag=``, ``u_min=``, time stamps) and each dt in DTS, the 14 states of ``imperfect.states()``
((51), 11 seeded states of [-2, 2]^5, two on the switching sets) run on the seeded machine with a
budget of 5 x the nominal reach time (the same state and dt on the perfect loop) + 100 dt. Per row:
runs that reached max|x_i| <= 1e-6, the largest reach time over nominal, the most cycles, the final
error where tol was not reached (the ultimate bound: max|x_i| and |x|_hom when the controller ended),
the largest sup |x|_hom / |x0|_hom, and how the runs ended (the controller's status). Then the
perfect loop's reach time against dt (the reach-time law) and C = Python along one whole run per row.

    python tools/imperfections.py [--quick] [--jobs 2] [--dts 5e-2,1e-2,1e-3] [--doc docs/robustness.md]
                                  [--fig docs/figures/robustness_machine.png] [--json out/robustness_machine.json]

``--quick`` runs dt = 1e-2 on four states (the version of ``make test`` is tests/test_robustness.py).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import sys
from collections import Counter
from dataclasses import asdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import crosschain  # noqa: E402
from tools._pages import write_between  # noqa: E402
from tools.imperfect import Imperfection, run, states  # noqa: E402

DTS = (5e-2, 1e-2, 1e-3)
LAW_DTS = (1e-3, 1e-2, 2e-2, 5e-2, 1e-1, 2e-1)
BUDGET_FACTOR, BUDGET_SAMPLES = 5.0, 100  # t_max = 5 x nominal + 100 dt


def rows(dt: float) -> list[tuple[str, Imperfection, dict]]:
    """(label, machine, controller keywords) of every line of the table."""
    q = 1e-3
    return [
        ("none", Imperfection(), {}),
        ("jitter +-5 % (untold)", Imperfection(jitter=0.05), {}),
        ("jitter +-20 % (time stamps)", Imperfection(jitter=0.2, tell_time=True), {}),
        ("5 % missed samples (time stamps)", Imperfection(missed=0.05, tell_time=True), {}),
        ("delay 1 sample (told)", Imperfection(delay=1, tell_delay=True), {}),
        ("delay 2 samples (told)", Imperfection(delay=2, tell_delay=True), {}),
        ("delay 1 sample (untold)", Imperfection(delay=1), {}),
        ("gains (0.8, 0.8)", Imperfection(gains=(0.8, 0.8)), {}),
        ("gains (1.25, 1.25)", Imperfection(gains=(1.25, 1.25)), {}),
        ("gains (0.9, 1.1)", Imperfection(gains=(0.9, 1.1)), {}),
        ("gains (1.2, 0.85)", Imperfection(gains=(1.2, 0.85)), {}),
        ("gains (0.8, 1.25)", Imperfection(gains=(0.8, 1.25)), {}),
        ("gains (1.25, 0.8)", Imperfection(gains=(1.25, 0.8)), {}),
        ("bias (1e-3, 1e-3)", Imperfection(bias=(1e-3, 1e-3)), {}),
        ("bias (1e-3, -1e-3)", Imperfection(bias=(1e-3, -1e-3)), {}),
        ("quantum 1e-3 (untold)", Imperfection(quantum=q), {}),
        ("quantum 1e-3 (u_min told)", Imperfection(quantum=q), {"u_min": q}),
        ("lag dt/5 (untold)", Imperfection(lag=dt / 5), {}),
        ("lag dt (untold)", Imperfection(lag=dt), {}),
        ("lag dt/5 (told)", Imperfection(lag=dt / 5, tell_lag=True), {}),
        ("lag dt (told)", Imperfection(lag=dt, tell_lag=True), {}),
        ("input limit 1 (u_max told)", Imperfection(limit=1.0), {"u_max": 1.0}),
        ("noise 1e-6 (untold)", Imperfection(noise=1e-6), {}),
        ("noise 1e-4 (untold)", Imperfection(noise=1e-4), {}),
        ("solve_ivp plant", Imperfection(continuous=True), {}),
        ("gains (0.8, 1.25) + bias 1e-3 + jitter 5 %",
         Imperfection(gains=(0.8, 1.25), bias=(1e-3, 1e-3), jitter=0.05), {}),
    ]


def _nominal(job):
    dt, i, x0 = job
    return dt, i, run(x0, Imperfection(), dt=dt, t_max=2000.0).t_end


def _job(job):
    dt, label, imp, kw, i, name, x0, t_nom = job
    t_max = BUDGET_FACTOR * t_nom + BUDGET_SAMPLES * dt
    r = run(x0, imp, dt=dt, t_max=t_max, seed=1000 + i, label=name, **kw)
    d = asdict(r)
    d.pop("trace")
    d.update(row=label, t_nominal=t_nom, t_budget=t_max)
    return d


def sweep(dts, n_box: int = 11, jobs: int = 2) -> list[dict]:
    sts = states(n_box)
    pool = multiprocessing.get_context("spawn").Pool(jobs) if jobs > 1 else None
    mapper = pool.map if pool else map
    jobs_nominal = [(dt, i, x0) for dt in dts for i, (_, x0) in enumerate(sts)]
    nominal = {(dt, i): t for dt, i, t in mapper(_nominal, jobs_nominal)}
    grid = [(dt, label, imp, kw, i, name, x0, nominal[dt, i])
            for dt in dts for label, imp, kw in rows(dt) for i, (name, x0) in enumerate(sts)]
    out = list(mapper(_job, grid))
    if pool:
        pool.close()
    return out


def _law_job(job):
    dt, i, x0 = job
    return dt, i, run(x0, Imperfection(), dt=dt, t_max=4000.0).t_end


def reach_law(n_box: int = 11, jobs: int = 2) -> dict:
    """The perfect loop's reach time against dt on the 14 states, and the event-driven reach time T_hybrid."""
    from tools.digital_study import hybrid_times

    sts = states(n_box)
    th = hybrid_times([x for _, x in sts], alpha=1.0, gamma=math.pi)
    pool = multiprocessing.get_context("spawn").Pool(jobs) if jobs > 1 else None
    res = list((pool.map if pool else map)(_law_job, [(dt, i, x0) for dt in LAW_DTS for i, (_, x0) in enumerate(sts)]))
    if pool:
        pool.close()
    t = {(dt, i): v for dt, i, v in res}
    return {"dts": list(LAW_DTS), "t_hybrid": [float(v) for v in th],
            "t_done": {f"{dt:g}": [t[dt, i] for i in range(len(sts))] for dt in LAW_DTS}}


def law_table(law: dict) -> str:
    """Per dt: the largest (t_done - T_hybrid) / dt over the states, t_done's range, and the law
    t_done <= T_hybrid + a + c dt that holds for every state and dt (a: the excess at the smallest dt)."""
    th = law["t_hybrid"]
    lines = ["| dt | reach time on the perfect loop (min / max over the 14 states) | max (t_done - T_hybrid) / dt |",
             "|---|---|---|"]
    excess = {dt: max(a - b for a, b in zip(law["t_done"][f"{dt:g}"], th, strict=True)) for dt in law["dts"]}
    for dt in law["dts"]:
        td = law["t_done"][f"{dt:g}"]
        lines.append(f"| {dt:g} | {min(td):.2f} / {max(td):.2f} s | {excess[dt] / dt:.0f} |")
    a = math.ceil(10 * max(excess[min(law["dts"])], 0.0)) / 10
    c = math.ceil(max((e - a) / dt for dt, e in excess.items()) / 10) * 10
    lines.append("")
    lines.append(f"Every state is done within T_hybrid + {a:.1f} s + {c:.0f} dt at every dt of the table "
                 f"(a = {a:.1f} s: the residual cycles at the smallest dt).")
    return "\n".join(lines)


class _Twin:
    """The Python controller with the C one beside it on the same measurements (and stamps): the run
    follows Python, and ``err`` is the largest |u_C - u_Python| over the run."""

    def __init__(self, dt, **kw):
        from crosschain._law.cdigital import CDigitalController

        self.py, self.c, self.err = crosschain.DigitalController(dt, **kw), CDigitalController(dt, **kw), 0.0

    def __call__(self, x, t=None):
        u, uc = self.py(x, t=t), self.c(x, t=t)
        self.err = max(self.err, float(abs(u[0] - uc[0])), float(abs(u[1] - uc[1])))
        return u

    def __getattr__(self, name):
        return getattr(self.py, name)


def _c_job(job):
    dt, label, imp, kw, x0, t_max = job
    twins = []

    def make(dt, **k):
        twins.append(_Twin(dt, **k))
        return twins[-1]

    r = run(x0, imp, dt=dt, t_max=t_max, seed=1001, make=make, **kw)
    return {"row": label, "dt": dt, "err": twins[0].err, "samples": r.samples,
            "same_end": twins[0].c.status == twins[0].py.status}


def c_check(dts, jobs: int = 2) -> list[dict]:
    """C = Python along one whole run per row and dt (the first seeded box state, its table budget)."""
    x0 = states(1)[1][1]
    pool = multiprocessing.get_context("spawn").Pool(jobs) if jobs > 1 else None
    t_nom = {dt: run(x0, Imperfection(), dt=dt, t_max=2000.0).t_end for dt in dts}
    grid = [(dt, label, imp, kw, x0, BUDGET_FACTOR * t_nom[dt] + BUDGET_SAMPLES * dt)
            for dt in dts for label, imp, kw in rows(dt)]
    out = list((pool.map if pool else map)(_c_job, grid))
    if pool:
        pool.close()
    return out


def c_table(checks: list[dict]) -> str:
    worst = max(c["err"] for c in checks)
    n = sum(c["samples"] for c in checks)
    ends = all(c["same_end"] for c in checks)
    return (f"C = Python along {len(checks)} whole runs (every row and dt above, from the first seeded box state; "
            f"{n:,} samples): max |u_C - u_Python| = {worst:.1e}"
            f"{', the same final status in every run' if ends else ', the final status differs in some run'}.")


def summarize(runs: list[dict]) -> list[dict]:
    """One line per (imperfection, dt): the worst case over the states."""
    out = []
    for dt in sorted({r["dt"] for r in runs}, reverse=True):
        for label in dict.fromkeys(r["row"] for r in runs):
            sel = [r for r in runs if r["dt"] == dt and r["row"] == label]
            if not sel:
                continue
            done = [r for r in sel if r["reached"]]
            missed = [r for r in sel if not r["reached"]]
            out.append({
                "row": label, "dt": dt, "n": len(sel), "reached": len(done),
                "t_ratio": max((r["t_end"] / r["t_nominal"] for r in done), default=math.nan),
                "cycles": max(r["cycles"] for r in sel),
                "cycles_done": max((r["cycles"] for r in done), default=0),
                "bound_inf": max((r["err"] for r in missed), default=math.nan),
                "bound_hom": max((r["err_hom"] for r in missed), default=math.nan),
                "sup_ratio": max(r["sup_ratio"] for r in sel),
                "ended": dict(Counter(r["status"] for r in sel)),
            })
    return out


STATUS_NAMES = {"0": "running", "1": "reached", "2": "stalled", "3": "diverging", "4": "exhausted", "5": "bounded"}


def table(lines: list[dict]) -> str:
    head = ("| imperfection (controller told) | dt | done to 1e-6 | t / nominal (max) | cycles (max: done / all) "
            "| ultimate max\\|x_i\\| / \\|x\\|hom (worst not done) "
            "| sup \\|x\\|hom / \\|x0\\|hom | how the runs ended |\n"
            "|---|---|---|---|---|---|---|---|")
    out = [head]
    for r in lines:
        ended = ", ".join(f"{STATUS_NAMES.get(k, k)} {v}" for k, v in sorted(r["ended"].items()))
        bound = "-" if math.isnan(r["bound_inf"]) else f"{r['bound_inf']:.1e} / {r['bound_hom']:.1e}"
        t_ratio = "-" if math.isnan(r["t_ratio"]) else f"{r['t_ratio']:.2f}"
        cyc = f"{r.get('cycles_done', '-') if r['reached'] else '-'} / {r['cycles']}"
        out.append(f"| {r['row']} | {r['dt']:g} | {r['reached']}/{r['n']} | {t_ratio} | {cyc} | {bound} "
                   f"| {r['sup_ratio']:.2f} | {ended} |")
    told = [r for r in lines if "untold" not in r["row"]]
    out += ["", f"Over every row: runs done to tol took at most {max(r.get('cycles_done', 0) for r in lines)} cycles, "
            f"every run at most {max(r['cycles'] for r in lines)}; sup |x|_hom / |x0|_hom at most "
            f"{max(r['sup_ratio'] for r in told):.2f} where the controller is told what the machine does "
            f"(or the imperfection is measured), {max(r['sup_ratio'] for r in lines):.2f} over all rows."]
    return "\n".join(out)


def figure(lines: list[dict], path: Path) -> None:
    """Done fraction and ultimate bound per imperfection, one marker per dt (crosschain's style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crosschain._plotting.style import save
    from crosschain.plots import use_style

    use_style()
    labels = list(dict.fromkeys(r["row"] for r in lines))
    y = {lab: i for i, lab in enumerate(labels)}
    fig, ax = plt.subplots(1, 2, figsize=(12, 0.3 * len(labels) + 1.6), sharey=True, layout="constrained")
    for dt, mk in zip(sorted({r["dt"] for r in lines}, reverse=True), "os^", strict=False):
        sel = [r for r in lines if r["dt"] == dt]
        ax[0].plot([r["reached"] / r["n"] for r in sel], [y[r["row"]] for r in sel], mk, ms=5, label=f"dt = {dt:g} s")
        err = [r["bound_inf"] if not math.isnan(r["bound_inf"]) else 1e-6 for r in sel]
        ax[1].semilogx(err, [y[r["row"]] for r in sel], mk, ms=5, label=f"dt = {dt:g} s")
    ax[0].set(xlabel="states done to 1e-6, of 14 [-]", ylabel="imperfection of the machine [-]",
              yticks=range(len(labels)), yticklabels=labels,
              xlim=(-0.05, 1.05), title="done")
    ax[1].axvline(1e-6, color="k", lw=0.8, ls=":", label="tol = 1e-6")
    ax[1].set(xlabel=r"worst final $\max_i |x_i|$ of the runs not done (1e-6 where all are) [-]",
              title="ultimate bound")
    ax[0].invert_yaxis()  # the table's first row on top (the axes share y: once)
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="lower right")
    path.parent.mkdir(parents=True, exist_ok=True)
    save(fig, path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="dt = 1e-2 on (51), three seeded states, no switching sets")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--dts", default=",".join(f"{d:g}" for d in DTS))
    p.add_argument("--doc", type=Path, default=None)
    p.add_argument("--fig", type=Path, default=None)
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--from-json", type=Path, default=None, help="re-tabulate the runs of an earlier --json")
    p.add_argument("--c-only", action="store_true", help="with --from-json: run the C = Python check and add it")
    a = p.parse_args(argv)
    try:
        dts = [float(v) for v in a.dts.split(",")]
    except ValueError:
        print(f"imperfections: --dts must be comma-separated numbers, got {a.dts!r}", file=sys.stderr)
        return 2
    if a.jobs < 1 or not all(0 < d <= 0.2 for d in dts):
        print("imperfections: --jobs must be >= 1 and every dt in (0, 0.2]", file=sys.stderr)
        return 2
    if a.from_json:
        saved = json.loads(a.from_json.read_text())
        runs, law, checks = saved["runs"], saved.get("law"), saved.get("checks")
        if a.c_only:
            checks = c_check(dts, jobs=a.jobs)
            a.from_json.write_text(json.dumps({**saved, "checks": checks}, indent=1))
    else:
        runs = sweep([1e-2] if a.quick else dts, n_box=3 if a.quick else 11, jobs=a.jobs)
        law = None if a.quick else reach_law(jobs=a.jobs)
        checks = None if a.quick else c_check(dts, jobs=a.jobs)
    lines = summarize(runs)
    text = table(lines)
    print(text)
    for part, marker in ((law and law_table(law), "reach-time-law"), (checks and c_table(checks), "c-equals-python")):
        if part:
            print(part)
            if a.doc:
                write_between(a.doc, marker, part)
    if a.doc:
        write_between(a.doc, "machine-table", text)
    if a.fig:
        figure(lines, a.fig)
    if a.json and not a.from_json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"lines": lines, "runs": runs, "law": law, "checks": checks}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
