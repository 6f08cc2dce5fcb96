"""One error root for every bad input, and the one set of value checks."""

import math

import numpy as np
import pytest

from tensdrake import checks, errors
from tensdrake.control import lti, tuning
from tensdrake.control.registry import IffLoop
from tensdrake.diagrams import scenario, simulation
from tensdrake.diagrams.equilibrium import EquilibriumError
from tensdrake.diagrams.experiments import attenuation, faults, run
from tensdrake.diagrams.scenario import Scenario
from tensdrake.diagrams.station import build_station
from tensdrake.model import ModelError
from tensdrake.systems import disturbances
from tensdrake.systems.controllers import computed_torque
from tensdrake.trajectory import TrajectoryError


def test_every_input_error_is_under_the_root():
    # each is defined once (the modules that raise it import it)
    assert attenuation.ExperimentError is faults.ExperimentError is errors.ExperimentError
    assert computed_torque.ControllerSettingError is errors.ControllerSettingError
    assert ModelError is errors.ModelError and scenario.ScenarioError is errors.ScenarioError
    for kind in (ModelError, scenario.ScenarioError, lti.LoopError, tuning.TuningError, TrajectoryError,
                 EquilibriumError, disturbances.DisturbanceError, computed_torque.ControllerSettingError,
                 attenuation.ExperimentError, simulation.TimeStepError, simulation.SimulationError, run.RunError):
        assert issubclass(kind, errors.TensdrakeError) and issubclass(kind, ValueError), kind
    # a run that could not finish is still a RuntimeError for code that caught it so
    assert issubclass(run.RunError, RuntimeError) and issubclass(simulation.SimulationError, RuntimeError)


def test_number_and_positive():
    assert checks.number("2.5", "x") == 2.5
    assert checks.positive(3, "x") == 3.0 and checks.positive(0, "x", zero_ok=True) == 0.0
    for bad, text in ((True, "must be a number"), ("a", "must be a number"), (None, "must be a number"),
                      (math.nan, "must be finite")):
        with pytest.raises(errors.TensdrakeError, match=f"x {text}"):
            checks.number(bad, "x")
    for bad in (0, -1, math.inf, math.nan):
        with pytest.raises(errors.ScenarioError, match="x must be positive and finite"):
            checks.positive(bad, "x", errors.ScenarioError)
    with pytest.raises(errors.TensdrakeError, match="x must be >= 0 and finite"):
        checks.positive(-1e-9, "x", zero_ok=True)


def test_finite():
    assert checks.finite([1, 2], "v").tolist() == [1.0, 2.0]
    with pytest.raises(errors.ModelError, match="v must be finite"):
        checks.finite([1, math.inf], "v", errors.ModelError)
    with pytest.raises(errors.ModelError, match="v must be numbers"):
        checks.finite(["a"], "v", errors.ModelError)


def test_per_loop():
    assert checks.per_loop(2.0, 3, "g").tolist() == [2.0, 2.0, 2.0]
    assert checks.per_loop([1, 2, 3], 3, "g").tolist() == [1.0, 2.0, 3.0]
    assert checks.per_loop([1, 2], None, "g").tolist() == [1.0, 2.0]
    assert checks.per_loop([-1.0], 2, "g", signed=True).tolist() == [-1.0, -1.0]
    with pytest.raises(errors.TensdrakeError, match="g: 2 values given for 3 loops"):
        checks.per_loop([1, 2], 3, "g")
    with pytest.raises(errors.TensdrakeError, match=r"g must be finite and >= 0 \(got \[-1.0\]\)"):
        checks.per_loop(-1.0, None, "g")
    with pytest.raises(errors.TensdrakeError, match="g must be finite and > 0"):
        checks.per_loop([1.0, 0.0], 2, "g", zero_ok=False)
    with pytest.raises(errors.TensdrakeError, match="g must be finite"):
        checks.per_loop([np.nan], 1, "g", signed=True)


def test_cable_numbers():
    names = ["C1", "C2", "A1"]
    assert checks.cable_numbers([" A1", 1], names, "c") == [3, 1]
    assert checks.cable_numbers(["2", 3.0], names, "c") == [2, 3]
    for bad in (["4"], [0], ["B7"], [True], [1.5], [None], ["-1"]):
        with pytest.raises(errors.TensdrakeError, match=r"c: .* is no cable \(numbers 1..3, ranges such as 7-12, or names C1, C2, A1\)"):
            checks.cable_numbers(bad, names, "c")
    with pytest.raises(errors.LoopError, match="c: cable 1 listed twice"):
        checks.cable_numbers([1, "C1"], names, "c", errors.LoopError)


def test_a_text_in_a_list_of_cables_place_is_named_not_read_letter_by_letter():
    with pytest.raises(errors.TensdrakeError, match=r"c must be a list of cables such as \[7, 8, 9\], got the text '1-2'"):
        checks.cable_numbers("1-2", ["C1", "C2", "A1"], "c")
    with pytest.raises(errors.TensdrakeError, match="got the text '7-12'"):
        build_station(Scenario(controller="ctc+iff", duration=0.01, loop=IffLoop(cables="7-12")))
