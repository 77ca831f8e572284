"""Optional dependencies (the extras of ``pyproject.toml``), imported on first use."""

from __future__ import annotations

import importlib
from typing import Any


def require(module: str, extra: str, user: str, package: str | None = None) -> Any:
    """``module``, or an ImportError telling how to install the extra ``extra`` that ``user`` needs."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        package = package or module
        raise ImportError(
            f"{user} needs {package}; install it with `pip install rpp[{extra}]` (or `pip install {package}`)"
        ) from e
