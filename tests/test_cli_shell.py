"""The command line in the shell's words (issue 17 items 5 and 6).

What only a process shows goes through the real `kinchain` command (`kinchain_cmd`): --help, the exit status on a
closed pipe, the browser the environment names; the rest through ``main`` in this process (`kinchain_main`).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

RST = re.compile(r"``|:(?:func|class|meth|mod|attr|data|ref|py:\w+):`|^\s*\.\. \w+::", re.MULTILINE)


def _subcommands():
    from kinchain.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sub.choices


def test_help_texts_carry_no_restructuredtext(kinchain_cmd):
    """Every subcommand's --help (also ones added later) is plain text."""
    res = kinchain_cmd("--help")
    assert res.returncode == 0 and not RST.search(res.stdout), res.stdout
    names = sorted(_subcommands())
    assert {"fk", "ik", "compile", "view", "workspace"} <= set(names)
    for name, sub in _subcommands().items():
        text = sub.format_help()
        assert not RST.search(text), f"kinchain {name} --help:\n{text}"
    # and the real command prints the same
    assert not RST.search(kinchain_cmd("compile", "--help").stdout)


def test_in_process_runner_matches_the_real_command(kinchain_cmd, kinchain_main):
    """`kinchain_main` (``main`` in this process, what most CLI tests use) prints and exits as the real command."""
    for argv in (["fk", "puma560", "0", "0", "0", "0", "0", "400", "--deg"],    # stdout and a warning line
                 ["fk", "puma560", "--bogus"],                                  # argparse's usage error: 2
                 ["fk", "pumaa", "0"]):                                         # kinchain's own error: 1
        real, here = kinchain_cmd(*argv), kinchain_main(*argv)
        assert real.stdout or real.stderr
        assert (here.returncode, here.stdout, here.stderr) == (real.returncode, real.stdout, real.stderr), argv


def test_robots_into_head_exits_quietly():
    """`kinchain robots | head -1`: no `error: [Errno 32] Broken pipe`; status 141 (128 + SIGPIPE) like `yes`."""
    cmd = f"'{sys.executable}' -m kinchain robots | head -1; echo \"status ${{PIPESTATUS[0]}}\""
    for _ in range(3):   # the reader leaves before kinchain's last write: the case the issue met every time
        res = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True,
                             env={**os.environ, "PYTHONPATH": _src()})
        lines = res.stdout.splitlines()
        assert lines[0].split()[:2] == ["name", "joints"] and res.stderr == ""
        assert lines[-1] in ("status 0", "status 141")


def _src():
    import pathlib
    return str(pathlib.Path(__file__).resolve().parents[1] / "src")


def test_open_says_when_no_browser_could_be_opened(kinchain_cmd, tmp_path):
    env = {"BROWSER": "false", "DISPLAY": "", "WAYLAND_DISPLAY": "", "PATH": "/usr/bin:/bin"}
    res = kinchain_cmd("view", "planar2", "-o", tmp_path / "p.html", "--open", env=env)
    assert res.returncode == 0 and (tmp_path / "p.html").exists()
    assert res.stdout.splitlines() == [f"wrote {tmp_path / 'p.html'}"]
    assert res.stderr.splitlines() == [f"kinchain view: no web browser could be opened; open "
                                       f"{(tmp_path / 'p.html').as_uri()} yourself"]


def test_workspace_prints_what_it_wrote(kinchain_main, tmp_path):
    out = tmp_path / "map.npz"
    res = kinchain_main("workspace", "planar2", "--samples", "2000", "--voxel", "0.5", "--workers", "1",
                       "-o", out)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[-1] == f"wrote {out}" and out.exists()
    from kinchain import workspace
    assert workspace.WorkspaceMap.load(out).samples == 2000


def test_ik_suggests_position_only_for_an_arm_with_fewer_than_six_joints(kinchain_main):
    # a point the lecture arm reaches (its FK at a random configuration), with an orientation it cannot have
    from kinchain import models
    arm = models.lecture_arm()
    p = arm.fk(arm.random_q(rng=2))[:3, 3]
    res = kinchain_main("ik", "lecture_arm", "--xyz", *p, "--rpy", "0", "0", "0")
    assert res.returncode == 1 and "NOT solved" in res.stdout
    said = [line for line in res.stderr.splitlines() if not line.startswith("kinchain: compiling")]
    assert said == ["kinchain ik: hint: lecture_arm has 4 joints, too few for an arbitrary "
                    "orientation; the position alone is reachable: add --position-only"]
    ok = kinchain_main("ik", "lecture_arm", "--xyz", *p, "--position-only")
    assert ok.returncode == 0 and "hint" not in ok.stderr
    six = kinchain_main("ik", "puma560", "--xyz", "5", "0", "0")      # out of reach: no hint for 6 joints
    assert six.returncode == 1 and "hint" not in six.stderr


@pytest.mark.parametrize("word", ["planar", "planar3"])
def test_planar_words(kinchain_main, word):
    res = kinchain_main("show", word, "--json")
    import json
    assert res.returncode == 0 and json.loads(res.stdout)["n"] == (2 if word == "planar" else 3)


def test_traj_bspline_through_via_points(kinchain_main):
    """`--kind bspline` (the README's B-splines): through --from, each --via, --to; the same as traj.bspline."""
    import json

    import numpy as np

    from kinchain import models, traj
    res = kinchain_main("traj", "puma560", "--from", "home", "--via", "10", "20", "-30", "0", "40", "0",
                       "--via", "-20", "40", "-10", "30", "0", "60", "--to", "0", "0", "0", "0", "0", "90",
                       "--kind", "bspline", "--steps", "31", "--duration", "3", "--deg", "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    q = np.array(doc["q"])
    points = np.array([[0, 0, 0, 0, 0, 0], [10, 20, -30, 0, 40, 0], [-20, 40, -10, 30, 0, 60], [0, 0, 0, 0, 0, 90]])
    # waypoints at evenly spaced times 0, 1, 2, 3 s: samples 0, 10, 20, 30
    np.testing.assert_allclose(q[[0, 10, 20, 30]], points, atol=1e-9)
    np.testing.assert_allclose(np.array(doc["qd"])[[0, -1]], 0.0, atol=1e-9)     # at rest at both ends
    ref = traj.bspline(np.deg2rad(points), 31, duration=3.0)
    np.testing.assert_allclose(np.deg2rad(q), ref.q, atol=1e-12)
    assert models.puma560().within_limits(ref.q).all()
    bad = kinchain_main("traj", "--from", "0", "--via", "1", "--to", "2")
    assert bad.returncode == 1
    assert bad.stderr.splitlines() == ["kinchain traj: error: `--via` applies to --time-optimal and --kind bspline "
                                       "only."]
    bad = kinchain_main("traj", "--from", "0", "0", "--via", "1", "--to", "2", "2", "--kind", "bspline")
    assert bad.stderr.splitlines() == ["kinchain traj: error: every `--via` must have 2 values like `--from`."]
