"""`pip install "kinchain[all]"` installs every run-time extra, and a missing one is named in one line."""

from __future__ import annotations

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
# extras that are not needed to run kinchain: tooling, tests, documentation, benchmarks, and `all` itself
NOT_RUN_TIME = {"all", "test", "dev", "docs", "bench"}


def _extras() -> dict:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]


def _expand(extras: dict, name: str, seen=None) -> set:
    """Requirement names of extra `name`, following kinchain[a,b] references."""
    seen = set() if seen is None else seen
    out = set()
    for req in extras[name]:
        m = re.fullmatch(r"kinchain\[([\w,\s-]+)\]", req.strip())
        if m:
            for sub in (s.strip() for s in m.group(1).split(",")):
                assert sub in extras, f"extra {name!r} names kinchain[{sub}], which pyproject.toml does not define"
                if sub not in seen:
                    seen.add(sub)
                    out |= _expand(extras, sub, seen)
        else:
            out.add(re.split(r"[<>=!~;\[ ]", req.strip(), maxsplit=1)[0].lower())
    return out


def test_all_names_every_run_time_extra():
    extras = _extras()
    run_time = sorted(set(extras) - NOT_RUN_TIME)
    # the README's list at the time of writing: a later extra (collision, plan, timing) is caught by the loop
    for name in ("fast", "files", "symbolic", "plot", "traj", "progress", "view", "xacro", "dask"):
        assert name in run_time, name
    in_all = _expand(extras, "all")
    missing = [name for name in run_time if not _expand(extras, name) <= in_all]
    assert not missing, f"`all` must install every run-time extra; it lacks {missing}"


def test_missing_dask_names_the_extra(kinchain_cmd, tmp_path):
    """Without dask.distributed, `kinchain workspace --scheduler` says `pip install 'kinchain[dask]'`."""
    for top in ("distributed", "dask"):   # a stand-in package that fails to import, as an absent one does
        (tmp_path / top).mkdir()
        (tmp_path / top / "__init__.py").write_text(
            f"raise ModuleNotFoundError(\"No module named '{top}'\", name={top!r})\n")
    res = kinchain_cmd("workspace", "planar2", "--samples", "100", "--scheduler", "tcp://127.0.0.1:9",
                       env={"PYTHONPATH": str(tmp_path)})
    assert res.returncode == 1 and res.stdout == ""
    assert res.stderr.splitlines() == ["kinchain workspace: error: this needs dask.distributed, which is not "
                                       "installed: pip install 'kinchain[dask]'."]
