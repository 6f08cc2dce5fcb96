"""The station's scenario: the typed-YAML schema of a closed-loop run, its checks, loading and presets.

Everything a run needs is in a :class:`Scenario` (structure, cable mode, plant step via Drake's
``MultibodyPlantConfig``, integrator via ``SimulatorConfig``, controllers, sensor, piezo, disturbances,
logging, seeds), saved next to the results, so a run is reproduced from its scenario file alone.
:func:`tensdrake.diagrams.station.build_station` turns it into a diagram.
"""

import warnings
from dataclasses import dataclass, field, replace
from importlib.resources import files
from pathlib import Path
from typing import Union

from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load_data, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from tensdrake import catalog, checks, documents
from tensdrake.control import registry
from tensdrake.control.registry import THESIS_IFF_CABLES, CentralLoop, DvfLoop, IffLoop, PpfLoop  # noqa: F401
from tensdrake.errors import ScenarioError, TensdrakeDeprecation, TensdrakeError
from tensdrake.io import atomic_write
from tensdrake.model import ModelError, Tensegrity
from tensdrake.systems import disturbances as dist
from tensdrake.systems.actuators.piezo import PiezoConfig
from tensdrake.systems.controllers.computed_torque import ControllerSettingError, CtcGains
from tensdrake.systems.faults import Faults
from tensdrake.systems.monitor import MonitorConfig
from tensdrake.systems.sensors.force import ForceSensorConfig
from tensdrake.transforms import with_piezo_cables

DISTURBANCES = ("none", "noise", "noise-top", "pulse", "base", "custom")


@dataclass
class CtcConfig:
    """The computed-torque trajectory control (thesis ch. 8.1, Table 14).

    Attributes:
        kp: Proportional gain, 1/s^2 (commanded acceleration per m or rad of error; Table 14: 300).
        ki: Integral gain, 1/s^3 (needs ``sample_period`` > 0).
        kd: Derivative gain, 1/s.
        cables: The driven cables, 1-based ([] = every cable but the loop cables).
        sample_period: s between the law's samples (0 = continuous).
        hold: Between samples, ``rate`` (the spool speed held) or ``value`` (the rest lengths held).
        invert_at: The force law inverted at the ``reference``'s cable lengths or the ``measured`` ones.
        loop_strokes: The vibration loop's strokes ``ignored`` at the reference or ``compensated``.
        replay: Apply the law's rest-length history along the reference, open loop.
        t_min: Least tension of the tension-bounded allocation, N (tension-only cables).
        t_max: Largest tension, N (0 = no upper bound).
        amplitude: Size of the reference motion, x the thesis's.
        drive_loop_cables: Command the loop cables' rest lengths too (their strokes act on top).
    """
    kp: float = 300.0                  # Table 14
    ki: float = 0.0
    kd: float = 0.0
    cables: list[int] = field(default_factory=list)   # driven cables (1-based); [] = all but the loop cables
    sample_period: float = 1e-3        # s; 0 = continuous
    hold: str = "rate"                 # between samples: "rate" (spool speed held) or "value" (rest lengths)
    invert_at: str = "reference"       # force law inverted at the reference's cable lengths, or "measured"
    loop_strokes: str = "ignored"      # at the reference: the loop's strokes ignored or "compensated"
    replay: bool = False               # apply the law's rest-length history along the reference, open loop
    t_min: float = 0.0                 # N, tension-only allocation bounds (bilateral cables ignore them)
    t_max: float = 0.0                 # N, 0 = no upper bound
    amplitude: float = 1.0             # x the thesis's cable-length excursions (the reference's size)
    drive_loop_cables: bool = False    # the loop cables' rest lengths commanded too (strokes act on top)


@dataclass
class FlatLoopConfig:
    """The loop settings of earlier scenario files: one flat mapping for every law, the law named by
    ``Scenario.controller``. Still read, then turned into that law's own settings (:func:`typed_loop`,
    with a note); write ``loop: !IffLoop {...}`` (``!DvfLoop``, ...: ``tensdrake.control.registry``).

    Attributes:
        gains: One gain for every loop, or one per loop, in the unit of the controller's law.
        cables: The loop cables, 1-based.
        normaliser: IFF: ``k_s`` or ``none``.
        convention: IFF: ``dissipative`` or ``thesis``.
        dvf_bandwidth_hz: DVF roll-off, Hz (0 = the law's default).
        ppf_frequency_hz: PPF filter frequency, Hz.
        ppf_damping: PPF filter damping ratio (0 = the law's default).
        gain_matrix: The central law's full gain matrix, m/s, one row per loop ([] = diag(gains)).
    """
    gains: list[float] = field(default_factory=lambda: [70.0])   # in the unit of the controller's law
    cables: list[int] = field(default_factory=lambda: list(THESIS_IFF_CABLES))
    normaliser: str = "k_s"
    convention: str = "dissipative"
    dvf_bandwidth_hz: float = 0.0
    ppf_frequency_hz: float = 15.4
    ppf_damping: float = 0.0
    gain_matrix: list[list[float]] = field(default_factory=list)


