"""The local engines of kinchain.workspace: threads by default (scripts need no __main__ guard), same maps."""

from __future__ import annotations

import inspect
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from kinchain import models, workspace

SRC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src")


def test_a_script_without_main_guard_runs_once_with_default_workers(tmp_path):
    script = tmp_path / "unguarded_map.py"
    script.write_text(textwrap.dedent("""\
        import os
        from kinchain import models, workspace
        c = workspace.capability(models.puma560(), voxel=0.3, directions=6, rolls=2, envelope=20_000)
        m = workspace.reachability(models.puma560(), 50_000, voxel=0.3, chunk=10_000)
        print("RAN", os.getpid(), c.ik_tried, int(m.counts.sum()))
        """))
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("RAN")]
    assert len(lines) == 1 and lines[0].endswith(" 50000")       # the script's body ran once, in one process
    assert "Traceback" not in out.stderr


def test_default_threads_give_the_map_of_one_process():
    puma = models.puma560()
    kw = {"samples": 60_000, "voxel": 0.25, "chunk": 10_000, "directions": 4}
    a, b = workspace.reachability(puma, workers=1, **kw), workspace.reachability(puma, **kw)
    np.testing.assert_array_equal(a.counts, b.counts)
    np.testing.assert_array_equal(a.direction_counts, b.direction_counts)
    np.testing.assert_array_equal(a.manipulability_max, b.manipulability_max)
    ckw = {"directions": 6, "rolls": 2, "envelope": 20_000, "chunk": 600}
    c1, c2 = workspace.capability(puma, voxel=0.3, workers=1, **ckw), workspace.capability(puma, voxel=0.3, **ckw)
    assert c1.done.size > 2                                       # several chunks, so threads really split
    np.testing.assert_array_equal(c1.solved, c2.solved)


# -- one signature rule: `voxel` is a keyword of both maps; the 0.2 positional form warns ------------
def test_voxel_is_a_keyword_of_both_maps_and_the_old_positional_form_warns():
    arm = models.planar(2)
    new = workspace.reachability(arm, 20_000, voxel=0.25, manipulability=False, workers=1)
    with pytest.warns(DeprecationWarning, match=r"reachability\(robot, samples, voxel\): pass `voxel` as a keyword "
                                                r"\(reachability\(robot, samples, voxel=0.25\)\); .*removed in "
                                                r"kinchain 0\.4\.0") as rec:
        old = workspace.reachability(arm, 20_000, 0.25, manipulability=False, workers=1)
    assert rec[0].filename == __file__                     # stacklevel: the warning points at the caller
    np.testing.assert_array_equal(old.counts, new.counts)
    assert old.voxel == 0.25
    puma = models.puma560()
    kw = {"directions": 4, "rolls": 2, "envelope": 20_000, "workers": 1}
    cnew = workspace.capability(puma, voxel=0.4, **kw)
    with pytest.warns(DeprecationWarning, match=r"capability\(robot, voxel\): pass `voxel` as a keyword "
                                                r"\(capability\(robot, voxel=0.4\)\); .*removed in kinchain 0\.4\.0"):
        cold = workspace.capability(puma, 0.4, **kw)
    np.testing.assert_array_equal(cold.solved, cnew.solved)
    assert [p.kind.name for p in inspect.signature(workspace.capability).parameters.values()][1] == "KEYWORD_ONLY"
    assert list(inspect.signature(workspace.reachability).parameters)[:3] == ["robot", "samples", "voxel"]


def test_voxel_given_twice_or_too_many_positionals_is_a_type_error():
    arm = models.planar(2)
    with pytest.raises(TypeError, match=r"reachability\(\) got `voxel` both positionally and as a keyword"):
        workspace.reachability(arm, 1000, 0.2, voxel=0.3)
    with pytest.raises(TypeError, match=r"reachability\(\) takes at most 3 positional arguments \(robot, samples, "
                                        r"voxel\); got 4"):
        workspace.reachability(arm, 1000, 0.2, 0)
    with pytest.raises(TypeError, match=r"capability\(\) takes at most 2 positional arguments \(robot, voxel\)"):
        workspace.capability(arm, 0.2, 10)
