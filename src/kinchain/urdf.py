"""Deprecated: this module moved to `kinchain.io.urdf` in 0.2.0 and will be removed in 0.4.0.

``import kinchain.urdf`` still works (it re-exports `kinchain.io.urdf`) but warns; use
``from kinchain.io import urdf`` or ``kinchain.load_robot``.
"""

from __future__ import annotations

import warnings

from .io.urdf import *  # noqa: F403  (the whole public API of the new home)
from .io.urdf import __all__  # noqa: F401

warnings.warn("kinchain.urdf moved to kinchain.io.urdf in kinchain 0.2.0; the old path will be removed in 0.4.0.",
              DeprecationWarning, stacklevel=2)