def _loop_choice():
    """The scenario's ``loop``: one of the registered laws' settings, tagged in YAML by their class
    (``!IffLoop``); an untagged mapping is the earlier flat form."""
    return Union[(FlatLoopConfig, *registry.config_types())]


MOTIONS = ("thesis", "lengths", "joints", "pose")


@dataclass
class MotionConfig:
    """The reference motion (the CTC tracks it; the plants, modes and tuning along it take their operating
    points on it): each moving quantity x follows the thesis's profile from the structure's home,
    x(t) = x_home + (amplitude / 2) (1 - cos(2 pi (t - start) / period)) for ``cycles`` periods, then holds.

    ``kind``: ``thesis`` (the chapter-8 motion: its cable-length command from the thesis's home, its joint
    excursions from another home; start, period and cycles default to its 0.5 s, 1 s, 1), ``lengths``
    (cable-length space, as the thesis defines its trajectory: ``cables`` and their ``amplitudes``, m;
    as many cables as coordinates, solved by forward kinematics), ``joints`` (``coordinates`` by name, as
    ``tensdrake trajectory`` lists them, and their ``amplitudes``, rad or m) or ``pose`` (``body`` on a
    free joint, default the top platform; ``amplitudes`` [roll, pitch, yaw (rad), x, y, z (m)]: its free
    joint's coordinates are its pose, the exact inverse kinematics; every other coordinate stays).

    Attributes:
        kind: ``thesis``, ``lengths``, ``joints`` or ``pose``: what moves (see above).
        start: s, when the motion starts.
        period: s, the period of the raised cosine.
        cycles: Periods of motion (0 = periodic for ever).
        cables: ``lengths``: the moving cables, 1-based ([] = every cable).
        coordinates: ``joints``: the moving coordinates, by name.
        body: ``pose``: the body on a free joint that moves ("" = the top platform).
        amplitudes: Peak-to-peak excursions, one per cable (m), coordinate (rad or m) or pose entry.
    """
    kind: str = "thesis"
    start: float = 0.5                 # s
    period: float = 1.0                # s
    cycles: float = 1.0                # periods of motion; 0 = periodic for ever
    cables: list[int] = field(default_factory=list)        # lengths: 1-based cable numbers ([] = every cable)
    coordinates: list[str] = field(default_factory=list)   # joints: coordinate names
    body: str = ""                     # pose: "" = the top platform
    amplitudes: list[float] = field(default_factory=list)  # peak-to-peak, one per cable / coordinate / pose entry


