"""URDF loading and FK speed: kinchain's URDF-loaded Panda vs the same arm from DH.

Run: ``.venv/bin/python bench/urdf.py [--repeats 15] [--batch 10000]``. Prints two
tables (medians of repeats): loading panda.urdf (kinchain and, when installed,
Pinocchio, pytransform3d and ikpy in the same process), and FK of the
URDF-loaded Panda (link0 -> link8) against ``models.panda()`` (modified DH,
flange tool), single configurations and a batch. Targets: loading under 5 ms
(issue 11; it now also reads the visuals and checks the file's other parts
leniently); URDF FK as fast as DH FK. Numbers from a loaded machine are
indicative only.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import sys
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _util import median_time, print_table  # noqa: E402

from kinchain import models  # noqa: E402
from kinchain.io.urdf import load_urdf  # noqa: E402

PANDA = pathlib.Path(__file__).resolve().parents[1] / "tests" / "data" / "urdf" / "panda.urdf"


def _loaders():
    def kc():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")      # the test files have no meshes: one URDFWarning per load
            load_urdf(PANDA, tip="panda_link8")
    out = [("kinchain load_urdf (with visuals)", kc)]
    try:
        import pinocchio as pin
        out.append(("pinocchio buildModelFromUrdf", lambda: pin.buildModelFromUrdf(str(PANDA))))
    except ImportError:
        pass
    try:
        from pytransform3d.urdf import UrdfTransformManager

        def ptr():
            UrdfTransformManager().load_urdf(PANDA.read_text())
        out.append(("pytransform3d UrdfTransformManager", ptr))
    except ImportError:
        pass
    try:
        import ikpy.chain

        def ik():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ikpy.chain.Chain.from_urdf_file(str(PANDA), base_elements=["panda_link0"])
        out.append(("ikpy Chain.from_urdf_file", ik))
    except ImportError:
        pass
    return out


def bench_load(repeats):
    rows = []
    for name, fn in _loaders():
        try:
            rows.append([name, median_time(fn, repeat=repeats) * 1e3])
        except Exception as exc:     # a cross-check library failing must not stop the table
            rows.append([name, f"failed: {type(exc).__name__}"])
    print_table("Loading panda.urdf (ms, median)", ["loader", "ms"], rows)


def bench_fk(repeats, batch):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        urdf = load_urdf(PANDA, tip="panda_link8")
    dh = models.panda()
    rng = np.random.default_rng(0)
    lo, hi = dh.qlim[:, 0], dh.qlim[:, 1]
    q1 = rng.uniform(lo, hi)
    qb = rng.uniform(lo, hi, size=(batch, 7))
    err = float(np.max(np.abs(urdf.fk(qb) - dh.fk(qb))))
    rows = []
    for label, q, number, per in (("single q", q1, 200, 1), (f"batch {batch}", qb, 1, batch)):
        t_u = median_time(lambda: urdf.fk(q), repeat=repeats, number=number) / per * 1e6
        t_d = median_time(lambda: dh.fk(q), repeat=repeats, number=number) / per * 1e6
        rows.append([label, t_u, t_d, t_d / t_u])
    print_table(f"Panda FK, URDF chain vs DH chain (us per pose; max |difference| {err:.1e})",
                ["call", "URDF-loaded", "models.panda() DH", "DH time / URDF time"], rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--batch", type=int, default=10000)
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numpy {np.__version__}")
    bench_load(args.repeats)
    bench_fk(args.repeats, args.batch)


if __name__ == "__main__":
    main()
