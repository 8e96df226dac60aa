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


def stub_classes() -> dict:
    return {node.name: node for node in ast.parse(STUB.read_text()).body if isinstance(node, ast.ClassDef)}


def decorator_names(node: ast.AST) -> set:
    return {d.id if isinstance(d, ast.Name) else getattr(d, "attr", "") for d in getattr(node, "decorator_list", [])}


def instances() -> dict:
    import numpy as np

    mpc = lbmpc.Mpc(np.eye(2), np.eye(2))
    return {
        "Noise": lbmpc.Noise.gaussian([1.0, 1.0]),
        "Plant": lbmpc.Plant(np.eye(2), np.eye(2)),
        "Rls": lbmpc.Rls(np.eye(2), np.eye(2)),
        "Deadbeat": lbmpc.Deadbeat(np.eye(2), np.eye(2)),
        "Mpc": mpc,
        "MpcSolution": mpc.solve([0.5, -0.3]),
        "Controller": lbmpc.Controller(np.eye(2), np.zeros((2, 2))),
    }


def test_stub_attributes_are_writable_exactly_where_the_runtime_is() -> None:
    objects = instances()
    for name, node in stub_classes().items():
        if name not in objects:
            continue
        obj = objects[name]
        for item in node.body:
            if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                attr = item.target.id
                setattr(obj, attr, getattr(obj, attr))  # writable in the stub: writable at run time
            elif isinstance(item, ast.FunctionDef) and "property" in decorator_names(item):
                try:
                    setattr(obj, item.name, getattr(obj, item.name))
                except AttributeError:
                    continue
                raise AssertionError(f"{name}.{item.name} is a read-only property in the stub but writable")


def test_final_in_the_stub_exactly_where_subclassing_is_refused() -> None:
    for name, node in stub_classes().items():
        cls = getattr(_lbmpc, name)
        try:
            type("Sub", (cls,), {})
            subclassable = True
        except TypeError:
            subclassable = False
        assert ("final" in decorator_names(node)) == (not subclassable), name


def stub_defaults(node: ast.FunctionDef) -> dict:
    args = node.args
    positional = args.posonlyargs + args.args
    pairs = list(zip(positional[len(positional) - len(args.defaults):], args.defaults))
    pairs += [(a, d) for a, d in zip(args.kwonlyargs, args.kw_defaults) if d is not None]
    return {a.arg: ast.literal_eval(d) for a, d in pairs}


def runtime_defaults(obj) -> dict:
    return {
        k: p.default for k, p in inspect.signature(obj).parameters.items() if p.default is not inspect.Parameter.empty
    }


def test_signatures_defaults_and_docstrings_agree() -> None:
    import re

    for name, node in stub_classes().items():
        cls = getattr(_lbmpc, name)
        for item in node.body:
            if not isinstance(item, ast.FunctionDef) or "property" in decorator_names(item):
                continue
            target = cls if item.name == "__init__" else getattr(cls, item.name, None)
            if target is None or (item.name == "__init__" and cls.__text_signature__ is None):
                continue
            assert runtime_defaults(target) == stub_defaults(item), f"{name}.{item.name}"
        # The call shown in the class docstring (help(cls)) has the signature's defaults.
        shown = re.search(rf"`{name}\((.*?)\)`", " ".join((cls.__doc__ or "").split()))
        if shown and cls.__text_signature__:
            defaults = runtime_defaults(cls)
            for key, value in re.findall(r"(\w+)=([^,]+)", shown.group(1)):
                assert key in defaults, f"{name}: the docstring shows {key}= not in the signature"
                assert repr(defaults[key]) == value.strip().replace('"', "'"), f"{name}: {key}={value}"


def test_docstrings_have_no_rustdoc_link_syntax() -> None:
    for name, obj in vars(_lbmpc).items():
        docs = [(name, obj.__doc__ or "")]
        if inspect.isclass(obj):
            docs += [(f"{name}.{m}", getattr(obj, m).__doc__ or "") for m in vars(obj) if not m.startswith("__")]
        for where, doc in docs:
            assert "[`" not in doc and "`]" not in doc, f"{where}: {doc}"


def test_last_decision_keys_are_documented() -> None:
    import numpy as np

    ctrl = lbmpc.Controller(np.eye(2), np.zeros((2, 2)))
    ctrl.input([1.0, 0.0])
    doc = _lbmpc.Controller.last_decision.__doc__
    for key in ctrl.last_decision:
        assert f"`{key}`" in doc, key