@dataclass
class Scenario:
    """Everything a station run needs, saved next to its results (``scenario.yaml``) so that the run is
    reproduced from that file alone. Load one with :func:`load_scenario` (a preset name or a file),
    change settings with :meth:`with_`, build it with :func:`tensdrake.diagrams.station.build_station`
    and run it with :func:`tensdrake.diagrams.experiments.run.run`. Units are SI.

    Attributes:
        structure: Catalog name or tensegrity YAML file of the structure.
        bilateral: True: cables may push (the thesis's model); False: tension-only, slack below zero.
        duration: Simulated time, s.
        controller: ``none``, ``ctc`` (trajectory tracking), ``ctc+iff`` / ``ctc+dvf`` / ``ctc+ppf`` /
            ``ctc+central`` (with a vibration loop), or the loop alone (``iff``, ...) at rest.
        disturbance: The name of the disturbance set (``none``, ``noise``, ``noise-top``, ``pulse``,
            ``base``; ``custom`` when ``top_wrench``/``base_motion`` were set by hand).
        plant: Drake's ``MultibodyPlantConfig``: ``time_step`` s (0 = continuous), output ports.
        simulator: Drake's ``SimulatorConfig``: the integrator of a continuous plant.
        motion: The reference motion the CTC tracks (:class:`MotionConfig`: the thesis's, or one in cable
            lengths, joint coordinates or a platform's pose; s, m, rad).
        ctc: The computed-torque trajectory control (:class:`CtcConfig`: gains, driven cables, sampling).
        loop: The vibration loop: the settings of one loop law of ``tensdrake.control.registry`` (``!IffLoop``,
            ``!DvfLoop``, ...: its gains in the law's own unit, the loop cables, the law's own settings); a
            scenario file that names no loop cables runs the loop on its structure's piezo cables.
        sensor: The force sensors of the loop cables (high-pass corner Hz, range N, noise N rms).
        piezo: The piezo stacks (half stroke range m, 0 = unlimited; bandwidth Hz).
        top_wrench: Forces and torques on the top platform (noise, pulse, sine, chirp; N, N m).
        disturbed_body: The body the top wrench acts on ("" = the platform on a free joint); another
            body's pose and velocity are then logged too (``body.pose``, ``body.velocity``).
        base_motion: Motion of the base platform (noise, sine, chirp; m, rad); none = welded.
        piezo_cables: 1-based cables that carry the piezo stacks ([] = the model's), home tensions kept.
        rest_lengths: Cable rest lengths, m ([] = the model's, else inverse statics at home).
        initial_q: Start coordinates, model order (rad or m; [] = the model configuration).
        initial_v: Start velocities, Drake's order (rad/s or m/s; [] = at rest).
        log_period: Sampling period of the logged time series, s.
        seed: Seed of Drake's random sources (sensor noise, a noisy-sensor fault); the disturbance noises
            carry their own seeds.
        faults: Cable snaps, sensor and piezo faults from given times (``tensdrake.systems.faults``).
        monitor: The loss-of-equilibrium monitor that stops a run which left the reference.
        note: Free text, kept with the scenario.
    """
    structure: str = "manipulator"
    bilateral: bool = True             # cables may push (the thesis's model)
    duration: float = 1.5
    controller: str = "none"
    disturbance: str = "none"
    # live output ports: the plant's outputs are its state's, so the loop's filters read the tensions at the
    # step's start (one plant step of loop delay) and the cables are evaluated once per step, not twice
    plant: MultibodyPlantConfig = field(default_factory=lambda: MultibodyPlantConfig(time_step=1e-4,
                                                                                      use_sampled_output_ports=False))
    simulator: SimulatorConfig = field(default_factory=SimulatorConfig)
    ctc: CtcConfig = field(default_factory=CtcConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)   # the reference the CTC tracks
    loop: _loop_choice() = field(default_factory=IffLoop)   # the loop law's settings: !IffLoop, !DvfLoop, ...
    sensor: ForceSensorConfig = field(default_factory=ForceSensorConfig)
    piezo: PiezoConfig = field(default_factory=PiezoConfig)
    top_wrench: dist.TopWrench = field(default_factory=dist.TopWrench)      # what acts on the top platform
    disturbed_body: str = ""           # the body the top wrench acts on ("" = the platform on a free joint);
                                       # another body's pose and velocity are logged as body.pose, body.velocity
    base_motion: dist.BaseMotion = field(default_factory=dist.BaseMotion)   # moving base if a part is given
    piezo_cables: list[int] = field(default_factory=list)      # [] = the model's piezo stacks, else moved to
                                       # these cables, home tensions kept (tensdrake.transforms.with_piezo_cables)
    rest_lengths: list[float] = field(default_factory=list)     # [] = the model's, else inverse statics
    initial_q: list[float] = field(default_factory=list)        # [] = the model configuration (model order)
    initial_v: list[float] = field(default_factory=list)        # [] = at rest
    log_period: float = 1e-3           # s, the loggers' publish period
    seed: int = 0                      # of Drake's random sources (sensor noise, a noisy-sensor fault); the
                                       # disturbance noises have their own seeds (top_wrench.noise.seed, base_motion.noise.seed)
    faults: Faults = field(default_factory=Faults)                 # tensdrake.systems.faults: snaps, sensor, piezo
    monitor: MonitorConfig = field(default_factory=MonitorConfig)  # loss of equilibrium stops the run
    note: str = ""

    def with_(self, **changes) -> "Scenario":
        """A copy with some settings changed, nested ones by name.

        ``scenario.with_(duration=0.6, loop={"gains": [120]}, ctc={"kp": 500})``: a mapping changes only
        the keys it names (the others keep their values), a list or a number replaces what was there, a
        config object (``ctc=CtcConfig(...)``) replaces its block whole. Ranges are checked when the
        station is built. The command line's ``--set loop.gains=[120]`` is the same change.

        Args:
            **changes: Setting name -> new value, as the keys of a scenario file.

        Returns:
            The changed copy (this scenario is left as it was).

        Raises:
            ScenarioError: A key the schema does not know, or a value of the wrong type, in one line
                naming it (``loop.gains must be a list such as [70.0], got 'seventy'``).
        """
        return changed(self, changes, "Scenario.with_")


