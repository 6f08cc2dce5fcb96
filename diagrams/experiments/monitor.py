"""The equilibrium monitor next to a station (the LeafSystem is ``tensdrake.systems.monitor``): the largest
kinetic energy of the station's reference motion, and :func:`add_monitor`, which builds the monitor from
the station and wires it to the station's exported ports. The runner (``tensdrake.diagrams.experiments.run``)
adds it and, when it stops a run, keeps the partial time series and marks the results incomplete.
"""

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource

from tensdrake.systems.monitor import EquilibriumMonitor, MonitorConfig


def reference_kinetic_energy(station, duration: float, samples: int = 301) -> float:
    """The largest kinetic energy (J) of the station's reference motion over [0, duration] (0 without one),
    evaluated by the plant at the reference's coordinates and velocities.

    Args:
        station: the station.
        duration: s.
        samples: the number of times evaluated.

    Returns:
        The energy, J.
    """
    ctc = station.ctc
    if ctc is None or getattr(ctc, "reference", None) is None:
        return 0.0
    plant, mp = station.plant, station.model_plant
    ctx = plant.CreateDefaultContext()
    peak = 0.0
    for t in np.linspace(0.0, float(duration), int(samples)):
        q, v, _ = ctc.reference(t)
        mp.set_positions(ctx, q)
        plant.SetVelocities(ctx, mp.v_to_plant(v))
        peak = max(peak, float(plant.EvalKineticEnergy(ctx)))
    return peak


def add_monitor(builder, inner, station, config: MonitorConfig, log_period: float, duration: float):
    """The monitor, wired to the station ``inner`` (its diagram added to ``builder``); None when off.

    Args:
        builder: the builder the station's diagram was added to.
        inner: the station's diagram in ``builder``.
        station: the station.
        config: the monitor's settings.
        log_period: s, the check period when ``config.check_period`` is 0.
        duration: s, the run's length (for the reference's energy).

    Returns:
        The monitor system, or None.
    """
    if not config.enabled:
        return None
    rows = None
    if station.top_platform is not None and station.reference is not None:
        names = station.model_plant.kinematics.q_names
        rows = (names.index(f"{station.model.joint_of(station.top_platform).name}.roll"), len(names))
    energy = reference_kinetic_energy(station, duration) if config.energy_growth > 0 else 0.0
    mon = builder.AddSystem(EquilibriumMonitor(
        station.plant, config, config.check_period or log_period, station.model.name,
        [c.name for c in station.model.cables], energy, rows, tension_only=not station.bilateral,
        loop=np.array(station.loop_cables, int) - 1,
        snaps=[(f.cable - 1, float(f.time)) for f in station.scenario.faults.cable_snaps]))
    mon.set_name("equilibrium_monitor")
    builder.Connect(inner.GetOutputPort("plant.state"), mon.GetInputPort("state"))
    if mon.HasInputPort("pose"):
        builder.Connect(inner.GetOutputPort("platform.pose"), mon.GetInputPort("pose"))
        builder.Connect(inner.GetOutputPort("reference.q"), mon.GetInputPort("reference"))
    if mon.HasInputPort("lengths"):
        n = len(station.model.cables)
        builder.Connect(inner.GetOutputPort("cable.lengths"), mon.GetInputPort("lengths"))
        if inner.HasOutputPort("ctc.rest_lengths"):
            builder.Connect(inner.GetOutputPort("ctc.rest_lengths"), mon.GetInputPort("rest_lengths"))
        else:
            rest = builder.AddSystem(ConstantVectorSource(np.asarray(station.rest_lengths, float).reshape(n)))
            builder.Connect(rest.get_output_port(), mon.GetInputPort("rest_lengths"))
        if inner.HasOutputPort("piezo.strokes") and len(station.loop_cables):
            builder.Connect(inner.GetOutputPort("piezo.strokes"), mon.GetInputPort("strokes"))
        else:
            zero = builder.AddSystem(ConstantVectorSource(np.zeros(mon.GetInputPort("strokes").size())))
            builder.Connect(zero.get_output_port(), mon.GetInputPort("strokes"))
    return mon
