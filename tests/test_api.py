"""The public surface: re-exports, the exception hierarchy, and stubs that match the module."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import rpp
import rpp._rpp as ext


def stub_tree(root: Path) -> dict[str, set[str]]:
    """Top-level names of `_rpp.pyi`, each with the names defined in its class body."""
    tree = ast.parse((root / "python" / "rpp" / "_rpp.pyi").read_text(encoding="utf-8"))
    out: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            out[node.name] = {
                n.name if isinstance(n, ast.FunctionDef) else n.target.id
                for n in node.body
                if isinstance(n, ast.FunctionDef) or (isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name))
            }
        elif isinstance(node, ast.FunctionDef):
            out[node.name] = set()
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = set()
    return out


def test_all_is_explicit_and_complete() -> None:
    assert sorted(rpp.__all__) == sorted(n for n in dir(ext) if not n.startswith("_") or n == "__version__")
    for name in rpp.__all__:
        assert getattr(rpp, name) is getattr(ext, name)


def test_stubs_cover_every_public_name(root: Path) -> None:
    stubs = stub_tree(root)
    (root / "python" / "rpp" / "py.typed").stat()
    for name in rpp.__all__:
        assert name in stubs, f"{name} missing from _rpp.pyi"
        obj = getattr(ext, name)
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            public = {m for m in vars(obj) if not m.startswith("_")}
            assert public <= stubs[name], f"{name}: not in the stub: {public - stubs[name]}"
            assert stubs[name] <= public, f"{name}: stub lists what the class lacks: {stubs[name] - public}"


def test_exception_hierarchy() -> None:
    assert issubclass(rpp.RppError, Exception)
    assert issubclass(rpp.SceneError, rpp.RppError) and issubclass(rpp.PlanningError, rpp.RppError)
    assert not issubclass(rpp.SceneError, rpp.PlanningError)
    assert rpp.SceneError.__module__ == "rpp"


def test_every_public_callable_has_a_docstring() -> None:
    for name in rpp.__all__:
        obj = getattr(rpp, name)
        if callable(obj):
            assert obj.__doc__, name
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for m, v in vars(obj).items():
                if not m.startswith("_"):
                    assert getattr(v, "__doc__", None), f"{name}.{m}"
