"""The digital controller as a python-control system (optional extra ``crosschain[control]``).

``as_nlsys(ctrl)`` wraps a controller with memory (``crosschain.DigitalController``) as a
discrete-time ``control.NonlinearIOSystem``: inputs the measured state x (5), outputs the
held input u (2), states the controller's memory, ``dt = ctrl.dt``. A zero memory means "not started":
the controller starts at the first sample it sees, as ``ctrl(x)`` does, so the closed loop's
initial state is ``X0=[x0, ctrl.memory]`` (the plant's state, then the fresh memory).

python-control evaluates a system's output function several times per sample (the
interconnection resolves its signals by iteration, starting from zero inputs) and its
update function separately, so both are built on the controller's pure step
``ctrl.step(memory, x) -> (u, memory_next)``, which changes nothing in ``ctrl``.
python-control is imported only here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["as_nlsys"]

STATE_INPUTS = tuple(f"x[{i}]" for i in range(5))
INPUT_OUTPUTS = ("u[0]", "u[1]")


def _import_control():
    try:
        import control
    except ImportError as exc:  # optional dependency
        raise ImportError("as_nlsys needs python-control: pip install 'crosschain[control]'") from exc
    return control


def as_nlsys(ctrl: Any, *, name: str = "ctrl") -> Any:
    """A discrete-time ``control.NonlinearIOSystem`` that runs ``ctrl`` once per sample.

    Parameters
    ----------
    ctrl : DigitalController
        Any controller with ``dt``, ``memory`` (1-D float vector, zeros = not started) and a
        pure ``step(memory, x) -> (u, memory_next)`` (either law: the paper's or the unit-input
        one, ``DigitalController(dt, unit_input=True)``).
    name : str
        System name in python-control (signals are ``x[0]..x[4]`` in, ``u[0], u[1]`` out,
        states ``memory[i]``).

    Returns
    -------
    control.NonlinearIOSystem
        ``dt = ctrl.dt``; 5 inputs, 2 outputs, ``len(ctrl.memory)`` states. Its update and
        output functions do not touch ``ctrl``: the memory lives in the system's state.

    Raises
    ------
    ImportError
        Without python-control (``pip install 'crosschain[control]'``).
    ValueError
        If ``ctrl`` lacks ``dt``, ``memory`` or ``step``, or ``name`` is not a non-empty str.

    Examples
    --------
    >>> import numpy as np, control, crosschain
    >>> dt = 1e-2
    >>> ctrl = crosschain.DigitalController(dt)
    >>> def zoh(t, x, u, params):  # exact sample map of (1): the flow under constant u is affine in t
    ...     return x + dt * crosschain.f(x, u)
    >>> plant = control.nlsys(zoh, None, inputs=["u[0]", "u[1]"], outputs=[f"x[{i}]" for i in range(5)],
    ...                       states=5, dt=dt, name="plant")
    >>> cl = control.interconnect([plant, ctrl.as_nlsys()], inplist=[], outlist=[f"x[{i}]" for i in range(5)])
    >>> T = np.arange(1001) * dt
    >>> # the closed loop's state: the plant's, then the controller's memory (zeros: not started)
    >>> resp = control.input_output_response(cl, T, 0, X0=[crosschain.PAPER_X0, ctrl.memory])
    >>> bool(np.max(np.abs(resp.outputs[:, -1])) <= 1e-6)
    True
    """
    for attr in ("dt", "memory", "step"):
        if not hasattr(ctrl, attr):
            raise ValueError(f"ctrl: has no {attr!r} (expected a DigitalController)")
    if not isinstance(name, str) or not name:
        raise ValueError(f"name: expected a non-empty str, got {name!r}")
    ct = _import_control()
    step = ctrl.step
    n_mem = int(np.asarray(ctrl.memory).size)
    last: dict[str, Any] = {"key": None, "value": None}

    def stepped(m, x):
        # python-control asks for the output (several times) and the update at the same
        # (memory, x): evaluate the step once per distinct pair. Its clock is the fixed dt of a
        # discrete system, which is the controller's own without time stamps (and ctrl's delay, lag
        # and u_min come with ctrl.step)
        m = np.asarray(m, dtype=float)
        x = np.asarray(x, dtype=float)
        key = (m.tobytes(), x.tobytes())
        if last["key"] != key:
            u, m_next = step(m.copy(), x.copy())
            last["key"], last["value"] = key, (np.asarray(u, dtype=float), np.asarray(m_next, dtype=float))
        return last["value"]

    def updfcn(t, m, x, params):
        return stepped(m, x)[1].copy()

    def outfcn(t, m, x, params):
        return stepped(m, x)[0].copy()

    return ct.nlsys(updfcn, outfcn, inputs=list(STATE_INPUTS), outputs=list(INPUT_OUTPUTS),
                    states=[f"memory[{i}]" for i in range(n_mem)], dt=float(ctrl.dt), name=name)
