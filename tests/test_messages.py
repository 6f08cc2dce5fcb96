"""What a user reads: notes and lines that read as results, not as defects."""

import argparse
import re

from tensdrake.cli import build_parser, cmd_settle, main
from tensdrake.cli.cmd_simulate import _station_text
from tensdrake.diagrams.scenario import Scenario, with_disturbance
from tensdrake.diagrams.station import build_station


def test_the_base_servo_note_reads_as_a_setting():
    st = build_station(with_disturbance(Scenario(controller="none", duration=0.01), "base"))
    note = next(n for n in st.notes if "servo" in n)
    assert "5 MHz" in note and "e+0" not in note


def test_a_station_run_prints_no_dash_for_a_figure_it_has_not_got():
    d = {"structure": "manipulator", "controller": "none", "disturbance": "pulse", "sim_time_s": 0.1, "wall_s": 1.0,
         "realtime_factor": 0.1, "steps": 1000, "time_step_s": 1e-4, "scenario_source": "default scenario",
         "set_by_flags": {"controller": "none"}, "max_tracking_error_m": None, "max_tracking_error_deg": None,
         "min_tension_N": -3.0, "max_tension_N": 2.0, "bilateral": True, "iff_energy_J": None,
         "stroke_saturations": 0, "files": {"timeseries": "o/timeseries.npz"}, "notes": []}
    text = _station_text(d)
    assert " - " not in text and "energy" not in text and "tracking" not in text
    assert "with controller = none from the flags" in text
    # a value as a scenario file writes it
    text = _station_text(dict(d, set_by_flags={"ctc.replay": False, "loop.gains": [120.0], "controller": "ctc"}))
    assert "with ctc.replay = false, loop.gains = [120.0], controller = ctc from the flags" in text


def _parsers(parser, name="tensdrake"):
    """Every (sub)command's parser of the command line, by its name."""
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, p in action.choices.items():
                yield from _parsers(p, f"{name} {sub}")


def test_the_help_speaks_to_a_user_of_the_command_line():
    """No markup of the API documentation (``x``, :func:) and no source file of the package to go and read
    (a user of an installed tensdrake has the documentation pages, not benchmarks/ or diagrams/)."""

    for name, p in _parsers(build_parser()):
        text = p.format_help()
        assert not re.search(r"``|:(func|class|mod|meth):", text), (name, text)
        assert not re.search(r"\b[\w/]+\.py\b", text), (name, re.findall(r"\b[\w/]+\.py\b", text))


def test_an_argument_a_command_does_not_take_is_said_by_that_command(capsys):
    for argv, prog in ((["experiment", "attenuation", "--bogus", "3", "--out", "o"], "tensdrake experiment attenuation"),
                       (["simulate", "planar", "--duration", "0.1", "--out", "o", "--nope"], "tensdrake simulate")):
        try:
            main(argv)
        except SystemExit as e:
            assert e.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"{prog}: error: unrecognized arguments: ") and \
            err[0].endswith(f"(see {prog} --help)"), err


def test_every_command_that_draws_a_progress_bar_can_hide_it():
    parsers = dict(_parsers(build_parser()))
    for name in ("simulate", "demo", "experiment attenuation", "experiment faults"):
        assert "--no-progress" in {f for a in parsers[f"tensdrake {name}"]._actions for f in a.option_strings}, name


def test_lists_of_cables_read_as_numbers_not_python_lists(capsys):
    d = {"structure": "s", "displacement_m": 1e-3, "bilateral": False, "residual": 1e-9, "relative_residual": 1e-10,
         "force_scale": 10.0, "tolerance": 1e-9, "tensions_N": [0.0, 5.0], "slack_cables": [1, 3], "out": "o.yaml"}
    assert "slack cables 1, 3\n" in cmd_settle._text(d)
    assert main(["statics", "s3-simplex"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("prestress:"))
    assert "cables 4, 5, 11 at 0 x its largest tension" in line and "e-1" not in line     # round-off as the zero
