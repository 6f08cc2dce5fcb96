"""Meshcat: bodies through MeshcatVisualizer, cables as recorded unit objects (transform + scale), one
self-contained HTML replay. The HTML is decoded here (its commands are base64 msgpack) and the cable
tracks are compared with the simulation's own log."""

import base64
import json
import re
import struct

import numpy as np
import pytest
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.framework import DiagramBuilder

from tensdrake import catalog
from tensdrake.cli import cmd_simulate, main
from tensdrake.diagrams.equilibrium import home_rest_lengths
from tensdrake.diagrams.plant import build_diagram, build_plant
from tensdrake.diagrams.simulation import simulate
from tensdrake.kinematics import Kinematics
from tensdrake.systems.cable_visuals import CableVisuals, tension_rgba

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

FPS = 64.0


# -- a minimal msgpack reader (the subset meshcat writes) ------------------------------------------
def _unpack(b, i=0):
    t = b[i]
    if t <= 0x7F:
        return t, i + 1
    if 0x80 <= t <= 0x8F:
        return _seq(b, i + 1, t & 0x0F, True)
    if 0x90 <= t <= 0x9F:
        return _seq(b, i + 1, t & 0x0F, False)
    if 0xA0 <= t <= 0xBF:
        n = t & 0x1F
        return b[i + 1:i + 1 + n].decode(), i + 1 + n
    if t >= 0xE0:
        return t - 0x100, i + 1
    simple = {0xC0: None, 0xC2: False, 0xC3: True}
    if t in simple:
        return simple[t], i + 1
    if t in (0xC4, 0xC5, 0xC6, 0xD9, 0xDA, 0xDB):  # bin / str with 1, 2, 4-byte lengths
        w = {0xC4: 1, 0xC5: 2, 0xC6: 4, 0xD9: 1, 0xDA: 2, 0xDB: 4}[t]
        n = int.from_bytes(b[i + 1:i + 1 + w], "big")
        s = i + 1 + w
        raw = bytes(b[s:s + n])
        return (raw if t <= 0xC6 else raw.decode()), s + n
    if t in (0xC7, 0xC8, 0xC9):
        w = {0xC7: 1, 0xC8: 2, 0xC9: 4}[t]
        n = int.from_bytes(b[i + 1:i + 1 + w], "big")
        s = i + 2 + w
        return ("ext", bytes(b[s:s + n])), s + n
    if 0xD4 <= t <= 0xD8:
        n = 1 << (t - 0xD4)
        return ("ext", bytes(b[i + 2:i + 2 + n])), i + 2 + n
    if t == 0xCA:
        return struct.unpack(">f", b[i + 1:i + 5])[0], i + 5
    if t == 0xCB:
        return struct.unpack(">d", b[i + 1:i + 9])[0], i + 9
    if 0xCC <= t <= 0xD3:
        w = 1 << ((t - 0xCC) % 4)
        return int.from_bytes(b[i + 1:i + 1 + w], "big", signed=t >= 0xD0), i + 1 + w
    if t in (0xDC, 0xDD, 0xDE, 0xDF):
        w = 2 if t in (0xDC, 0xDE) else 4
        return _seq(b, i + 1 + w, int.from_bytes(b[i + 1:i + 1 + w], "big"), t >= 0xDE)
    raise ValueError(f"msgpack type {t:#x}")


def _seq(b, i, n, is_map):
    out = {} if is_map else []
    for _ in range(n):
        k, i = _unpack(b, i)
        if is_map:
            out[k], i = _unpack(b, i)
        else:
            out.append(k)
    return out, i


def html_commands(html: str) -> list[dict]:
    cmds = []
    for m in re.finditer(r'fetch\("data:application/octet-binary;base64,', html):
        end = html.index('"', m.end())
        cmds.append(_unpack(base64.b64decode(html[m.end():end]))[0])
    return cmds


def animation_tracks(html: str) -> dict[str, dict[str, list]]:
    """path -> track name -> [(frame, value)]."""
    anims = [c for c in html_commands(html) if c.get("type") == "set_animation"]
    assert len(anims) == 1
    return {a["path"]: {t["name"]: [(k["time"], k["value"]) for k in t["keys"]] for t in a["clip"]["tracks"]}
            for a in anims[0]["animations"]}


# -- the recorded run ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def s3_run():
    m = catalog.load("s3-simplex")
    kin = Kinematics(m)
    q_init = kin.q0 + 0.01 * np.random.default_rng(5).standard_normal(m.dof)
    meshcat = Meshcat(MeshcatParams(port=0))
    # log at the recording's frame rate, so every frame has its logged state to compare with
    res = simulate(m, 0.1, time_step=1e-4, meshcat=meshcat, record=True, progress=False, initial_q=q_init,
                   log_period=1.0 / FPS)
    return m, kin, res


