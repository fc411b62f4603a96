"""kinchain.view without a browser: the page's data, its assets, errors, notebooks, the CLI.

The browser half (FK in the page, sliders, playback, IK, requests) is tests/test_view_browser.py.
"""

from __future__ import annotations

import html as _html
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from kinchain import models, traj, view
from kinchain.cli import main


def _data(page: str) -> dict:
    found = re.search(r'<script type="application/json" id="kc-data">(.*?)</script>', page, re.DOTALL)
    assert found is not None, "no data blob in the page"
    return json.loads(found.group(1))


def test_page_is_self_contained_and_small(lecture_arm):
    page = view.html(lecture_arm)
    assert len(page.encode()) < 1_500_000
    # no external resource of any kind: every <script> is inline, no src/href to load
    assert not re.search(r"<(script|link|img|iframe)[^>]*\s(src|href)=", page, re.IGNORECASE)
    assert "default-src 'none'" in page                       # the page forbids network access itself
    assert page.count("</script>") == 3                        # renderer, data, kinchain.js


def test_names_cannot_break_out_of_the_page():
    from kinchain import Link, SerialRobot
    evil = "</script><!--<script>alert(1)</script>"
    robot = SerialRobot([Link(a=1.0, name=evil)], name=evil, configs={evil: [0.0]})
    page = view.html(robot)
    assert "alert(1)</script>" not in page and page.count("</script>") == 3
    d = _data(page)
    assert d["name"] == evil and d["jointNames"] == [evil] and list(d["configs"]) == [evil]


def test_chain_serialized_exactly(lecture_arm):
    """Floats survive as 17 significant digits: the page's chain is bit-equal to robot.chain."""
    for robot in (lecture_arm, models.panda(), models.stanford()):
        d = _data(view.html(robot))["chain"]
        ch = robot.chain
        np.testing.assert_array_equal(np.array(d["pre"]).reshape(-1, 4, 4), ch.pre)
        np.testing.assert_array_equal(np.array(d["post"]).reshape(-1, 4, 4), ch.post)
        np.testing.assert_array_equal(np.array(d["base"]).reshape(4, 4), ch.base)
        np.testing.assert_array_equal(np.array(d["tool"]).reshape(4, 4), ch.tool)
        np.testing.assert_array_equal(d["axis"], ch.axis)
        np.testing.assert_array_equal(d["qoffset"], ch.qoffset)
        assert d["prismatic"] == ch.prismatic.tolist()


def test_start_configuration_and_degrees(lecture_arm):
    d = _data(view.html(lecture_arm, [10, -90, 0, 45], degrees=True))
    np.testing.assert_allclose(d["q"], np.deg2rad([10, -90, 0, 45]), rtol=0, atol=1e-15)
    assert _data(view.html(lecture_arm))["q"] == lecture_arm.configs["home"].tolist()
    move = traj.cubic(lecture_arm.configs["shown"], lecture_arm.configs["home"], 7)
    d = _data(view.html(lecture_arm, trajectory=move))
    assert d["q"] == move.q[0].tolist() and d["trajectory"]["t"] == move.t.tolist()
    np.testing.assert_array_equal(d["trajectory"]["q"], move.q)


def test_slider_ranges_within_limits():
    scara = models.scara()
    d = _data(view.html(scara))
    lim = scara.qlim
    rng = np.array(d["range"])
    finite = np.isfinite(lim)
    np.testing.assert_array_equal(rng[finite], lim[finite])
    assert np.all(np.isfinite(rng)) and np.all(rng[:, 0] < rng[:, 1])
    assert d["revolute"] == scara.revolute.tolist()


def test_dh_table_from_links(puma):
    d = _data(view.html(puma))["dh"]
    assert d["convention"] == "standard" and len(d["rows"]) == puma.n
    alpha = [float(r[4]) for r in d["rows"]]
    np.testing.assert_allclose(alpha, np.rad2deg([lk.alpha for lk in puma.links]), atol=1e-4)


@pytest.mark.parametrize("q, match", [
    ([0, 0, 0], r"`q` must have shape \(4,\) for lecture_arm"),
    ([0, 0, np.nan, 0], r"`q` must be finite"),
])
def test_bad_q(lecture_arm, q, match):
    with pytest.raises(ValueError, match=match):
        view.html(lecture_arm, q)


