"""A tensdrake.control StateSpace as a Drake block: one generic realisation for every linear law.

The laws (IFF, DVF, PPF, the centralised controller) and the filters (force high-pass, stroke-rate
derivative, base filter) are defined once in :mod:`tensdrake.control` as python-control state spaces
with named signals; :func:`linear_block` turns any of them into a Drake ``LinearSystem`` (C++, no Python
callback in the step loop) inside a small Diagram whose input and output ports carry the names given.

Continuous (``time_period`` 0) for a continuous plant and for linearisation; with a discrete plant the
block is sampled at the plant's step with a zero-order hold on its input (``control.sample_system``,
exact for an input held over the step), so the whole station advances by one discrete update per step
instead of integrating continuous states between steps (which would call the cable system several
times per step). ``rate_output``: also the time derivative of the output (C A x + C B u for a law with
D = 0, e.g. the IFF stroke rate; for a sampled block the exact increment over the step / period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LinearSystem, MatrixGain, Multiplexer, PassThrough


@dataclass
class LinearBlock:
    """The Drake system (a Diagram with one input and one or two outputs) and the signal names.

    Args:
        system: the Drake Diagram.
        input_labels: the law's input signal names.
        output_labels: its output signal names.
        num_states: its state count.
        time_period: s, its sampling period (0: continuous).
    """
    system: object
    input_labels: list[str]
    output_labels: list[str]
    num_states: int
    time_period: float

    @property
    def input_port(self):
        """The block's input port."""
        return self.system.get_input_port(0)

    @property
    def output_port(self):
        """The block's output port."""
        return self.system.get_output_port(0)

    @property
    def rate_port(self):
        """The output's rate port (only with ``rate_output``)."""
        return self.system.get_output_port(1)


def _matrices(ss) -> tuple[np.ndarray, ...]:
    if not isinstance(ss, control.StateSpace):
        raise TypeError(f"linear_block: expected a python-control StateSpace (got {type(ss).__name__})")
    return tuple(np.atleast_2d(np.asarray(M, float)) for M in (ss.A, ss.B, ss.C, ss.D))


def linear_block(ss: control.StateSpace, input_name: str, output_name: str, name: str | None = None,
                 time_period: float = 0.0, rate_output: str | None = None) -> LinearBlock:
    """A Drake realisation of ``ss`` with input port ``input_name`` and output port ``output_name``
    (``rate_output``: a second output with the output's rate). ``time_period`` > 0 samples it (ZOH).

    Args:
        ss: the continuous-time StateSpace.
        input_name: the input port's name.
        output_name: the output port's name.
        name: the block's name (None: the StateSpace's).
        time_period: s, the sampling period (0: continuous).
        rate_output: the rate port's name, or None (no rate output; needs states and D = 0).

    Returns:
        The :class:`LinearBlock`.

    Raises:
        TypeError: not a python-control StateSpace.
        ValueError: a negative period, a discrete-time StateSpace, or a rate output it cannot give.
    """
    if not (math.isfinite(time_period) and time_period >= 0):
        raise ValueError(f"linear block {name or ss.name}: time period must be >= 0 (got {time_period})")
    if not ss.isctime(strict=False) and ss.dt not in (None, 0):
        raise ValueError(f"linear block {name or ss.name}: give the continuous-time law (it is sampled here)")
    A, B, C, D = _matrices(ss)
    nx, nu, ny = ss.nstates, ss.ninputs, ss.noutputs
    if rate_output is not None and (np.any(D != 0) or nx == 0):
        raise ValueError(f"linear block {name or ss.name}: a rate output needs states and D = 0 (the "
                         f"rate of a feedthrough is not defined by the state)")
    if time_period > 0 and nx:
        d = control.sample_system(control.ss(A, B, C, D), time_period, method="zoh")
        Ad, Bd = np.asarray(d.A, float), np.asarray(d.B, float)
        Cr, Dr = C @ (Ad - np.eye(nx)) / time_period, C @ Bd / time_period
        A, B = Ad, Bd
    else:
        Cr, Dr = (C @ A, C @ B) if nx else (np.zeros((ny, 0)), np.zeros((ny, nu)))
    shape = lambda M, r, c: M.reshape(r, c)  # noqa: E731  keep empty blocks 2-D
    b = DiagramBuilder()
    if rate_output is None:
        lin = b.AddSystem(LinearSystem(shape(A, nx, nx), shape(B, nx, nu), shape(C, ny, nx), shape(D, ny, nu),
                                       time_period if nx else 0.0))
        lin.set_name(f"{name or ss.name}_lti")
        b.ExportInput(lin.get_input_port(), input_name)
        b.ExportOutput(lin.get_output_port(), output_name)
    else:
        # the state itself out of the LinearSystem (no feedthrough), then y = C x and y_dot = Cr x + Dr u:
        # only the rate port depends on the input directly
        lin = b.AddSystem(LinearSystem(A, B, np.eye(nx), np.zeros((nx, nu)), time_period))
        lin.set_name(f"{name or ss.name}_lti")
        u = b.AddSystem(PassThrough(nu))
        b.ExportInput(u.get_input_port(), input_name)
        b.Connect(u.get_output_port(), lin.get_input_port())
        out = b.AddSystem(MatrixGain(C))
        b.Connect(lin.get_output_port(), out.get_input_port())
        b.ExportOutput(out.get_output_port(), output_name)
        xu = b.AddSystem(Multiplexer([nx, nu]))
        b.Connect(lin.get_output_port(), xu.get_input_port(0))
        b.Connect(u.get_output_port(), xu.get_input_port(1))
        rate = b.AddSystem(MatrixGain(np.hstack([Cr, Dr])))
        b.Connect(xu.get_output_port(), rate.get_input_port())
        b.ExportOutput(rate.get_output_port(), rate_output)
    diagram = b.Build()
    diagram.set_name(name or ss.name)
    return LinearBlock(diagram, list(ss.input_labels), list(ss.output_labels), nx, float(time_period if nx else 0.0))
