"""Monte-Carlo check of the switched feedback: does every initial state reach the origin?

N initial states are drawn uniformly from the box [-B, B]^5 with
``numpy.random.default_rng(seed)`` (all of them up front, so the result does
not depend on the number of worker processes) and each is simulated in closed
loop. A run *succeeds* by one criterion for every method (``_criteria``): with
s = max_i |x0_i|, ``max_i |x_final_i| <= min(1e-6 max(1, s)^3, 1e-3 s)``. It asks the
run to end 1000 times closer to the origin than it started (a state that did not move
never passes) and allows the rounding of the loops, which grows like s^3 as x4, x5 do.
The runner passes that tolerance to ``simulate(tol=...)``, so a run succeeds exactly when
it is ``reached``; an exception is a failure with its reason.

``t_max``: the hybrid simulator is event driven, so a generous limit costs
nothing unless the law stalls (the simulator then stops by itself); the
default is ``1e4 (1 + s_B)`` with s_B = max(B, B^(1/3)) the homogeneous size of
the box corner. The reach time of the law grows like ``2 pi + c(alpha) s``
(docs/montecarlo.md), orders of magnitude below it. The sampled simulator pays
for every sample, so its default is ``100 (1 + s_B)``.

Modules: ``_criteria`` (the success criterion), ``_report`` (results and their text), ``_batch`` (one
run, a batch), ``_runner`` (many runs, locally), ``_distributed`` (streamed chunks, Dask), ``_suites``
(the fixed suites and the special states).
"""

from crosschain.montecarlo._batch import run_one
from crosschain.montecarlo._criteria import ABS_TOL, REL_TOL, default_t_max, final_tolerance, state_t_max, succeeded
from crosschain.montecarlo._distributed import stream_chunks
from crosschain.montecarlo._report import MonteCarloReport, RunResult, report_text, rerun_command, summarize
from crosschain.montecarlo._runner import draw_states, run_montecarlo
from crosschain.montecarlo._suites import SpecialResult, run_special, run_suite, special_states

__all__ = ["ABS_TOL", "REL_TOL", "MonteCarloReport", "RunResult", "SpecialResult", "default_t_max", "draw_states",
           "final_tolerance", "report_text", "rerun_command", "run_montecarlo", "run_one", "run_special", "run_suite",
           "special_states", "state_t_max", "stream_chunks", "succeeded", "summarize"]
