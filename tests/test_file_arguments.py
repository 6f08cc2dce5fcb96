"""Every argument that names a file or a folder, given what a user can give there (missing, a folder, empty,
truncated, binary, another format; an output that cannot be written): one line naming the argument, exit
2, before any work (every case here fails within the argument checks; none linearises or simulates)."""

from pathlib import Path

import pytest

from tensdrake import catalog, io
from tensdrake.cli import main

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

BAD_INPUTS = ("missing", "folder", "empty", "truncated", "binary", "text")


def _bad_input(tmp_path: Path, kind: str, ext: str) -> str:
    good = {".yaml": io.dump_yaml(catalog.load("planar")), ".npz": "", ".csv": "cable,xtilt\n1,"}[ext]
    p = tmp_path / f"{kind}{ext}"
    if kind == "folder":
        p.mkdir()
    elif kind == "empty":
        p.write_text("")
    elif kind == "truncated":
        p.write_bytes(good[:len(good) // 2].encode() if ext != ".npz" else b"PK\x03\x04\x14\x00\x00")
    elif kind == "binary":
        p.write_bytes(b"\x00\xff\xfe\x01" * 50)
    elif kind == "text":
        p.write_text("hello world\n")
    return str(p)


INPUTS = [
    (["info", "{}"], ".yaml", "STRUCTURE"),
    (["simulate", "manipulator", "--scenario", "{}", "--out", "{out}"], ".yaml", "scenario"),
    (["tune", "manipulator", "--plants", "{}"], ".npz", "plants"),           # the study's own words
    (["tune", "manipulator", "--plant", "pa2", "--trajectory-stroke", "60", "--loop-tensions", "{}"], ".npz",
     "loop tensions"),
    (["place", "s3-simplex", "--criterion", "sensitivity", "--n", "2", "--table", "{}"], ".csv", "response table"),
    # a scenario file wherever one is taken
    (["demo", "--scenario", "{}", "--out", "{out}"], ".yaml", "scenario"),
    (["experiment", "attenuation", "--scenario", "{}", "--out", "{out}"], ".yaml", "scenario"),
    (["experiment", "faults", "--scenario", "{}", "--out", "{out}"], ".yaml", "scenario"),
    (["modes", "manipulator", "--time", "1.0", "--scenario", "{}"], ".yaml", "scenario"),
    (["plant", "manipulator", "--scenario", "{}"], ".yaml", "scenario"),
    (["trajectory", "manipulator", "--time", "1.0", "--scenario", "{}"], ".yaml", "scenario"),
    (["tune", "manipulator", "--scenario", "{}"], ".yaml", "scenario"),
    (["settle", "{}", "--out", "{out}.yaml"], ".yaml", "STRUCTURE"),
    (["formfind", "{}", "--out", "{out}.yaml"], ".yaml", "STRUCTURE"),
]


def _run(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


@pytest.mark.parametrize("argv, ext, names", INPUTS, ids=[a[0] + " " + n for a, _, n in INPUTS])
@pytest.mark.parametrize("kind", BAD_INPUTS)
def test_a_bad_input_file_is_one_line(tmp_path, capsys, argv, ext, names, kind):
    path = _bad_input(tmp_path, kind, ext)
    code, err = _run(capsys, [a.replace("{}", path).replace("{out}", str(tmp_path / "o")) for a in argv])
    assert code == 2 and len(err) == 1, err
    assert path in err[0] and (names == "STRUCTURE" or names in err[0]), err[0]
    assert "Errno" not in err[0] and "pickle" not in err[0]
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.yaml").exists()


OUTPUTS = [
    (["simulate", "planar", "--duration", "0.01", "--out", "{}"], "", "--out"),
    (["simulate", "planar", "--duration", "0.01", "--record", "{}", "--out", "{out}"], ".html", "--record"),
    (["plant", "manipulator", "--out", "{}"], ".npz", "--out"),
    (["tune", "manipulator", "--plot", "{}"], "", "--plot"),
    (["place", "s3-simplex", "--criterion", "sensitivity", "--n", "2", "--plot", "{}"], ".png", "--plot"),
    (["experiment", "attenuation", "--disturbance", "pulse", "--out", "{}"], "", "--out"),
    (["experiment", "faults", "--out", "{}"], "", "--out"),
    (["demo", "--out", "{}"], "", "--out"),
    (["export", "manipulator", "--out", "{}"], ".yaml", "--out"),
    (["settle", "planar", "--out", "{}"], ".yaml", "--out"),
    (["formfind", "planar", "--out", "{}"], ".yaml", "--out"),
    (["tune", "manipulator", "--scenario-out", "{}"], ".yaml", "--scenario-out"),
]


@pytest.mark.parametrize("argv, ext, flag", OUTPUTS, ids=[" ".join(a[:1]) + " " + f for a, _, f in OUTPUTS])
@pytest.mark.parametrize("kind", ["unwritable", "a file on the way"])
def test_an_output_that_cannot_be_written_is_one_line(tmp_path, capsys, argv, ext, flag, kind):
    if kind == "unwritable":
        if not Path("/proc").is_dir():
            pytest.skip("needs /proc (a folder nobody can write, root included)")
        path = f"/proc/x{ext}"
    else:
        (tmp_path / "f").write_text("a file")
        path = str(tmp_path / "f" / f"x{ext}") if ext else str(tmp_path / "f")
    code, err = _run(capsys, [a.replace("{}", path).replace("{out}", str(tmp_path / "o")) for a in argv])
    assert code == 2 and len(err) == 1, err
    assert f"error: {flag}: " in err[0] and ("cannot be" in err[0] or "not a directory" in err[0]), err[0]
    assert not (tmp_path / "o").exists()
