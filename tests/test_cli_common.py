"""What every command shares: --version, `python -m tensdrake`, negative numbers as values, every library
error as one line (one root), output paths checked before the work."""

import subprocess
import sys

import pytest

from tensdrake import catalog, errors
from tensdrake.cli import build_parser, cmd_experiment, cmd_info, main
from tensdrake.cli.common import CLIError, cable_numbers
from tensdrake.transforms import with_piezo_cables


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("tensdrake 0.") and "drake 1." in out and "Python 3." in out


def test_python_dash_m_tensdrake():
    r = subprocess.run([sys.executable, "-m", "tensdrake", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("tensdrake ")
    r = subprocess.run([sys.executable, "-m", "tensdrake", "info", "nope.yaml"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "nope.yaml" in r.stderr


@pytest.mark.parametrize("value", ["-1", "-1e-4", "-1.5E+3", "-.5", "-inf", "-nan", "-1,2"])
def test_negative_numbers_are_values_not_flags(value):
    """argparse's own rule knows -1 and -.5 but not -1e-4: it said 'expected one argument'."""
    args = build_parser().parse_args(["simulate", "planar", "--duration", "1", "--time-step", value, "--out", "o"])
    assert args.time_step == value


def test_a_negative_value_is_refused_for_its_real_reason(capsys):
    assert main(["statics", "planar", "--t-min", "-1e-3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "t_min = -0.001 N: must be finite and >= 0" in err
    assert "expected one argument" not in err


@pytest.mark.parametrize("kind", [errors.ModelError, errors.ScenarioError, errors.ControllerSettingError,
                                  errors.TuningError, errors.LoopError, errors.DisturbanceError,
                                  errors.ExperimentError, errors.RunFailure, errors.TensdrakeError])
def test_every_library_error_is_one_line_and_exit_2(kind, monkeypatch, capsys):
    """main catches the one root: whatever a command's library call raises under it is one line."""

    def fail(args):
        raise kind("the setting x = 3 is wrong: give 2")
    monkeypatch.setattr(cmd_info, "run_info", fail)     # main builds its parser anew: the command is `fail`
    assert main(["info", "planar"]) == 2
    err = capsys.readouterr().err
    assert err == "tensdrake info: error: the setting x = 3 is wrong: give 2\n"
    assert issubclass(kind, ValueError)


def test_a_bug_is_not_swallowed(monkeypatch):
    """Only the root is caught: an error of the code itself keeps its traceback."""

    def bug(args):
        raise ZeroDivisionError("a bug")
    monkeypatch.setattr(cmd_info, "run_info", bug)
    with pytest.raises(ZeroDivisionError):
        main(["info", "planar"])


def test_cable_lists_take_numbers_ranges_and_names():
    m = catalog.load("manipulator")
    assert cable_numbers(m, "7-12", "--x") == [7, 8, 9, 10, 11, 12]
    assert cable_numbers(m, "1, 3 - 4,18", "--x") == [1, 3, 4, 18]
    assert cable_numbers(m, f"{m.cables[4].name},7-8", "--x") == [5, 7, 8]
    for text, what in (("12-7", "must run upwards"), ("17-19", "must run upwards"), ("7-9,8", "listed twice"),
                       ("0", "is no cable"), ("seven", "ranges such as 7-12")):
        with pytest.raises(CLIError, match=what):
            cable_numbers(m, text, "--x")


def test_every_cable_list_flag_takes_a_range():
    assert cmd_experiment._loop_cables("7-12", "thesis") == [7, 8, 9, 10, 11, 12]
    model = catalog.load("manipulator-prestressed")
    moved = with_piezo_cables(model, cable_numbers(model, "13-18", "--piezo-cables"))
    assert [k + 1 for k, c in enumerate(moved.cables) if c.actuation == "piezo"] == list(range(13, 19))
