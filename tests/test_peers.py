"""benchmarks/peers.py (issue 17) runs with rpp alone: every peer skipped with its ImportError."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

PEERS = ("eaik", "coal", "ompl")


def test_peers_quick_without_peers(root: Path, tmp_path: Path) -> None:
    # Stand-ins that fail to import, whether or not the real peers are installed here.
    for name in PEERS:
        (tmp_path / f"{name}.py").write_text(f"raise ImportError('{name} blocked by the test')\n", encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run(
        [sys.executable, str(root / "benchmarks" / "peers.py"), "--quick"],
        cwd=root, env=env, capture_output=True, text=True, timeout=120, check=True,
    ).stdout
    for name in PEERS:
        assert f"{name}: skipped (ImportError: {name} blocked by the test)" in out
    for row in ("| IK paper-6dof, per pose |", "| IK ur5, per pose |", "| plan exp1 |", "| plan exp3 |"):
        assert row in out
    assert "collision, per configuration (batch)" in out
