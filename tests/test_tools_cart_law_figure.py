"""tools/cart_law_figure.py (the README's figure): it writes the PNG, and refuses an infeasible program with
nothing written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


DATA = ROOT / "tests" / "data" / "two_axes"


PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_the_readme_figure_tool_writes_the_png_and_refuses_an_infeasible_program(tmp_path):
    tool = ROOT / "tools" / "cart_law_figure.py"
    out = tmp_path / "docs" / "two-axes.png"
    done = subprocess.run([sys.executable, str(tool), str(DATA / "overtake_near.yaml"), "-o", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"wrote {out}" and out.read_bytes()[:8] == PNG_MAGIC
    bad = tmp_path / "bad.png"
    done = subprocess.run([sys.executable, str(tool), str(DATA / "overtake_crossing.yaml"), "-o", str(bad)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 1 and "crossing" in done.stderr and "nothing written" in done.stderr
    assert not bad.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["docs"]