def test_recording_holds_every_cable_with_transform_and_scale_tracks(s3_run):
    m, kin, res = s3_run
    tracks = animation_tracks(res.html)
    frames = {round(t * FPS): i for i, t in enumerate(res.t)}
    checked = 0
    for j, c in enumerate(m.cables):
        tr = tracks[f"/cables/{c.name}"]
        assert {".position", ".quaternion", ".scale"} <= set(tr)
        assert len(tr[".scale"]) == len(res.t) >= 6  # 0.1 s at 64 frames/s
        ij = m.cable_node_indices()[j]
        for (frame, scale), (_, pos) in zip(tr[".scale"], tr[".position"]):
            i = frames[frame]
            # the drawn length and midpoint are the logged length / the numpy kinematics at the logged q
            assert scale[:2] == [1.0, 1.0]
            assert scale[2] == pytest.approx(res.lengths[i, j], abs=1e-12)
            x = kin.node_positions(res.q[i])
            assert np.allclose(pos, 0.5 * (x[ij[0]] + x[ij[1]]), atol=1e-12)
            checked += 1
    assert checked >= 12 * 6
    # the struts are animated by MeshcatVisualizer in the same recording
    for s in m.struts:
        assert ".position" in tracks[f"/drake/visualizer/{s.name}"]


def test_slack_cables_are_drawn_differently(s3_run):
    # At the start three S3 cables carry no tension (see test_equilibrium); the recording's first
    # frame shows exactly one child per cable: "slack" for those, a taut colour bin for the others.
    m, kin, res = s3_run
    tracks = animation_tracks(res.html)
    for j, c in enumerate(m.cables):
        shown = [p.rsplit("/", 1)[1] for p, tr in tracks.items() if p.startswith(f"/cables/{c.name}/")
                 and tr[".visible"][0] == (0, True)]
        assert len(shown) == 1
        assert (shown[0] == "slack") == (res.tensions[0, j] == 0.0)
        if res.tensions[0, j] > 0:
            assert shown[0].startswith("taut")


def test_html_is_self_contained(s3_run):
    html = s3_run[2].html
    assert not re.search(r"<script[^>]*\bsrc=", html)  # every script inline
    assert "/cables/C1" in str(html_commands(html))


def test_cli_record_writes_the_replay(tmp_path, capsys):
    out = tmp_path / "replay.html"
    assert main(["simulate", "planar", "--duration", "0.05", "--record", str(out), "--out", str(tmp_path / "run"),
                 "--no-progress", "--json"]) == 0
    tracks = animation_tracks(out.read_text())
    assert {".position", ".scale"} <= set(tracks["/cables/e2"])


def test_colours_and_bad_arguments():
    assert (tension_rgba(0.0).r(), tension_rgba(0.0).b()) == (0.0, 1.0)  # blue
    assert (tension_rgba(1.0).r(), tension_rgba(1.0).b()) == (1.0, 0.0)  # red
    mp = build_plant(DiagramBuilder(), catalog.load("planar"))
    meshcat = Meshcat(MeshcatParams(port=0))
    with pytest.raises(ValueError, match="cable names"):
        CableVisuals(meshcat, mp.attachments, ["only-one"])
    with pytest.raises(ValueError, match="tension_scale"):
        CableVisuals(meshcat, mp.attachments, ["a", "b"], tension_scale=-1.0)


def test_forced_publish_shows_a_pose_without_simulating():
    # The manipulator at home, drawn once: each cable's live scale is its length at home (1e-12 m).
    m = catalog.load("manipulator")
    op = home_rest_lengths(m)
    meshcat = Meshcat(MeshcatParams(port=0))
    md = build_diagram(m, rest_lengths=op.rest_lengths, bilateral=True, meshcat=meshcat)
    md.diagram.ForcedPublish(md.diagram.CreateDefaultContext())
    scales = {c["path"]: c["value"] for c in html_commands(meshcat.StaticHtml())
              if c.get("type") == "set_property" and c.get("property") == "scale"}
    for c, L in zip(m.cables, m.cable_lengths()):
        assert scales[f"/cables/{c.name}"][2] == pytest.approx(L, abs=1e-12)
    assert meshcat.HasPath("/drake/visualizer/upper")


