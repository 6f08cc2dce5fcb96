"""The decentralised loop laws, one entry each: its maths, its gain searches, its settings in a scenario.

A loop law is what the station puts between the force sensors and the piezo stacks of its loop cables
(inputs ``y_<cable>`` in N, outputs ``u_<cable>`` in m, positive feedback; ``tensdrake.control``). A
:class:`LoopLaw` entry ties together

* ``config``: its settings in a scenario, a dataclass with ``gains`` (in the law's own ``units``) and
  ``cables`` (1-based); a scenario file names the law by the class's YAML tag, ``loop: !IffLoop {...}``;
* ``build``: its state space from those settings and the loop cables (:class:`LoopCables`);
* ``families``: the gain searches that tune it (``tensdrake.control.tuning.Law`` subclasses), by the
  names the tuner takes (IFF has two: one gain for every loop, ``single``, or one per loop, ``multi``).

The scenario, the station, the tuner, the command line and the reports read the laws from here, so a
new law is its maths and one :func:`register` call (``tests/test_registry.py`` adds one). The entries
name their maths and searches as ``"module:attribute"``, resolved when first used: reading the names
(``tensdrake --help``) imports no control library.
"""

# (no postponed annotations: Drake's YAML loader reads the configs' field types as objects)
import importlib
from dataclasses import dataclass, field, replace
from typing import Callable, Iterator, Mapping

import numpy as np

from .. import checks
from ..errors import ControllerSettingError, TensdrakeError

THESIS_IFF_CABLES = [7, 8, 9, 10, 11, 12]   # the mid cables of ch. 8.1, the thesis's loop


@dataclass(frozen=True)
class LoopCables:
    """What a law is built on: the loop cables' names, specific stiffness k_s (N) and axial stiffness at
    the station's rest lengths (N/m, each cable in series with its piezo stack).

    Args:
        names: the loop cables' names.
        specific_stiffness: their k_s, N.
        axial_stiffness: their axial stiffness at the station's rest lengths, N/m.
    """
    names: list[str]
    specific_stiffness: np.ndarray
    axial_stiffness: np.ndarray


# --------------------------------------------------------------------------------------------------
# The settings of each law in a scenario
# --------------------------------------------------------------------------------------------------

def _gains(cfg, what: str):
    checks.per_loop(cfg.gains, None, f"{what} gains", ControllerSettingError)   # each law's sign is its own


@dataclass
class IffLoop:
    """Integral force feedback in every loop, C0 = g / (s k_s) (Table 17).

    Attributes:
        gains: g, m/s: one for every loop, or one per loop (the thesis ran 70).
        cables: The loop cables, 1-based (the thesis: the mid cables 7-12).
        normaliser: ``k_s`` (g divided by each cable's specific stiffness, N) or ``none``.
        convention: ``dissipative`` (the sign that takes energy out) or ``thesis`` (eq. 3.30 as printed,
            which destabilises).
    """
    gains: list[float] = field(default_factory=lambda: [70.0])   # m/s: one, or one per loop (g_mod of ch. 8.3)
    cables: list[int] = field(default_factory=lambda: list(THESIS_IFF_CABLES))   # the loop cables, 1-based
    normaliser: str = "k_s"            # C0 = g / (s k_s) (Table 17), or "none" (g / s)
    convention: str = "dissipative"    # or "thesis" (eq. 3.30 as printed: destabilises)

    def check(self) -> None:
        """Check every setting's range.

        Raises:
            ControllerSettingError: the first setting out of range, in one line.
        """
        _gains(self, "IFF")
        if self.normaliser not in ("k_s", "none"):
            raise ControllerSettingError(f"IFF normaliser {self.normaliser!r}: use k_s or none")
        if self.convention not in ("dissipative", "thesis"):
            raise ControllerSettingError(f"IFF convention {self.convention!r}: use dissipative or thesis")


@dataclass
class DvfLoop:
    """Direct velocity feedback through the force sensor: a virtual damper in each active cable.

    Attributes:
        gains: The damper coefficient g, N s/m: one for every loop, or one per loop.
        cables: The loop cables, 1-based.
        bandwidth_hz: Roll-off of the elongation-rate estimate, Hz (0 = the law's default).
    """
    gains: list[float] = field(default_factory=lambda: [70.0])   # N s/m: one, or one per loop
    cables: list[int] = field(default_factory=lambda: list(THESIS_IFF_CABLES))   # the loop cables, 1-based
    bandwidth_hz: float = 0.0          # roll-off of the elongation-rate estimate; 0 = the law's default

    def check(self) -> None:
        """Check every setting's range.

        Raises:
            ControllerSettingError: the first setting out of range, in one line.
        """
        _gains(self, "DVF")
        checks.positive(self.bandwidth_hz, "DVF bandwidth_hz (0: the default)", ControllerSettingError, zero_ok=True)


