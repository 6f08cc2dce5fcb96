"""Passive simulation: outputs of `tensdrake simulate`, physics against the linear modes, bad input."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import tensdrake.diagrams.simulation
import tensdrake.diagrams.vibration_plants
from tensdrake import catalog
from tensdrake.cli import build_parser, main
from tensdrake.diagrams.equilibrium import home_rest_lengths
from tensdrake.diagrams.modes import multibody_modes
from tensdrake.diagrams.simulation import SimulationError, TimeStepError, simulate, stable_time_step, step_limit
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

SUMMARY_KEYS = ("sim_time_s", "wall_s", "steps", "realtime_factor", "settings", "versions")


def _run_cli(capsys, *argv):
    code = main(["simulate", *argv, "--json", "--no-progress"])
    out = capsys.readouterr()
    return code, out


def _check_outputs(out_dir, model, duration):
    summary = json.loads((out_dir / "summary.json").read_text())
    for key in SUMMARY_KEYS:
        assert key in summary
    assert set(summary["versions"]) == {"drake", "numpy", "tensdrake"} and all(summary["versions"].values())
    assert summary["sim_time_s"] == pytest.approx(duration)
    assert summary["realtime_factor"] == pytest.approx(summary["sim_time_s"] / summary["wall_s"])
    data = np.load(out_dir / "timeseries.npz")
    for key in ("t", "q", "v", "tensions", "lengths"):
        assert key in data.files
    n = len(data["t"])
    assert n >= round(duration / 1e-3)  # 1 kHz log
    assert data["q"].shape == (n, model.dof) == data["v"].shape
    assert data["tensions"].shape == (n, len(model.cables)) == data["lengths"].shape
    assert data["t"][-1] == pytest.approx(duration, abs=1e-3)
    assert not [p.name for p in out_dir.iterdir() if p.name.startswith(".")]  # no temp files left
    return summary, data


def test_simulate_s3_writes_complete_outputs(tmp_path, capsys):
    m = catalog.load("s3-simplex")
    code, out = _run_cli(capsys, "s3-simplex", "--duration", "0.05", "--out", str(tmp_path))
    assert code == 0
    summary, data = _check_outputs(tmp_path, m, 0.05)
    assert json.loads(out.out)["steps"] == summary["steps"]
    dt = summary["settings"]["time_step"]
    assert summary["settings"]["time_step_source"] == "stable step from the modes"
    assert summary["steps"] == pytest.approx(0.05 / dt, abs=1)  # one discrete update per step
    # the model configuration is an equilibrium: a passive run stays there (round-off only)
    assert np.abs(data["q"] - Kinematics(m).q0).max() < 1e-9
    assert np.allclose(data["lengths"][0], m.cable_lengths(), atol=1e-12)


def test_simulate_manipulator_holds_home_with_inverse_statics(tmp_path, capsys):
    m = catalog.load("manipulator")
    code, out = _run_cli(capsys, "manipulator", "--duration", "0.05", "--out", str(tmp_path))
    assert code == 0
    summary, data = _check_outputs(tmp_path, m, 0.05)
    s = summary["settings"]
    assert s["bilateral"] is True and "inverse statics" in s["note"] and "bilateral" in s["note"]
    assert np.abs(data["q"] - Kinematics(m).q0).max() < 1e-9
    assert data["tensions"].min() < 0  # the thesis's cables push at home


def test_continuous_run_counts_integrator_steps(tmp_path, capsys):
    code = main(["simulate", "planar", "--duration", "0.02", "--time-step", "0", "--out", str(tmp_path),
                 "--no-progress"])
    assert code == 0
    assert "real-time factor" in capsys.readouterr().out  # the text summary
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["settings"]["time_step"] == 0 and summary["settings"]["integrator"] == "runge_kutta3"
    assert summary["steps"] >= 20  # max step 1 ms


@pytest.mark.parametrize("time_step", [0.0, 1e-4])
def test_planar_free_vibration_matches_the_linear_mode(time_step):
    """Independent truth: the linearised mode (itself checked against the analytic pendulum). A 0.01 rad
    release must ring at the damped frequency omega sqrt(1 - zeta^2) and decay as exp(-zeta omega t).
    Tolerances: the amplitude shifts the frequency by O(theta^2) ~ 1e-4 and the integrators (RK3 at
    accuracy 1e-6, or a 1e-4 s discrete step with omega dt = 0.0065) add < 1e-3: 0.5 % on frequency,
    3 % on the decay rate."""
    m = catalog.load("planar")
    modes, _ = multibody_modes(m)
    w, z = 2 * math.pi * modes.frequencies_Hz[0], modes.damping_ratios[0]
    q0 = Kinematics(m).q0
    res = simulate(m, 0.5, time_step=time_step, initial_q=q0 + 0.01, progress=False, log_period=1e-4,
                   accuracy=1e-6 if time_step == 0 else None)
    x = res.q[:, 0] - q0[0]
    t = res.t
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])  # interpolated upward zero crossings
    period = np.mean(np.diff(tc))
    assert 2 * math.pi / period == pytest.approx(w * math.sqrt(1 - z * z), rel=5e-3)
    peaks = [np.max(np.abs(x[(t >= a) & (t < b)])) for a, b in zip(tc[:-1], tc[1:])]
    rate = -np.polyfit(tc[:-1], np.log(peaks), 1)[0]
    assert rate == pytest.approx(z * w, rel=3e-2)


def test_stable_time_step_is_below_the_explicit_limit():
    m = catalog.load("planar")
    dt = stable_time_step(m)
    modes, _ = multibody_modes(m)
    assert dt <= 1.0 / (2 * math.pi * modes.frequencies_Hz[-1]) + 1e-15


def test_auto_step_stays_below_the_limit_of_a_heavily_damped_top_mode():
    """manipulator-prestressed: its fastest mode is so damped that 1 / omega_max is above the explicit
    limit; the automatic step keeps 10 % below the limit, and a passive run from home stays there
    (before: a cable went slack within 20 ms)."""
    m = catalog.load("manipulator-prestressed")
    lim = step_limit(m)
    modes, _ = multibody_modes(m, bilateral=True)
    assert 1.0 / (2 * math.pi * max(modes.frequencies_Hz)) > lim.limit           # the case this guards
    assert lim.stable == pytest.approx(0.9 * lim.limit, rel=1e-12)
    res = simulate(m, 0.03, progress=False)
    assert res.settings.time_step == lim.stable
    assert res.tensions.min() > 99.0 and np.abs(res.v).max() < 1e-6        # the 100 N home, at rest


def test_auto_step_survives_slack_cables_tightening():
    # Every manipulator cable 1 % too long: all slack, no equilibrium, the structure drops until the
    # cables catch it. The automatic step counts every cable taut, so the run stays finite and bounded.
    m = catalog.load("manipulator")
    res = simulate(m, 0.1, rest_lengths=np.asarray(m.cable_lengths()) * 1.01, progress=False)
    assert res.tensions[0].max() == 0.0 and res.tensions.max() > 10.0  # slack at first, then caught
    assert np.all(np.isfinite(res.v)) and np.abs(res.v).max() < 20.0


def test_a_too_large_step_diverges_with_a_clear_error():
    m = catalog.load("manipulator")
    op = home_rest_lengths(m)
    v0 = np.zeros(m.dof)
    v0[-1] = 0.01
    with pytest.raises(TimeStepError, match="above the explicit stability limit"):
        simulate(m, 0.05, time_step=1e-3, rest_lengths=op.rest_lengths, bilateral=True, progress=False)
    with pytest.raises(SimulationError, match="diverged.*use a smaller one") as e:
        simulate(m, 0.05, time_step=1e-3, rest_lengths=op.rest_lengths, bilateral=True, initial_v=v0,
                 progress=False, force=True)
    assert e.value.cause == "time_step"


@pytest.mark.parametrize("argv, what", [
    (["s3-simplex", "--duration", "-1"], "--duration"),
    (["s3-simplex", "--duration", "nan"], "--duration"),
    (["no-such-structure", "--duration", "1"], "unknown structure"),
    (["s3-simplex", "--duration", "1", "--time-step", "fast"], "--time-step"),
    (["s3-simplex", "--duration", "1", "--time-step=-1e-4"], "--time-step"),
    (["s3-simplex", "--duration", "1", "--time-step", "-1e-4"], "--time-step must be >= 0"),
    (["s3-simplex", "--duration", "-1e-2"], "--duration must be a positive"),
    (["s3-simplex", "--duration", "1", "--perturb", "-inf"], "--perturb must be a finite"),
    (["s3-simplex", "--duration", "1", "--integrator", "runge_kutta2"], "add --time-step 0"),
    (["s3-simplex", "--duration", "1", "--accuracy", "1e-6"], "--accuracy set the continuous"),
    (["s3-simplex", "--duration", "1", "--time-step", "0", "--max-step", "-1e-3"], "--max-step must be positive"),
    (["s3-simplex", "--duration", "100", "--log-period", "1e-8"], "GB of time series"),
    (["s3-simplex", "--duration", "soon"], "--duration"),
    (["s3-simplex", "--duration", "1", "--record", "movie.mp4"], "--record"),
    (["s3-simplex", "--duration", "1", "--time-step", "0", "--integrator", "magic"], "--integrator"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, what):
    try:
        code = main(["simulate", *argv, "--out", str(tmp_path / "o")])
    except SystemExit as e:  # argparse's own errors (a value that is not a number)
        code = e.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and what in err[0]
    assert not (tmp_path / "o").exists()


def test_bad_library_input_is_named():
    m = catalog.load("planar")
    with pytest.raises(ModelError, match="duration must be a number"):
        simulate(m, "soon", progress=False)
    with pytest.raises(ModelError, match="initial q must be finite"):
        simulate(m, 0.01, time_step=1e-4, initial_q=[np.nan] * m.dof, progress=False)
    with pytest.raises(ModelError, match="initial v has 3 entries"):
        simulate(m, 0.01, time_step=1e-4, initial_v=[0.0] * 3, progress=False)
    with pytest.raises(ModelError, match="integrator must be one of"):
        simulate(m, 0.01, time_step=0.0, integrator="magic", progress=False)
    with pytest.raises(ModelError, match="integrator accuracy must be positive"):
        simulate(m, 0.01, time_step=0.0, accuracy=0.0, progress=False)


@pytest.mark.parametrize("where, what", [("out", "--out"), ("record", "--record")])
def test_an_unwritable_output_fails_before_the_run(tmp_path, capsys, where, what):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = blocker if where == "out" else tmp_path / "o"
    argv = ["simulate", "planar", "--duration", "1", "--out", str(out)]
    if where == "record":
        argv += ["--record", str(blocker / "replay.html")]
    code = main(argv + ["--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and what in err[0] and "a_file" in err[0]
    assert not (tmp_path / "o").exists()


def test_s3_settles_back_to_its_prestressed_equilibrium():
    """Released 1 mrad/mm away from it, the damped S3 simplex returns to the model configuration.

    Bilateral cables: every mode is damped by the cables, the nodes come back to 2.4e-8 m (the offset of
    the bilateral equilibrium: the author's cross-diagonals are 15 nm too long). Tension-only: the
    cross-diagonals are slack at rest, their mode is a prestress-only mechanism with no linear damping,
    and it decays only while they snap taut: slower, but it does settle."""
    m = catalog.load("s3-simplex")
    kin = Kinematics(m)
    q_init = kin.q0 + 1e-3 * np.random.default_rng(0).standard_normal(m.dof)
    r = simulate(m, 0.5, bilateral=True, initial_q=q_init, progress=False)
    assert np.abs(kin.node_positions(r.q[-1]) - m.positions()).max() < 1e-7
    r = simulate(m, 2.0, bilateral=False, initial_q=q_init, progress=False)
    half = len(r.t) // 2
    assert np.abs(kin.node_positions(r.q[-1]) - m.positions()).max() < 2e-5
    assert np.abs(r.v[-1]).max() < 0.2 * np.abs(r.v[half]).max()


def test_explicit_step_limit_is_sharp():
    """The discrete plant's limit omega dt < 2 (sqrt(1 + zeta^2) - zeta) (symplectic Euler on the explicit
    cable forces) against Drake itself: the planar example (one mode, exactly linear about its
    equilibrium at 1e-4 rad) decays at 0.98 of the limit and grows at 1.02 of it."""
    m = catalog.load("planar")
    lim = step_limit(m)
    modes, _ = multibody_modes(m, bilateral=True)
    w, z = 2 * math.pi * modes.frequencies_Hz[0], modes.damping_ratios[0]
    assert lim.limit == pytest.approx(2 * (math.sqrt(1 + z * z) - z) / w, rel=1e-12)
    assert lim.stable == min(1e-3, 1 / w, 0.9 * lim.limit) and lim.stable < lim.limit
    q0 = Kinematics(m).q0
    growth = []
    for f in (0.98, 1.02):
        dt = f * lim.limit
        r = simulate(m, 400 * dt, time_step=dt, initial_q=q0 + 1e-4, progress=False, log_period=dt, force=True)
        x = np.abs(r.q[:, 0] - q0[0])
        growth.append(x[-40:].max() / 1e-4)   # last 40 steps against the start
    assert growth[0] < 1e-3 and growth[1] > 1e2


def test_a_step_above_the_limit_is_refused_unless_forced(tmp_path, capsys):
    out = tmp_path / "o"
    code, res = _run_cli(capsys, "s3-simplex", "--duration", "0.1", "--time-step", "1", "--out", str(out))
    err = res.err.strip().splitlines()
    assert code == 2 and len(err) == 1 and not out.exists()
    limit = step_limit(catalog.load("s3-simplex"))
    assert f"explicit stability limit {limit.limit:.3g} s" in err[0] and "--force" in err[0]
    assert f"--time-step auto ({limit.stable:.3g} s)" in err[0]
    code, res = _run_cli(capsys, "s3-simplex", "--duration", "0.1", "--time-step", "1", "--force", "--out", str(out))
    s = json.loads(res.out)["settings"]
    assert code == 0 and s["forced"] is True and s["step_limit"] == pytest.approx(limit.limit)


def test_library_refuses_integrator_settings_on_a_discrete_plant():
    with pytest.raises(ModelError, match="integrator set the continuous plant"):
        simulate(catalog.load("planar"), 0.01, integrator="runge_kutta2", progress=False)


def test_summary_records_every_setting(tmp_path, capsys):
    out = tmp_path / "o"
    code, _ = _run_cli(capsys, "s3-simplex", "--duration", "0.01", "--perturb", "-1e-3", "--out", str(out))
    assert code == 0
    d = json.loads((out / "summary.json").read_text())
    s = d["settings"]
    assert s["perturb"] == -1e-3 and "-0.001 (rad or m) on every coordinate" in s["initial_state"]
    q0 = Kinematics(catalog.load("s3-simplex")).q0
    assert np.allclose(s["initial_q"], q0 - 1e-3, atol=1e-15)
    # every flag as given (not given: None or its off value), whatever flags the command has
    given = build_parser().parse_args(["simulate", "s3-simplex", "--json", "--no-progress", "--duration", "0.01",
                                       "--perturb", "-1e-3", "--out", str(out)])
    assert d["command_line"] == {k: v for k, v in vars(given).items() if not k.startswith("_") and k != "func"}
    assert d["command_line"]["duration"] == 0.01 and d["command_line"]["time_step"] is None


def test_divergence_names_the_perturbation_when_the_step_was_automatic(tmp_path, capsys):
    code, res = _run_cli(capsys, "s3-simplex", "--duration", "0.01", "--perturb", "10", "--out", str(tmp_path / "o"))
    err = res.err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "diverged" in err[0] and "likely cause is the start" in err[0] and "start closer to the equilibrium" in err[0]
    assert "use a smaller one" not in err[0]


def test_outputs_are_checked_before_any_work(tmp_path, capsys, monkeypatch):
    """An output folder that cannot be written (here /proc, where nothing can be made) fails at once, for
    every command with an output option, and nothing is computed first."""
    if not Path("/proc").is_dir():
        pytest.skip("needs /proc")

    def boom(*a, **k):
        raise AssertionError("the run started before the output was checked")

    monkeypatch.setattr(tensdrake.diagrams.simulation, "simulate", boom)
    monkeypatch.setattr(tensdrake.diagrams.vibration_plants, "operating_point", boom)
    for argv, flag in ((["simulate", "s3-simplex", "--duration", "1", "--out", "/proc/nope"], "--out"),
                       (["simulate", "s3-simplex", "--duration", "1", "--record", "/proc/r.html", "--out",
                         str(tmp_path / "o")], "--record"),
                       (["plant", "manipulator", "--out", "/proc/x.npz"], "--out")):
        code = main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and err[0].startswith(f"tensdrake {argv[0]}: error: {flag}")
        assert "cannot be written" in err[0]
        assert "no such file" not in err[0]          # /proc's errno, which reads as if the folder were missing
    assert not (tmp_path / "o").exists() and not [p for p in tmp_path.iterdir()]
