"""The code blocks of docs/python.md run, in order, in one namespace (the
page is read top to bottom), from a folder where `configs/` is the
repository's and `runs/` is fresh."""

from __future__ import annotations

import os
import pathlib
import re

from conftest import ROOT

PAGE = ROOT / "docs" / "python.md"


def python_blocks(text: str) -> list:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_every_python_block_of_the_page_runs(tmp_path: pathlib.Path, monkeypatch) -> None:
    blocks = python_blocks(PAGE.read_text())
    assert len(blocks) >= 4
    (tmp_path / "configs").symlink_to(ROOT / "configs", target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "docs_python_md"}
    for i, block in enumerate(blocks):
        try:
            exec(compile(block, f"{PAGE.name}, python block {i + 1}", "exec"), namespace)
        except Exception as e:  # pragma: no cover - the failure message is the point
            raise AssertionError(f"{PAGE.name}, python block {i + 1} fails: {e!r}\n{block}") from e
    assert os.path.isdir("runs")
