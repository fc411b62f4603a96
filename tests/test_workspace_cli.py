"""``kinchain workspace``: the summary agrees with the map file it writes; errors are one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinchain import models, workspace
from kinchain.cli import main


def test_reachability_json_matches_the_written_map(tmp_path, capsys):
    out = tmp_path / "m.npz"
    assert main(["workspace", "planar2", "--samples", "20000", "--voxel", "0.25", "--workers", "1",
                 "--no-manipulability", "-o", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    m = workspace.WorkspaceMap.load(out, robot=models.planar(2))
    assert s["samples"] == 20000 == int(m.counts.sum())
    assert s["reachable_voxels"] == int(m.reachable.sum())
    assert s["volume"] == pytest.approx(m.reachable.sum() * 0.25**3)
    # the same call from Python gives the same map
    again = workspace.reachability(models.planar(2), 20000, voxel=0.25, manipulability=False, workers=1)
    np.testing.assert_array_equal(again.counts, m.counts)


def test_capability_line_and_picture(tmp_path, capsys):
    png = tmp_path / "c.png"
    assert main(["workspace", "puma560", "--capability", "--samples", "20000", "--voxel", "0.3",
                 "--directions", "6", "--rolls", "2", "--workers", "1", "--plot", str(png)]) == 0
    line = capsys.readouterr().out.strip()
    c = workspace.capability(models.puma560(), voxel=0.3, directions=6, rolls=2, envelope=20000, workers=1)
    assert line.startswith("puma560: reachable volume")
    assert f"solved {c.ik_solved:,} of {c.ik_tried:,} problems in {int(c.tried.sum())} voxels" in line
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, match", [
    (["--voxel", "0"], "`voxel` must be finite and > 0"),
    (["--samples", "-5"], "`samples` must be an int >= 1"),
    (["--resume"], "--resume needs -o"),
])
def test_errors_are_one_line(capsys, argv, match):
    assert main(["workspace", "planar2", "--workers", "1", *argv]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("kinchain workspace: error:")
    assert match in err
