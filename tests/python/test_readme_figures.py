"""The figures README.md and docs/*.md give of shipped experiments equal the
golden runs' summaries (`tests/golden/`), through scripts/readme_figures.py;
and the check fails when one figure is edited."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "readme_figures.py"


def check(root):
    return subprocess.run(
        [sys.executable, str(SCRIPT), "--check", "--root", str(root)], capture_output=True, text=True
    )


def copy_of_the_docs(tmp_path):
    """README.md, docs/*.md and the goldens' summaries and histories under `tmp_path`."""
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    (tmp_path / "docs").mkdir()
    for doc in (ROOT / "docs").glob("*.md"):
        shutil.copy(doc, tmp_path / "docs" / doc.name)
    for golden in (ROOT / "tests" / "golden").iterdir():
        (tmp_path / "tests" / "golden" / golden.name).mkdir(parents=True)
        for name in ["summary.json", "history.csv"]:
            shutil.copy(golden / name, tmp_path / "tests" / "golden" / golden.name / name)
    return tmp_path


def test_the_readme_figures_of_shipped_experiments_equal_their_golden_summaries():
    out = check(ROOT)
    assert out.returncode == 0, out.stderr


def test_the_sec_va_table_holds_the_golden_error_read_here_from_the_summary():
    # Independently of the script: the golden summary's target error, in the README's row.
    s = json.loads((ROOT / "tests/golden/v_a_multi_phase/summary.json").read_text())
    row = next(line for line in (ROOT / "README.md").read_text().splitlines() if line.startswith("| `v_a_multi_phase` | 100"))
    assert f"| {100 * s['optimized']['target_error']:.2f} % |" in row


def test_editing_one_figure_of_the_readme_fails_the_check(tmp_path):
    root = copy_of_the_docs(tmp_path)
    assert check(root).returncode == 0
    readme = root / "README.md"
    text = readme.read_text()
    edited = re.sub(r"(\| `v_a_shape_only` \| 100 x 50 \| [^|]+\| )1\.25 %", r"\g<1>1.26 %", text, count=1)
    assert edited != text
    readme.write_text(edited)
    out = check(root)
    assert out.returncode == 1 and "block v_a differs" in out.stderr, out.stderr


def test_an_edited_early_iteration_of_a_full_run_fails_and_a_later_one_is_not_checked(tmp_path):
    root = copy_of_the_docs(tmp_path)
    readme = root / "README.md"
    text = readme.read_text()
    row = next(line for line in text.splitlines() if line.startswith("| `v_b_double` | 0.010"))
    cells = row.split("|")
    late, early = list(cells), list(cells)
    late[-2] = " 0.999 "  # iteration 20: beyond the golden's 8
    early[2] = " 0.011 "  # iteration 1
    readme.write_text(text.replace(row, "|".join(late)))
    assert check(root).returncode == 0
    readme.write_text(text.replace(row, "|".join(early)))
    out = check(root)
    assert out.returncode == 1 and "`v_b_double` at iteration 1" in out.stderr, out.stderr


def test_a_missing_block_fails_the_check(tmp_path):
    root = copy_of_the_docs(tmp_path)
    readme = root / "README.md"
    readme.write_text(readme.read_text().replace("<!-- figures:shape -->", "<!-- shape -->"))
    out = check(root)
    assert out.returncode == 1 and "no block of shape" in out.stderr, out.stderr


def test_an_edited_original_throw_fails_the_check(tmp_path):
    root = copy_of_the_docs(tmp_path)
    readme = root / "README.md"
    text = readme.read_text()
    row = next(line for line in text.splitlines() if line.startswith("| `throw_0_4m_multi_phase` |"))
    readme.write_text(text.replace(row, row.replace("| 0.125 m ->", "| 0.126 m ->", 1)))
    out = check(root)
    assert out.returncode == 1 and "original landing distance 0.126 m" in out.stderr, out.stderr