@dataclass
class PpfLoop:
    """Positive position feedback (eq. 3.31) on the elongation estimate.

    Attributes:
        gains: g, dimensionless, 0 <= g < 1 (above, the filter itself is unstable).
        cables: The loop cables, 1-based.
        frequency_hz: The filter's frequency, Hz: the mode to damp (the first one along the motion).
        damping: The filter's damping ratio (0 = the law's default).
    """
    gains: list[float] = field(default_factory=lambda: [0.5])    # dimensionless, 0 <= g < 1
    cables: list[int] = field(default_factory=lambda: list(THESIS_IFF_CABLES))   # the loop cables, 1-based
    frequency_hz: float = 15.4         # the filter's tuning (the first mode along the trajectory)
    damping: float = 0.0               # the filter's damping ratio; 0 = the law's default

    def check(self) -> None:
        """Check every setting's range.

        Raises:
            ControllerSettingError: the first setting out of range, in one line.
        """
        _gains(self, "PPF")
        checks.positive(self.frequency_hz, "PPF frequency_hz", ControllerSettingError)
        checks.positive(self.damping, "PPF damping (0: the default)", ControllerSettingError, zero_ok=True)


@dataclass
class CentralLoop:
    """Centralised IFF, C0 = G / (s k_s) (eqs. 3.2-3.7).

    Attributes:
        gains: m/s: the diagonal of G when no ``gain_matrix`` is given (then it is decentralised IFF).
        cables: The loop cables, 1-based.
        gain_matrix: G, m/s, one row per loop cable ([] = diag(gains)).
    """
    gains: list[float] = field(default_factory=lambda: [70.0])   # m/s: the diagonal when no gain_matrix
    cables: list[int] = field(default_factory=lambda: list(THESIS_IFF_CABLES))   # the loop cables, 1-based
    gain_matrix: list[list[float]] = field(default_factory=list)   # m/s, one row per loop cable; [] = diag(gains)

    def check(self) -> None:
        """Check every setting's range.

        Raises:
            ControllerSettingError: the first setting out of range, in one line.
        """
        _gains(self, "central law")
        if self.gain_matrix:
            G = checks.finite(self.gain_matrix, "central law gain_matrix", ControllerSettingError)
            n = len(self.cables)
            if G.shape != (n, n):
                raise ControllerSettingError(f"central law gain_matrix: {G.shape} for {n} loop cables (give {n} rows "
                                             f"of {n})")


@dataclass
class SiffLoop:
    """The stroke-limited IFF (``tensdrake.control.antiwindup``): IFF whose integrator leaks and, while
    the piezo is clipped, is pulled back to the applied stroke (back-calculation).

    Attributes:
        gains: g, m/s: one for every loop, or one per loop (as IFF's, C0 = g / (k_s (s + w_l))).
        cables: The loop cables, 1-based.
        normaliser: ``k_s`` (g divided by each cable's specific stiffness, N) or ``none``.
        leak_hz: The leak corner w_l / 2 pi, Hz (0 = a plain integrator).
        tracking_hz: The back-calculation corner, Hz: the command is pulled to the applied stroke at this
            rate while the piezo clips it (0 = none: the law reads no applied stroke).
    """
    gains: list[float] = field(default_factory=lambda: [70.0])   # m/s: one, or one per loop
    cables: list[int] = field(default_factory=lambda: list(THESIS_IFF_CABLES))   # the loop cables, 1-based
    normaliser: str = "k_s"            # C0 = g / (k_s (s + w_l)), or "none"
    leak_hz: float = 0.0               # 0 = a plain integrator
    tracking_hz: float = 200.0         # 0 = no back-calculation

    def check(self) -> None:
        """Check every setting's range.

        Raises:
            ControllerSettingError: the first setting out of range, in one line.
        """
        checks.per_loop(self.gains, None, "stroke-limited IFF gains", ControllerSettingError)
        if self.normaliser not in ("k_s", "none"):
            raise ControllerSettingError(f"stroke-limited IFF normaliser {self.normaliser!r}: use k_s or none")
        checks.positive(self.leak_hz, "stroke-limited IFF leak_hz (0: none)", ControllerSettingError, zero_ok=True)
        checks.positive(self.tracking_hz, "stroke-limited IFF tracking_hz (0: none)", ControllerSettingError,
                        zero_ok=True)


