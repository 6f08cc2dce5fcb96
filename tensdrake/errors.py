"""The errors tensdrake raises for input it cannot use, all under one root.

Every message is one line that names the setting and says what would work. A program (the command line
among them) catches :class:`TensdrakeError` once; the subclasses say where the input entered. Each is
also importable from the module that raises it (``tensdrake.model.ModelError``, ...).
"""

from __future__ import annotations


class TensdrakeError(ValueError):
    """Input tensdrake cannot use: a model, a scenario, a setting. The message names it and the fix."""


class ModelError(TensdrakeError):
    """Invalid tensegrity data. The message names the element and the rule it breaks."""


class LoopError(TensdrakeError):
    """A plant or controller whose signals do not fit a loop (the message names them)."""


class TuningError(TensdrakeError):
    """Bad tuning input (the message names it)."""


class ControllerSettingError(TensdrakeError):
    """A controller, sensor or actuator setting that cannot be used; the message names it."""


class DisturbanceError(TensdrakeError):
    """A disturbance setting out of range; the message names the setting."""


class ScenarioError(ModelError):
    """A scenario that cannot be built; the message names the setting."""


class ExperimentError(TensdrakeError):
    """Bad experiment or campaign settings (the message names them)."""


class RunFailure(TensdrakeError, RuntimeError):
    """A run that could not finish with these settings (it left the physical range): the message says
    when and what to change. Also a ``RuntimeError``: the input was valid, its outcome was not."""


class TensdrakeDeprecation(FutureWarning):
    """A setting that still works and will go: the note says what to write instead."""