def test_bad_trajectory(lecture_arm):
    with pytest.raises(ValueError, match=r"`trajectory` must have shape \(N, 4\)"):
        view.html(lecture_arm, trajectory=np.zeros((5, 3)))
    bad = traj.cubic(np.zeros(4), np.ones(4), 5)
    with pytest.raises(ValueError, match=r"`trajectory.t` must hold 5 finite"):
        view.html(lecture_arm, trajectory=type("T", (), {"t": bad.t[::-1], "q": bad.q})())
    with pytest.raises(TypeError, match=r"`q` must be numbers"):
        view.html(lecture_arm, "abc")


def test_missing_renderer_names_the_extra(monkeypatch, lecture_arm):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "meshcat" else real(name, *a))
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'kinchain\[view\]'"):
        view.html(lecture_arm)


def test_renderer_located_without_importing_meshcat():
    code = ("import sys; from kinchain import models, view; view.html(models.planar(2)); "
            "print(','.join(m for m in ('meshcat', 'zmq', 'tornado', 'IPython') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_show_is_an_srcdoc_iframe(lecture_arm):
    shown = view.show(lecture_arm, height=400)
    frame = shown._repr_html_()
    assert frame.startswith('<iframe class="kinchain-view" srcdoc="') and "height: 400px" in frame
    srcdoc = re.search(r'srcdoc="([^"]*)"', frame).group(1)
    assert _html.unescape(srcdoc) == shown.html == view.html(lecture_arm)


def test_notebook_displays_the_page(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("from kinchain import models, view\nview.show(models.planar(3))")]
    nbclient.NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
                            ).execute()
    outputs = nb.cells[0].outputs
    html_out = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert len(html_out) == 1
    page = _html.unescape(re.search(r'srcdoc="([^"]*)"', html_out[0]).group(1))
    d = _data(page)
    assert d["n"] == 3 and d["name"] == models.planar(3).name


# -- kinchain view -------------------------------------------------------------------------------
def test_cli_writes_page(tmp_path, capsys, lecture_arm):
    out = tmp_path / "arm.html"
    assert main(["view", "lecture_arm", "0", "-90", "0", "0", "--deg", "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    np.testing.assert_allclose(_data(out.read_text())["q"], np.deg2rad([0, -90, 0, 0]), atol=1e-15)
    assert main(["view", "lecture_arm", "shown", "-o", str(out)]) == 0
    assert _data(out.read_text())["q"] == lecture_arm.configs["shown"].tolist()


def test_cli_plays_a_traj_csv(tmp_path, capsys, lecture_arm):
    csv = tmp_path / "move.csv"
    assert main(["traj", "lecture_arm", "--from", "home", "--to", "0", "-45", "30", "90", "--deg",
                 "--steps", "9", "-o", str(csv)]) == 0
    out = tmp_path / "move.html"
    assert main(["view", "lecture_arm", "--traj", str(csv), "--deg", "-o", str(out)]) == 0
    d = _data(out.read_text())
    want = traj.quintic(np.zeros(4), np.deg2rad([0, -45, 30, 90]), 9)
    np.testing.assert_allclose(d["trajectory"]["q"], want.q, atol=1e-12)
    np.testing.assert_allclose(d["trajectory"]["t"], want.t, atol=1e-15)


def test_cli_open_uses_the_browser(tmp_path, capsys, monkeypatch):
    import webbrowser
    opened = []
    monkeypatch.setattr(webbrowser, "open", lambda url: opened.append(url) or True)
    out = tmp_path / "p.html"
    assert main(["view", "planar2", "-o", str(out), "--open"]) == 0
    assert opened == [out.resolve().as_uri()] and out.exists()


@pytest.mark.parametrize("argv, match", [
    (["view", "lecture_arm", "1", "2"], r"Q must be 4 joint values for lecture_arm"),
    (["view", "no_such_arm"], r"unknown robot 'no_such_arm'"),
    (["view", "lecture_arm", "--traj", "missing.csv"], r"--traj file 'missing.csv' does not exist"),
    (["view", "lecture_arm", "--traj", "{bad}"], r"must be a `kinchain traj` CSV for 4 joints"),
])
def test_cli_bad_input_one_line(tmp_path, capsys, argv, match):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q1,q2\n0,0,0\n")
    argv = [str(bad) if a == "{bad}" else a for a in argv]
    assert main(argv + ["-o", str(tmp_path / "x.html")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("kinchain view: error: ")
    assert re.search(match, err)
    assert not (tmp_path / "x.html").exists()