def changed(scenario: Scenario, changes: dict, where: str) -> Scenario:
    """``scenario`` with ``changes`` ({key: value}, nested mappings for nested keys) merged in as a
    scenario file's keys are (see :meth:`Scenario.with_`); ``where`` names the source in messages.

    Args:
        scenario: the scenario changed (left as it was).
        changes: key -> value; a config object replaces its block whole.
        where: the source's name in messages (``--set``, ``Scenario.with_``, ...).

    Returns:
        The changed copy.

    Raises:
        ScenarioError: an unknown key or a value of the wrong type, in one line.
    """
    objects = {k: v for k, v in changes.items() if not isinstance(v, (dict, list, str, int, float, bool, type(None)))}
    plain = {k: v for k, v in changes.items() if k not in objects}
    known = documents.fields(Scenario)
    for key in objects:
        if key not in known:
            raise ScenarioError(f"{where}: {key!r} is no setting (the keys are {', '.join(known)})")
    out = replace(scenario, **objects) if objects else scenario
    if not plain:
        return out
    loop = plain.get("loop")
    if isinstance(loop, dict) and "_tag" not in loop and not isinstance(out.loop, FlatLoopConfig):
        # the keys change the scenario's own loop law's settings (untagged would be the earlier flat form)
        plain = dict(plain, loop={"_tag": "!" + type(out.loop).__name__, **loop})
    try:
        plain = documents.check(plain, Scenario, where)
    except documents.DocumentError as e:
        raise ScenarioError(str(e)) from None
    try:
        return yaml_load_typed(schema=Scenario, data=yaml_dump(plain), defaults=out)
    except (RuntimeError, ValueError, TypeError) as e:    # what the check does not foresee
        raise ScenarioError(f"{where}: {str(e).splitlines()[0]}") from None