def test_more_bad_visual_arguments():
    mp = build_plant(DiagramBuilder(), catalog.load("planar"))
    meshcat = Meshcat(MeshcatParams(port=0))
    with pytest.raises(ValueError, match="n_bins must be a positive int"):
        CableVisuals(meshcat, mp.attachments, ["a", "b"], n_bins=0)
    with pytest.raises(ValueError, match="radius must be positive"):
        CableVisuals(meshcat, mp.attachments, ["a", "b"], radius=-0.01)


def test_view_frames_the_structure_and_hides_the_axes(s3_run):
    """A person opening the replay sees the structure, not a speck at the origin: the camera is aimed at
    the node bounding box, and the origin axes (a blue line, easily taken for a cable) are hidden."""
    m, _, res = s3_run
    cmds = html_commands(res.html)
    axes = [c for c in cmds if c.get("type") == "set_property" and c.get("path", "").endswith("/Axes")]
    assert any(c.get("property") == "visible" and c.get("value") is False for c in axes)
    # the ground grid (z = 0, where nothing stands) showed edge-on across the top platform: hidden
    grid = [c for c in cmds if c.get("type") == "set_property" and c.get("path", "").endswith("/Grid")]
    assert any(c.get("property") == "visible" and c.get("value") is False for c in grid)
    camera = [c["value"] for c in cmds if c.get("type") == "set_property" and c.get("property") == "position"
              and str(c.get("path", "")).startswith("/Cameras/default")]
    assert camera, "no camera position in the recording"
    # about one structure size away (meshcat's camera frame is y-up, so compare distances only)
    x = m.positions()
    size = np.linalg.norm(x.max(axis=0) - x.min(axis=0))
    target = 0.5 * (x.max(axis=0) + x.min(axis=0))
    dist = np.linalg.norm(np.array(camera[-1]) - target[[0, 2, 1]] * [1, 1, -1])
    assert 0.5 * size < dist < 2.0 * size


def test_cli_perturb_starts_displaced(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "s3-simplex", "--duration", "0.02", "--perturb", "1e-3", "--out", str(out),
                 "--no-progress", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["settings"]["initial_state"] == "model configuration + 0.001 (rad or m) on every coordinate at rest"
    assert d["settings"]["perturb"] == 1e-3 and d["command_line"]["perturb"] == 1e-3
    z = np.load(out / "timeseries.npz")
    assert np.abs(np.diff(z["q"], axis=0)).max() > 1e-6   # it moves (at rest it would not)
    assert main(["simulate", "s3-simplex", "--duration", "0.02", "--perturb", "nan", "--out", str(out)]) == 2


def test_meshcat_wait_replays_the_recording_until_ctrl_c(tmp_path, capsys, monkeypatch):
    """--meshcat --wait: after the run the server stays up, looping the recording, until Ctrl-C, which
    ends the command normally (exit 0: the results are written by then)."""
    seen, waits = {}, []
    replay = cmd_simulate._replay_until_interrupted

    def spy(meshcat, poll_s=0.5):
        seen["meshcat"] = meshcat
        replay(meshcat, poll_s)

    def sleep(s):   # the user presses Ctrl-C during the third wait
        waits.append(s)
        if len(waits) == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(cmd_simulate, "_replay_until_interrupted", spy)
    monkeypatch.setattr(cmd_simulate, "_sleep", sleep)
    out = tmp_path / "run"
    assert main(["simulate", "planar", "--duration", "0.05", "--meshcat", "--wait", "--out", str(out),
                 "--no-progress"]) == 0
    assert len(waits) == 3 and (out / "summary.json").exists()
    err = capsys.readouterr().err
    assert "until Ctrl-C" in err and "Traceback" not in err
    rec = seen["meshcat"].get_mutable_recording()
    assert rec.loop_mode() == rec.LoopMode.kLoopRepeat and rec.repetitions() >= 1_000_000 and rec.autoplay()
    # the recording holds the run: the planar strut's track spans the simulated time
    tracks = animation_tracks(seen["meshcat"].StaticHtml())
    assert max(f for f, _ in tracks["/cables/e2"][".scale"]) == pytest.approx(0.05 * FPS, abs=1)


def test_wait_needs_meshcat(tmp_path, capsys):
    assert main(["simulate", "planar", "--duration", "0.05", "--wait", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--meshcat" in err and not (tmp_path / "o").exists()


def test_meshcat_without_wait_says_the_server_closes(tmp_path, capsys):
    assert main(["simulate", "planar", "--duration", "0.02", "--meshcat", "--out", str(tmp_path / "o"),
                 "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "Meshcat at http" in err and "--wait keeps it up" in err
