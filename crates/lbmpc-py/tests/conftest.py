"""Shared fixtures: the repository's configs and the `lbmpc` CLI binary.

`cargo xtask test` builds the CLI and points ``LBMPC_CLI`` at it; the
tests compare the Python API against what the CLI writes.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
from typing import Any, Dict, List

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
CONFIGS = ROOT / "configs"
PAPER = CONFIGS / "paper.toml"


def _cli_path() -> pathlib.Path:
    env = os.environ.get("LBMPC_CLI")
    path = pathlib.Path(env) if env else ROOT / "target" / "debug" / "lbmpc"
    if not path.is_file():
        raise RuntimeError(
            f"the lbmpc CLI binary is not at {path}: run the tests with `cargo xtask test`, "
            "or build it (`cargo build -p lbmpc-cli`) and set LBMPC_CLI"
        )
    return path


class Cli:
    """Runs the `lbmpc` binary."""

    def __init__(self, path: pathlib.Path) -> None:
        self.path = path

    def __call__(self, *args: Any, cwd: Any = None) -> str:
        done = subprocess.run(
            [str(self.path), *map(str, args)], capture_output=True, text=True, cwd=cwd, check=False
        )
        if done.returncode != 0:
            raise AssertionError(f"lbmpc {' '.join(map(str, args))} failed: {done.stderr}")
        return done.stdout

    def json(self, *args: Any) -> Dict[str, Any]:
        return json.loads(self(*args, "--json"))


@pytest.fixture(scope="session")
def cli() -> Cli:
    return Cli(_cli_path())


@pytest.fixture(scope="session")
def paper() -> pathlib.Path:
    return PAPER


def read_csv_columns(path: pathlib.Path) -> Dict[str, List[float]]:
    lines = path.read_text().splitlines()
    names = lines[0].split(",")
    # An empty cell (a quantile off the grid, a variance of one episode) is NaN.
    rows = [[float(v) if v else float("nan") for v in line.split(",")] for line in lines[1:]]
    return {name: [row[i] for row in rows] for i, name in enumerate(names)}