def assignments(items: list[str], where: str = "--set") -> dict:
    """``["loop.gains=[120]", "ctc.kp=500"]`` as the nested changes ``{"loop": {"gains": [120]}, "ctc":
    {"kp": 500}}`` (each value read as YAML, as in a scenario file) for :func:`changed`.

    Args:
        items: ``KEY=VALUE`` strings, nested keys joined by dots.
        where: the source's name in messages.

    Returns:
        The nested changes.

    Raises:
        ScenarioError: an item that is not ``KEY=VALUE``, a value that is not YAML, or a key set twice.
    """
    out: dict = {}
    for item in items:
        key, eq, text = item.partition("=")
        path = key.strip().split(".")
        if not eq or not all(path):
            raise ScenarioError(f"{where} {item!r}: write KEY=VALUE, e.g. {where} loop.gains=[120] or {where} "
                                f"ctc.kp=500")
        try:
            value = yaml_load_data(f"value: {text}")["value"]
        except Exception:
            raise ScenarioError(f"{where} {item!r}: the value {text!r} is not a YAML value (a number, a word, "
                                f"a list such as [120, 130], a mapping such as {{kp: 500}})") from None
        node = out
        for part in path[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ScenarioError(f"{where} {item!r}: {part!r} was set to a value before, not a block of keys")
        if path[-1] in node:
            raise ScenarioError(f"{where} {key.strip()}: set twice")
        node[path[-1]] = value
    return out


def _follow_registry() -> None:
    # a law registered later (a user's, a test's) is a choice of the schema too: the field's type is what
    # Drake's loader and dumper read, the annotation what the document check reads
    Scenario.__dataclass_fields__["loop"].type = Scenario.__annotations__["loop"] = _loop_choice()


registry.on_change(_follow_registry)


def controllers() -> list[str]:
    """The controller choices: none, ctc, ctc+<law> and <law> for every registered loop law.

    Returns:
        The names.
    """
    return registry.controller_names()


def loop_law(scenario: Scenario) -> registry.LoopLaw:
    """The registry entry of the scenario's loop settings.

    Args:
        scenario: the scenario.

    Returns:
        The :class:`tensdrake.control.registry.LoopLaw`.
    """
    return registry.law_of(typed_loop(scenario).loop)


def with_controller(scenario: Scenario, controller: str) -> Scenario:
    """The scenario with ``controller``; a controller with another loop law gets that law's own default
    settings on the same loop cables (a gain means something else in each law).

    Args:
        scenario: the scenario.
        controller: one of :func:`controllers`.

    Returns:
        The changed copy.
    """
    law = loop_law_name(controller)
    s = typed_loop(scenario)
    if law is not None and registry.law_of(s.loop).name != law:
        s = replace(s, loop=registry.law(law).config(cables=list(s.loop.cables)))
    return replace(s, controller=controller)


def typed_loop(scenario: Scenario) -> Scenario:
    """The scenario with earlier flat loop settings turned into its loop law's own (said once, as a
    deprecation note); a scenario with typed settings as it is.

    Args:
        scenario: the scenario.

    Returns:
        The scenario with typed loop settings.
    """
    flat = scenario.loop
    if not isinstance(flat, FlatLoopConfig):
        return scenario
    name = loop_law_name(scenario.controller) or "iff"
    own = {"iff": dict(normaliser=flat.normaliser, convention=flat.convention),
           "dvf": dict(bandwidth_hz=flat.dvf_bandwidth_hz),
           "ppf": dict(frequency_hz=flat.ppf_frequency_hz, damping=flat.ppf_damping),
           "central": dict(gain_matrix=[list(r) for r in flat.gain_matrix])}.get(name, {})
    law = registry.law(name)
    warnings.warn(f"the flat loop settings are read as the {name} law's ({law.config.__name__}); write them as "
                  f"loop: !{law.config.__name__} {{gains: [...], cables: [...]}} (the flat form will go)",
                  TensdrakeDeprecation, stacklevel=2)
    return replace(scenario, loop=law.config(gains=list(flat.gains), cables=list(flat.cables), **own))


def with_disturbance(scenario: Scenario, name: str, direction=(1.0, 0.0, 0.0)) -> Scenario:
    """The scenario with a named disturbance (thesis ch. 8.3, Table 19; ``tensdrake.systems.disturbances``):
    ``noise`` = band-limited noise on the top wrench and the base motion, ``noise-top`` the wrench alone,
    ``base`` the base motion alone, ``pulse`` the 148 N force pulse along ``direction``, ``none``.

    Args:
        scenario: the scenario.
        name: ``none``, ``noise``, ``noise-top``, ``pulse`` or ``base``.
        direction: the pulse's direction [x, y, z], world frame.

    Returns:
        The changed copy.

    Raises:
        ScenarioError: an unknown name.
    """
    if name not in DISTURBANCES or name == "custom":
        raise ScenarioError(f"disturbance {name!r}: use one of {', '.join(d for d in DISTURBANCES if d != 'custom')}")
    top = dist.TopWrench(noise=dist.thesis_top_noise() if name in ("noise", "noise-top") else None,
                         pulse=dist.thesis_pulse(direction) if name == "pulse" else None)
    base = dist.BaseMotion(noise=dist.thesis_base_noise() if name in ("noise", "base") else None)
    return replace(scenario, disturbance=name, top_wrench=top, base_motion=base)


def with_disturbance_settings(s: Scenario, pulse_amplitude: float | None = None, pulse_start: float | None = None,
                              pulse_duration: float | None = None, pulse_direction=None,
                              noise_rms: float | None = None, noise_start: float | None = None) -> Scenario:
    """``s`` with its top-wrench pulse and noise resized or moved (None: as they are): the pulse's amplitude
    (N), start and duration (s) and direction (a 3-vector, world); the noise's rms per channel (N, N m:
    power = rms^2 x its sample time) and start (s). A setting for a part the scenario has not got is an
    error naming the disturbance that has it.

    Args:
        s: the scenario.
        pulse_amplitude: N, or None.
        pulse_start: s, or None.
        pulse_duration: s, or None.
        pulse_direction: [x, y, z], world frame, or None.
        noise_rms: N (N m on the torques) per channel, or None.
        noise_start: s, or None.

    Returns:
        The changed copy (its disturbance ``custom`` if anything changed).

    Raises:
        ScenarioError: a setting for a part the scenario has not got, or a negative value.
    """
    w = s.top_wrench
    pulse = {"amplitude": pulse_amplitude, "start": pulse_start, "duration": pulse_duration,
             "direction": None if pulse_direction is None else [float(x) for x in pulse_direction]}
    pulse = {k: v for k, v in pulse.items() if v is not None}
    noise = {k: v for k, v in {"rms": noise_rms, "start": noise_start}.items() if v is not None}
    if pulse:
        if w.pulse is None:
            raise ScenarioError(f"the pulse's {', '.join(pulse)}: this run has no pulse (give the pulse "
                                f"disturbance, or a scenario with top_wrench.pulse)")
        w = replace(w, pulse=replace(w.pulse, **pulse))
    if noise:
        if w.noise is None:
            raise ScenarioError(f"the noise's {', '.join(noise)}: this run has no noise on the top platform "
                                f"(give the noise or noise-top disturbance, or a scenario with top_wrench.noise)")
        n = w.noise
        if "rms" in noise:
            rms = _positive(noise["rms"], "noise rms (N)", zero_ok=True)
            n = replace(n, power=[rms ** 2 * n.sample_time] * len(n.power))
        if "start" in noise:
            n = replace(n, start=_positive(noise["start"], "noise start (s)", zero_ok=True))
        w = replace(w, noise=n)
    return replace(s, top_wrench=w, disturbance="custom" if (pulse or noise) else s.disturbance)


def noise_rms(s: Scenario) -> float | None:
    """The rms (N, the largest channel) of the scenario's top-wrench noise, None without one: Table 19's
    35 N for the thesis's.

    Args:
        s: the scenario.

    Returns:
        The rms, N, or None.
    """
    n = s.top_wrench.noise
    if n is None:
        return None
    return float(max(p for p in n.power) / n.sample_time) ** 0.5


def disturbance_timing(s: Scenario) -> list[str]:
    """What of the scenario's disturbances lies outside its run, one sentence each (a run 'with the pulse'
    that ends before it has none).

    Args:
        s: the scenario.

    Returns:
        The sentences (none when everything lies inside the run).
    """
    out, end = [], float(s.duration)
    p = s.top_wrench.pulse
    if p is not None:
        if p.start >= end:
            out.append(f"the force pulse starts at {p.start:g} s, after the run ends ({end:g} s): the run has no pulse")
        elif p.start + p.duration > end:
            out.append(f"the force pulse ({p.start:g} s to {p.start + p.duration:g} s) is cut at the run's end "
                       f"({end:g} s)")
    for where, n in (("top platform", s.top_wrench.noise), ("base", s.base_motion.noise)):
        if n is not None and n.start >= end:
            out.append(f"the noise on the {where} starts at {n.start:g} s, after the run ends ({end:g} s): the run "
                       f"has none")
    return out


def disturbance_name(s: Scenario) -> str:
    """The disturbance as a run reports it: its name, or ``custom`` where the top wrench or the base motion
    was written by hand under the name ``none`` (a scenario file's own pulse).

    Args:
        s: the scenario.

    Returns:
        The name.
    """
    if s.disturbance == "none" and (has_top_wrench(s) or has_base_motion(s)):
        return "custom"
    return s.disturbance


def has_top_wrench(s: Scenario) -> bool:
    """Whether anything acts on the top platform (noise, pulse, sine or chirp).

    Args:
        s: the scenario.

    Returns:
        True if a part of the top wrench is given.
    """
    w = s.top_wrench
    return any(x is not None for x in (w.noise, w.pulse, w.sine, w.chirp))


def has_base_motion(s: Scenario) -> bool:
    """Whether the base moves (noise, sine or chirp).

    Args:
        s: the scenario.

    Returns:
        True if a part of the base motion is given.
    """
    b = s.base_motion
    return any(x is not None for x in (b.noise, b.sine, b.chirp))


def save_scenario(scenario: Scenario, path) -> str:
    """The scenario as typed YAML, written atomically to ``path`` unless it is None.

    Args:
        scenario: the scenario.
        path: the file, or None (text only).

    Returns:
        The YAML text.
    """
    text = yaml_dump_typed(scenario)
    if path is not None:
        with atomic_write(path) as f:
            f.write(text)
    return text


def load_scenario(path_or_preset: str | None = None, defaults: Scenario | None = None, *, data: str | None = None,
                  name: str | None = None) -> Scenario:
    """A scenario from a file, a preset, a YAML string over either, or several of them in turn.

    As Drake's ``LoadScenario`` (RussTedrake/manipulation): the file is read over ``defaults``, then
    ``data`` over the result, changing only the keys it gives
    (``data="{duration: 0.6, loop: {gains: [120]}}"``). A file may hold several scenarios under top-level names (YAML anchors and ``<<:`` merge
    keys let them share what they have in common): ``name``, or ``FILE.yaml:NAME``, picks one.

    Args:
        path_or_preset: A scenario file (YAML, Drake's typed loader), ``FILE.yaml:NAME``, or a preset
            name (``thesis``, ``physical``: files in tensdrake/data/scenarios); None: ``data`` alone.
        defaults: The scenario the file is read over (default: :class:`Scenario`'s defaults).
        data: A YAML string of scenario keys read over the file's scenario.
        name: The scenario of a file that holds several.

    Returns:
        The scenario (earlier flat loop settings turned into the loop law's own, with a note).

    Raises:
        ScenarioError: A file that is missing, a folder, binary, truncated or not a scenario, an unknown
            name, an unknown key or a value of the wrong type, each in one line naming the element
            (:mod:`tensdrake.documents`).
    """
    s = defaults or Scenario()
    if path_or_preset is not None:
        text_path, name = split_name(str(path_or_preset), name)
        p = Path(text_path)
        if not p.suffix:
            p = preset_path(text_path)
        where = f"scenario {str(p)!r}"
        try:
            text = documents.read_text(p, "scenario")
            doc = documents.parse(text, where)
            if name is not None:
                if not isinstance(doc, dict) or not isinstance(doc.get(name), dict):
                    held = ", ".join(str(k) for k, v in doc.items() if isinstance(v, dict)) if isinstance(doc, dict) else ""
                    raise documents.DocumentError(f"{where} holds no scenario named {name!r}"
                                                  + (f" (it holds {held})" if held else ""))
                where, doc = f"{where}, scenario {name!r}", doc[name]
            checked = documents.check(doc, Scenario, where)
        except documents.DocumentError as e:
            raise ScenarioError(str(e)) from None
        if checked != doc:          # cable ranges (7-12) written out for Drake's loader
            text, name = yaml_dump(checked), None
        try:
            s = yaml_load_typed(schema=Scenario, data=text, child_name=name, defaults=s)
        except (RuntimeError, ValueError, TypeError) as e:     # what the check above does not foresee
            raise ScenarioError(f"{where}: {str(e).splitlines()[0]}") from None
        s = replace(s, structure=structure_beside(s.structure, p.parent))
        if defaults is None and not _names_loop_cables(checked):
            s = _loop_on_piezo_cables(s)
    if data is not None:
        try:
            changes = documents.parse(data, "scenario data") or {}
        except documents.DocumentError as e:
            raise ScenarioError(str(e)) from None
        if not isinstance(changes, dict):
            raise ScenarioError(f"scenario data: expected a mapping of settings (key: value lines), got {data!r}")
        s = changed(typed_loop(s), changes, "scenario data")
    return typed_loop(s)


def _names_loop_cables(doc) -> bool:
    loop = doc.get("loop") if isinstance(doc, dict) else None
    return isinstance(loop, dict) and "cables" in loop


def _loop_on_piezo_cables(s: Scenario) -> Scenario:
    """A scenario file that names no loop cables runs its loop on its structure's piezo cables (the moved
    stacks of ``piezo_cables`` where given; 7-12 on the thesis's manipulator), as a structure's own scenario
    does; the law's default cables are the thesis's."""
    try:
        model = scenario_model(s)
    except (TensdrakeError, OSError):       # the structure's own error comes when the station is built
        return s
    piezo = [i + 1 for i, c in enumerate(model.cables) if c.actuation == "piezo"]
    return replace(s, loop=replace(s.loop, cables=piezo)) if piezo else s


def split_name(path: str, name: str | None = None) -> tuple[str, str | None]:
    """(file, scenario name) of ``FILE.yaml:NAME`` (``name`` given: the path as it is).

    Args:
        path: a path, possibly ``FILE.yaml:NAME``.
        name: a scenario name given apart, or None.

    Returns:
        ``(file, name)``.
    """
    head, sep, tail = path.rpartition(":")
    if name is None and sep and head.lower().endswith((".yaml", ".yml")) and tail and "/" not in tail:
        return head, tail
    return path, name


def structure_beside(structure: str, folder: Path) -> str:
    """A structure file named relative to a scenario file is found beside it (an absolute path, so the
    scenario runs from any folder); a catalog name or an absolute path stays.

    Args:
        structure: the scenario's ``structure``.
        folder: the scenario file's folder.

    Returns:
        The structure to load.
    """
    p = Path(structure)
    if p.suffix.lower() in (".yaml", ".yml") and not p.is_absolute() and (folder / p).exists():
        return str((folder / p).resolve())
    return structure


def same_structure(a: str, b: str) -> bool:
    """Whether two STRUCTURE arguments name the same structure (a file by any path to it).

    Args:
        a: a catalog name or a YAML file.
        b: another.

    Returns:
        True if they name the same structure.
    """
    pa, pb = Path(a), Path(b)
    if pa.suffix.lower() in (".yaml", ".yml") and pb.suffix.lower() in (".yaml", ".yml"):
        return pa.resolve() == pb.resolve()
    return a == b


def preset_path(name: str):
    """The file of a preset scenario.

    Args:
        name: the preset's name (:func:`preset_names`).

    Returns:
        Its path in ``tensdrake/data/scenarios``.

    Raises:
        ScenarioError: an unknown preset.
    """
    names = preset_names()
    if name not in names:
        raise ScenarioError(f"unknown preset {name!r}: use one of {', '.join(names)}")
    return Path(str(files("tensdrake.data.scenarios") / f"{name}.yaml"))


def preset_names() -> list[str]:
    """The preset scenarios' names.

    Returns:
        The names, sorted.
    """
    return sorted(p.name[:-5] for p in files("tensdrake.data.scenarios").iterdir() if p.name.endswith(".yaml"))


# --------------------------------------------------------------------------------------------------
# Checks: one clear line per bad setting, before anything is built
# --------------------------------------------------------------------------------------------------

def _positive(value, what: str, zero_ok: bool = False) -> float:
    return checks.positive(value, what, ScenarioError, zero_ok)


PLANT_CHOICES = {"contact_model": ("point", "hydroelastic", "hydroelastic_with_fallback"),
                 "discrete_contact_approximation": ("", "tamsi", "sap", "similar", "lagged"),
                 "contact_surface_representation": ("triangle", "polygon")}


def _check_plant_config(plant: MultibodyPlantConfig) -> None:
    """Every key of Drake's plant config is applied to the plant: the words and the numbers it takes."""
    for key, choices in PLANT_CHOICES.items():
        if getattr(plant, key) not in choices:
            raise ScenarioError(f"plant.{key} {getattr(plant, key)!r}: use one of {', '.join(repr(c) for c in choices)}")
    _positive(plant.penetration_allowance, "plant.penetration_allowance (m)")
    _positive(plant.stiction_tolerance, "plant.stiction_tolerance (m/s)")
    _positive(plant.sap_near_rigid_threshold, "plant.sap_near_rigid_threshold", zero_ok=True)


def check_scenario(s: Scenario) -> None:
    """Every setting's range and their agreement, before anything is built (what the settings refer to in
    a structure is checked when the station is built).

    Args:
        s: the scenario.

    Raises:
        ScenarioError: the first bad setting, in one line.
    """
    if s.controller not in controllers():
        raise ScenarioError(f"controller {s.controller!r}: use one of {', '.join(controllers())}")
    law, name = loop_law_name(s.controller), registry.law_of(typed_loop(s).loop).name
    if law is not None and law != name:
        raise ScenarioError(f"controller {s.controller} runs the {law} law, but loop holds the {name} law's settings: "
                            f"give loop: !{registry.law(law).config.__name__} {{...}} (or controller "
                            f"{s.controller.replace(law, name)})")
    if s.disturbance not in DISTURBANCES:
        raise ScenarioError(f"disturbance {s.disturbance!r}: use one of {', '.join(DISTURBANCES)}")
    try:
        dist.validate(s.top_wrench, "top wrench")
        dist.validate(s.base_motion, "base motion", channels=dist.BASE_NAMES)
    except dist.DisturbanceError as e:
        raise ScenarioError(str(e)) from None
    if (has_top_wrench(s) or has_base_motion(s)) and s.plant.time_step == 0:
        raise ScenarioError("disturbances are played on the discrete plant's step grid: give plant.time_step > 0")
    _positive(s.duration, "duration")
    _positive(s.plant.time_step, "plant time step", zero_ok=True)
    _check_plant_config(s.plant)
    _positive(s.log_period, "log period")
    _positive(s.ctc.sample_period, "CTC sample period", zero_ok=True)
    _positive(s.ctc.amplitude, "CTC reference amplitude", zero_ok=True)
    try:
        check = getattr(typed_loop(s).loop, "check", None)
        if check is not None:
            check()
        CtcGains(s.ctc.kp, s.ctc.ki, s.ctc.kd)
        s.sensor.check()
        s.piezo.check()
    except ControllerSettingError as e:
        raise ScenarioError(str(e)) from None
    s.monitor.check()
    if s.ctc.ki and s.ctc.sample_period == 0:
        raise ScenarioError("CTC Ki > 0 needs a sample period > 0 (the integral is a discrete state)")
    check_motion(s.motion)


def check_motion(m: MotionConfig) -> None:
    """The motion's own settings (what they refer to in a structure is checked when it is built).

    Args:
        m: the motion settings.

    Raises:
        ScenarioError: the first bad setting.
    """
    if m.kind not in MOTIONS:
        raise ScenarioError(f"motion kind {m.kind!r}: use one of {', '.join(MOTIONS)}")
    _positive(m.start, "motion start (s)", zero_ok=True)
    _positive(m.period, "motion period (s)")
    _positive(m.cycles, "motion cycles", zero_ok=True)
    checks.finite(m.amplitudes, "motion amplitudes", ScenarioError)
    if m.kind == "thesis" and (m.cables or m.coordinates or m.body or m.amplitudes):
        raise ScenarioError("motion kind thesis takes start, period and cycles only (its excursions are the "
                            "thesis's; scale them with ctc.amplitude)")
    if m.kind == "lengths" and m.cables and len(m.amplitudes) != len(m.cables):
        raise ScenarioError(f"motion: {len(m.amplitudes)} amplitudes for {len(m.cables)} cables")
    if m.kind == "joints" and (not m.coordinates or len(m.amplitudes) != len(m.coordinates)):
        raise ScenarioError(f"motion kind joints: give coordinates and one amplitude each (got "
                            f"{len(m.coordinates)} coordinates, {len(m.amplitudes)} amplitudes)")
    if m.kind == "pose" and len(m.amplitudes) != 6:
        raise ScenarioError(f"motion kind pose: amplitudes are [roll, pitch, yaw (rad), x, y, z (m)], 6 values "
                            f"(got {len(m.amplitudes)})")


def loop_law_name(controller: str) -> str | None:
    """The loop law a controller runs (None: the CTC alone, or none).

    Args:
        controller: a controller choice.

    Returns:
        The law's name, or None.
    """
    law = controller.split("+")[-1]
    return law if law in registry.names() else None


def uses_ctc(controller: str) -> bool:
    """Whether a controller runs the computed-torque trajectory control.

    Args:
        controller: a controller choice.

    Returns:
        True for ``ctc`` and ``ctc+<law>``.
    """
    return controller.startswith("ctc")



def scenario_model(scenario: Scenario, model: Tensegrity | None = None) -> Tensegrity:
    """The structure ``scenario`` runs (``model``, else ``scenario.structure`` from the catalog), with its
    piezo stacks moved to ``scenario.piezo_cables`` when given (e.g. a placement of ch. 7.4).

    Args:
        scenario: the scenario.
        model: the structure, or None (loaded from ``scenario.structure``).

    Returns:
        The structure.

    Raises:
        ScenarioError: bad ``piezo_cables``.
    """
    if model is None:
        model = catalog.load(scenario.structure)
    if not scenario.piezo_cables:
        return model
    checks.cable_numbers(scenario.piezo_cables, [c.name for c in model.cables], "piezo_cables", ScenarioError)
    try:
        return with_piezo_cables(model, scenario.piezo_cables)
    except ModelError as e:
        raise ScenarioError(f"piezo_cables: {e}") from None
