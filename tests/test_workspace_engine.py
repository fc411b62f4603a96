"""The local engines of kinchain.workspace: threads by default (scripts need no __main__ guard), same maps."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np

from kinchain import models, workspace

SRC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src")


def test_a_script_without_main_guard_runs_once_with_default_workers(tmp_path):
    script = tmp_path / "unguarded_map.py"
    script.write_text(textwrap.dedent("""\
        import os
        from kinchain import models, workspace
        c = workspace.capability(models.puma560(), 0.3, directions=6, rolls=2, envelope=20_000)
        m = workspace.reachability(models.puma560(), 50_000, 0.3, chunk=10_000)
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
    c1, c2 = workspace.capability(puma, 0.3, workers=1, **ckw), workspace.capability(puma, 0.3, **ckw)
    assert c1.done.size > 2                                       # several chunks, so threads really split
    np.testing.assert_array_equal(c1.solved, c2.solved)
