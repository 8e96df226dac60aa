"""The type stubs and the docstrings cover the extension's public API."""

from __future__ import annotations

import ast
import inspect
import pathlib

import lbmpc
from lbmpc import _lbmpc

STUB = pathlib.Path(lbmpc.__file__).with_name("_lbmpc.pyi")


def stub_names() -> dict:
    tree = ast.parse(STUB.read_text())
    names: dict = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            members = set()
            for item in node.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    members.add(item.name)
                elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    members.add(item.target.id)
            names[node.name] = members
        elif isinstance(node, ast.FunctionDef):
            names[node.name] = None
    return names


def test_every_public_class_method_and_function_has_a_stub_and_a_docstring() -> None:
    stubs = stub_names()
    for name, obj in vars(_lbmpc).items():
        if name.startswith("_"):
            continue
        assert name in stubs, f"{name} is missing from {STUB.name}"
        assert obj.__doc__, f"{name} has no docstring"
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            public = {m for m in vars(obj) if not m.startswith("_")}
            assert public <= stubs[name], f"{name}: {sorted(public - stubs[name])} missing from the stub"
            assert stubs[name] <= public | {"__init__"}, f"{name}: the stub lists {sorted(stubs[name] - public)}"
            for member in public:
                assert getattr(obj, member).__doc__, f"{name}.{member} has no docstring"


def test_the_package_exports_are_documented() -> None:
    for name in lbmpc.__all__:
        assert getattr(lbmpc, name).__doc__, name
    assert (STUB.parent / "py.typed").is_file()