# --------------------------------------------------------------------------------------------------
# The registry
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LoopLaw:
    """One loop law (see the module docstring). ``build``: (config, LoopCables) -> control.StateSpace;
    ``families``: {tuner's name: Law subclass}, the first the law's default search; callables or
    ``"module:attribute"``. ``tuned``: (settings with the tuned gains and cables, the tuner's report) ->
    the settings that run what was tuned (the filter a search chose, a gain matrix); None: as they are.

    Args:
        name: the law's name (``iff``, ...), as the controller choices ``<name>`` and ``ctc+<name>`` use it.
        config: its settings' dataclass (a scenario's ``loop: !<class name>``).
        build: (config, LoopCables) -> its ``control.StateSpace``, or ``"module:attribute"``.
        families: tuner's name -> its gain search (a ``tensdrake.control.tuning.Law`` subclass or
            ``"module:attribute"``), the first the default.
        units: the unit of its gains.
        summary: one line saying what it is.
        tuned: (settings, report) -> the settings that run what was tuned, or None.
    """
    name: str
    config: type
    build: str | Callable
    families: Mapping[str, str | type]
    units: str
    summary: str
    tuned: str | Callable | None = None

    def controller(self, config, cables: LoopCables):
        """The law's state space.

        Args:
            config: its settings.
            cables: the loop cables.

        Returns:
            The ``control.StateSpace`` (inputs ``y_<cable>``, N; outputs ``u_<cable>``, m).
        """
        return _resolve(self.build)(config, cables)

    def family(self, name: str | None = None) -> type:
        """One of the law's gain searches.

        Args:
            name: the tuner's name (None: the default search).

        Returns:
            The ``tensdrake.control.tuning.Law`` subclass.
        """
        return _resolve(self.families[name or next(iter(self.families))])

    def tuned_settings(self, config, report: dict):
        """The settings that run the law as the tuner's ``report`` tuned it (``config``: its gains and
        cables already).

        Args:
            config: the settings with the tuned gains and cables.
            report: the tuner's report.

        Returns:
            The settings to run.
        """
        return config if self.tuned is None else _resolve(self.tuned)(config, report)


_LAWS: dict[str, LoopLaw] = {}
_LISTENERS: list[Callable[[], None]] = []


def _resolve(ref):
    if not isinstance(ref, str):
        return ref
    module, attribute = ref.split(":")
    return getattr(importlib.import_module(module), attribute)


def register(law: LoopLaw) -> LoopLaw:
    """Add a law (a new name, a new config class, new family names); the scenario schema follows.

    Args:
        law: the entry.

    Returns:
        The entry.

    Raises:
        TensdrakeError: a name, search name or config class that is taken.
    """
    families = set(family_names()) | set(_LAWS)
    if law.name in _LAWS or law.name in families or law.name in ("none", "ctc"):
        raise TensdrakeError(f"loop law {law.name!r} is taken: choose another name")
    if any(f in families and f != law.name for f in law.families) or not law.families:
        raise TensdrakeError(f"loop law {law.name!r}: its search names {list(law.families)} must be new and at "
                             f"least one")
    if any(existing.config is law.config for existing in _LAWS.values()):
        raise TensdrakeError(f"loop law {law.name!r}: {law.config.__name__} is another law's config")
    _LAWS[law.name] = law
    _changed()
    return law


def unregister(name: str) -> None:
    """Remove a law added by :func:`register` (a test's own law).

    Args:
        name: the law's name.
    """
    _LAWS.pop(name)
    _changed()


def on_change(listener: Callable[[], None]) -> None:
    """Call ``listener`` after every register / unregister (the scenario schema's Union of configs).

    Args:
        listener: a function of no arguments.
    """
    _LISTENERS.append(listener)


def _changed() -> None:
    for listener in _LISTENERS:
        listener()


def laws() -> list[LoopLaw]:
    """The registered laws.

    Returns:
        Their entries, in registration order.
    """
    return list(_LAWS.values())


def names() -> list[str]:
    """The registered laws' names.

    Returns:
        The names, in registration order.
    """
    return list(_LAWS)


def law(name: str) -> LoopLaw:
    """A law by name.

    Args:
        name: the law's name.

    Returns:
        Its entry.

    Raises:
        TensdrakeError: no such law.
    """
    if name not in _LAWS:
        raise TensdrakeError(f"loop law {name!r}: use one of {', '.join(_LAWS)}")
    return _LAWS[name]


