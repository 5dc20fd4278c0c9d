"""The `phasemp` binary for the tests: $PHASEMP_BIN, or
target/{release,debug}/phasemp under $CARGO_TARGET_DIR or the repository."""

import os
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[4]


def phasemp_binary():
    if os.environ.get("PHASEMP_BIN"):
        return os.environ["PHASEMP_BIN"]
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for profile in ("release", "debug"):
        candidate = target / profile / "phasemp"
        if candidate.exists():
            return str(candidate)
    raise FileNotFoundError("build the CLI first: cargo build -p phasemp-cli")
