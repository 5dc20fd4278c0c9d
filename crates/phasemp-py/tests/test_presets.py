"""The paper's presets as phasemp_rs exposes them, against the values
docs/method.md §2.8 documents from the paper (read from its table)."""

import pathlib
import re

import numpy as np
import pytest

import phasemp_rs as pm

METHOD = pathlib.Path(__file__).resolve().parents[3] / "docs" / "method.md"


def documented():
    """{"V-A": {...}, "V-B": {...}} from the §2.8 table: the diagonal of
    Sigma_0 and iterations x samples."""
    rows = {}
    for line in METHOD.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3:
            rows[cells[0]] = cells[1:]
    out = {}
    for section, sigma, budget in zip(["V-A", "V-B"], rows["diagonal of `Sigma_0`"], rows["iterations x samples"]):
        values = dict(re.findall(r"`(\w+)`: ([0-9.]+)", sigma))
        iterations, samples = (int(n) for n in re.fullmatch(r"(\d+) x (\d+)", budget).groups())
        out[section] = dict(alpha=float(values["alpha"]), T=float(values["T"]), lam=float(values["lambda"]),
                            iterations=iterations, samples=samples)
    return out


@pytest.mark.parametrize("preset,section", [(pm.SEC_V_A, "V-A"), (pm.SEC_V_B, "V-B")])
def test_the_presets_are_the_papers_documented_values(preset, section):
    d = documented()[section]
    assert (preset.alpha_variance, preset.t_variance, preset.lambda_variance) == (d["alpha"], d["T"], d["lam"])
    assert (preset.iterations, preset.samples) == (d["iterations"], d["samples"])
    # [alpha_2..alpha_M, T, lambda] of the multi-phase mode.
    for m in [9, 1, 3]:
        np.testing.assert_array_equal(preset.variance(m), [d["alpha"]] * (m - 1) + [d["T"], d["lam"]])
    np.testing.assert_array_equal(preset.variance(), preset.variance(9))


def test_the_documented_table_is_the_papers():
    # Sec. V-A and V-B of Ewerton et al. (2016), as docs/method.md §2.8 quotes them.
    assert documented() == {
        "V-A": dict(alpha=10.0, T=1000.0, lam=0.1, iterations=100, samples=50),
        "V-B": dict(alpha=10.0, T=50000.0, lam=0.25, iterations=20, samples=30),
    }


def test_a_preset_for_a_huge_basis_raises():
    with pytest.raises(ValueError, match=r"m = 1000000000000.*limit of 268435456"):
        pm.SEC_V_B.variance(10**12)
    assert "SEC_V_B(alpha_variance=10" in repr(pm.SEC_V_B)
