"""The README's Python example (the fenced ```python block under "## Python") runs as written."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest


def python_blocks(readme: str) -> list[str]:
    section = re.search(r"^## Python\b(.*?)(?=^## |\Z)", readme, flags=re.S | re.M)
    if section is None:
        return []
    return re.findall(r"^```python\n(.*?)^```", section.group(1), flags=re.S | re.M)


def test_readme_python_example_runs(root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = python_blocks((root / "README.md").read_text(encoding="utf-8"))
    assert blocks, "README.md must keep a ```python example under '## Python'"
    monkeypatch.chdir(root)  # the example uses paths relative to the repository (scenes/...)
    for i, code in enumerate(blocks):
        script = tmp_path / f"readme_{i}.py"
        script.write_text(code, encoding="utf-8")
        runpy.run_path(str(script), run_name="__main__")


def test_block_extraction() -> None:
    text = "# x\n## Python\n\ntext\n```python\nprint(1)\n```\n## Other\n```python\nnope\n```\n"
    assert python_blocks(text) == ["print(1)\n"]
