"""phasemp: movement primitives with multiple phase parameters, for Python.

Everything but the sweep runner is the Rust extension ``phasemp_rs._native``
(numpy in and out; every error raises ``PhasempError``, a ``ValueError``).
``phasemp_rs.sweep`` runs a sweep file locally or on a Ray cluster.
"""

from ._native import *  # noqa: F401,F403  (the extension's classes and functions)
from ._native import PhasempError, __version__  # noqa: F401
from .sweep import sweep  # noqa: F401
