"""Shared fixtures: a seeded rng, the lecture's numbers, the test data folder (tests/data)."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

DATA = pathlib.Path(__file__).resolve().parent / "data"


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def data_dir():
    """tests/data: everything the tests read, inside the repository (see tests/data/README.md)."""
    return DATA


@pytest.fixture(scope="session")
def lecture(data_dir):
    """The lecture's worked numbers (tests/data/lecture_examples.json)."""
    return json.loads((data_dir / "lecture_examples.json").read_text())


@pytest.fixture(scope="session")
def urdf_dir(data_dir):
    """Real URDF files with their licences (tests/data/urdf/README.md)."""
    return data_dir / "urdf"


@pytest.fixture(scope="session")
def lecture_arm():
    """The lecture's toy arm (kinchain.models.lecture_arm(), mm). Robots are frozen, so sharing is safe."""
    from kinchain import models

    return models.lecture_arm()


@pytest.fixture(scope="session")
def puma():
    """The standard-DH Puma 560 (kinchain.models.puma560(), m)."""
    from kinchain import models

    return models.puma560()


@pytest.fixture(scope="session")
def ur5():
    """Universal Robots UR5, standard DH (kinchain.models.ur5(), m)."""
    from kinchain import models

    return models.ur5()


@pytest.fixture(scope="session")
def panda():
    """Franka Emika Panda, modified DH with its flange as tool (kinchain.models.panda(), m)."""
    from kinchain import models

    return models.panda()


@pytest.fixture(scope="session")
def kinchain_cmd():
    """Run the real `kinchain` command (``python -m kinchain``, this checkout's package) in a subprocess.

    ``kinchain_cmd(*args, cwd=None, env=None, stdin=None)`` returns the CompletedProcess (text, captured);
    `env` entries are added to this process's environment, ``PYTHONPATH`` entries are put first.
    """
    import os
    import subprocess
    import sys

    src = str(pathlib.Path(__file__).resolve().parents[1] / "src")

    def run(*args, cwd=None, env=None, stdin=None):
        full = dict(os.environ)
        extra = dict(env or {})
        path = [p for p in (extra.pop("PYTHONPATH", None), src, full.get("PYTHONPATH")) if p]
        full.update(extra, PYTHONPATH=os.pathsep.join(path))
        return subprocess.run([sys.executable, "-m", "kinchain", *map(str, args)], cwd=cwd, env=full,
                              input=stdin, capture_output=True, text=True, timeout=120)

    return run


@pytest.fixture(scope="session")
def kinchain_main():
    """Run the command line in this process: ``kinchain.cli.main(argv)``, as `kinchain` would run it.

    ``kinchain_main(*args, cwd=None, stdin=None)`` returns a CompletedProcess like `kinchain_cmd`'s: the exit
    status (``main``'s return value, or argparse's ``SystemExit`` code) and what went to stdout and stderr,
    Python warnings included, formatted as a fresh interpreter would print them (its default filters: once per
    place, DeprecationWarning hidden). An exception escaping ``main`` (a traceback in the real command) is
    raised here, so it fails the test. What only a process shows (the entry point, ``python -m``, import
    time, exit 141 on a closed pipe, environment variables read at import) is `kinchain_cmd`'s to test.
    """
    import contextlib
    import io
    import os
    import subprocess
    import sys
    import warnings

    from kinchain.cli import main

    def run(*args, cwd=None, stdin=None):
        argv = [str(a) for a in args]
        out, err = io.StringIO(), io.StringIO()
        here = os.getcwd()
        saved_stdin = sys.stdin
        try:
            if cwd is not None:
                os.chdir(cwd)
            sys.stdin = io.StringIO(stdin or "")
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                    warnings.catch_warnings(record=True) as caught:
                warnings.resetwarnings()           # a fresh interpreter's filters, not pytest's
                warnings.simplefilter("default")
                for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
                    warnings.simplefilter("ignore", category)
                try:
                    status = main(argv)
                except SystemExit as exc:          # argparse: usage errors (2), --help and --version (0)
                    if exc.code is None or isinstance(exc.code, int):
                        status = exc.code or 0
                    else:
                        print(exc.code, file=sys.stderr)
                        status = 1
                for w in caught:
                    err.write(warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line))
        finally:
            sys.stdin = saved_stdin
            os.chdir(here)
        return subprocess.CompletedProcess(["kinchain", *argv], status, out.getvalue(), err.getvalue())

    return run


# -- the headless Chromium of the browser tests (tests/test_view_browser.py and the view tests importing it) --
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run", "--disable-sync", "--disable-gpu-sandbox"]


@pytest.fixture(scope="module")
def browser():
    """A browser context (1000 x 640) of Debian's chromium through playwright, one per test module.

    Per module, not per session: playwright's sync API keeps an asyncio loop running, under which no later
    test could call ``asyncio.run`` (dask's does). One browser kept across the three browser modules was
    tried and saved no measurable CPU: the pages cost, not the launch.
    """
    import shutil

    sync_api = pytest.importorskip("playwright.sync_api", reason="needs playwright: pip install -e '.[test]'")
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("no Chromium found (Debian package `chromium`; run .ci/browser-setup)")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        context = b.new_context(viewport={"width": 1000, "height": 640})
        yield context
        context.close()
        b.close()
