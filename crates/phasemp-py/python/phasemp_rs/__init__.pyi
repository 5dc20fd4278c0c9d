"""phasemp for Python: the Rust extension's API, and the sweep runner."""

import pathlib
from typing import Optional

from ._native import *  # noqa: F401,F403
from ._native import PhasempError as PhasempError, __version__ as __version__

def sweep(
    config: str, out: Optional[str] = None, address: Optional[str] = None, threads: Optional[int] = None
) -> pathlib.Path:
    """Run every case of a sweep file (locally, or one Ray task a case with `address`); returns sweep.csv."""
