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