def law_of(config) -> LoopLaw:
    """The law whose settings ``config`` is.

    Args:
        config: a law's settings.

    Returns:
        Its entry.

    Raises:
        TensdrakeError: no law has that settings class.
    """
    for entry in _LAWS.values():
        if type(config) is entry.config:
            return entry
    raise TensdrakeError(f"{type(config).__name__} is no loop law's settings (the laws' are "
                         f"{', '.join(e.config.__name__ for e in _LAWS.values())})")


def config_types() -> tuple[type, ...]:
    """The settings classes of every registered law.

    Returns:
        The classes, in registration order.
    """
    return tuple(e.config for e in _LAWS.values())


def build(config, cables: LoopCables):
    """The state space of the law ``config`` sets, on ``cables`` (checked first).

    Args:
        config: a law's settings.
        cables: the loop cables.

    Returns:
        The ``control.StateSpace``.

    Raises:
        ControllerSettingError: a setting out of range.
        TensdrakeError: no law has that settings class.
    """
    if hasattr(config, "check"):
        config.check()
    return law_of(config).controller(config, cables)


def controller_names() -> list[str]:
    """The station's controller choices: none, the CTC alone, the CTC with each law, each law alone.

    Returns:
        The names.
    """
    return ["none", "ctc"] + [f"ctc+{n}" for n in _LAWS] + list(_LAWS)


def family_names() -> list[str]:
    """The tuner's names of every gain search, law by law (the order of a comparison).

    Returns:
        The names.
    """
    return [f for e in _LAWS.values() for f in e.families]


def family(name: str) -> tuple[LoopLaw, type]:
    """(law, search) of a tuner's name, or of a law's name (its first search: ``iff`` is ``single``).

    Args:
        name: a tuner's or a law's name.

    Returns:
        ``(entry, search)``: the :class:`LoopLaw` and its ``tensdrake.control.tuning.Law`` subclass.

    Raises:
        TensdrakeError: no such name.
    """
    for e in _LAWS.values():
        if name in e.families:
            return e, e.family(name)
    if name in _LAWS:
        return _LAWS[name], _LAWS[name].family()
    raise TensdrakeError(f"law {name!r}: use one of {', '.join(family_names())} (or a loop law: {', '.join(_LAWS)})")


class _Families(Mapping):
    """{tuner's name: Law subclass} of every registered law, read when used."""

    def __getitem__(self, name: str) -> type:
        for e in _LAWS.values():
            if name in e.families:
                return e.family(name)
        raise KeyError(name)

    def __iter__(self) -> Iterator[str]:
        return iter(family_names())

    def __len__(self) -> int:
        return len(family_names())


FAMILIES = _Families()

register(LoopLaw("iff", IffLoop, "tensdrake.control.iff:from_config",
                 {"single": "tensdrake.control.tuning:SingleIFF", "multi": "tensdrake.control.tuning:MultiIFF"},
                 "m/s", "decentralised integral force feedback, C0 = g / (s k_s) (Table 17)"))
register(LoopLaw("dvf", DvfLoop, "tensdrake.control.laws:dvf_from_config", {"dvf": "tensdrake.control.tuning:SingleDVF"},
                 "N s/m", "direct velocity feedback: a virtual damper g in each active cable"))
register(LoopLaw("ppf", PpfLoop, "tensdrake.control.laws:ppf_from_config", {"ppf": "tensdrake.control.tuning:SinglePPF"},
                 "1", "positive position feedback (eq. 3.31), g < 1",
                 lambda cfg, r: replace(cfg, frequency_hz=r["law_settings"]["filter_Hz"],
                                        damping=r["law_settings"]["filter_damping"])))
register(LoopLaw("central", CentralLoop, "tensdrake.control.laws:central_from_config",
                 {"central": "tensdrake.control.tuning:CentralIFF"}, "m/s",
                 "centralised IFF, a full gain matrix G / (s k_s) (LQ, eqs. 3.2-3.7)",
                 lambda cfg, r: replace(cfg, gains=cfg.gains[:1], gain_matrix=r["gain_matrix"])))
register(LoopLaw("siff", SiffLoop, "tensdrake.control.antiwindup:from_config",
                 {"siff": "tensdrake.control.antiwindup:StrokeLimitedIFF"}, "m/s",
                 "stroke-limited IFF: a leaky integrator with back-calculation from the applied stroke"))
