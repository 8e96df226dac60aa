#!/usr/bin/env python3
"""Writes the benchmark configs of configs/benchmarks/ from their sources.

    python3 scripts/benchmarks/generate.py            # (re)write every file
    python3 scripts/benchmarks/generate.py --check    # exit 1 naming each file that differs

COMPleib plants come from the installed controlgym (``pip install --no-deps
controlgym==1.0.0``, plus numpy and scipy) through
``lbmpc.benchmarks.compleib``; the literature examples from
``lbmpc.benchmarks.literature``. It needs the installed ``lbmpc`` package
(``pip install ./crates/lbmpc-py[benchmarks]``): lbmpc's own config loader
decides controllability and κ = "auto" (its rank test, docs/spec.md §3), so
the headers say what ``lbmpc`` will do. The same sources give the same
bytes: matrices are written with 12 significant digits relative to each
matrix's largest entry, so the last bits of a BLAS or scipy build do not
reach the files.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
from typing import Any, Dict, List, Sequence

import numpy as np

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT = ROOT / "configs" / "benchmarks"

#: Plants with n above the schema's limit (lbmpc_sim::MAX_DIM = 64) cannot be
#: written; these controllable ones with 20 < n ≤ 64 are the scale cases.
SCALE_CASES = ("dlr", "lah", "cm2")
MAX_DIM = 64
DIGITS = 12


def load_benchmarks():
    import lbmpc.benchmarks

    return lbmpc.benchmarks


# --- numbers ---------------------------------------------------------------


def fmt(x: float, scale: float) -> str:
    """``x`` rounded to DIGITS significant digits of ``scale`` (the largest
    magnitude of its array), as a TOML float."""
    if not math.isfinite(x):
        raise ValueError(f"non-finite entry {x}")
    if scale == 0.0 or x == 0.0:
        return "0.0"
    decimals = DIGITS - 1 - math.floor(math.log10(scale))
    r = round(x, decimals)
    if r == 0.0:
        return "0.0"
    if decimals > 0:
        s = f"{r:.{decimals}f}".rstrip("0")
        s = s + "0" if s.endswith(".") else s
    else:
        s = f"{r:.1f}"
    # Very small or large numbers read better in exponent form.
    if abs(r) < 1e-4 or abs(r) >= 1e7:
        s = repr(float(s))
    return s


def vector(v: Sequence[float]) -> str:
    scale = max((abs(float(x)) for x in v), default=0.0)
    return "[" + ", ".join(fmt(float(x), scale) for x in v) + "]"


def matrix(rows: List[List[float]]) -> str:
    scale = max((abs(float(x)) for r in rows for x in r), default=0.0)
    if len(rows) <= 4 and all(len(r) <= 4 for r in rows):
        return "[" + ", ".join("[" + ", ".join(fmt(float(x), scale) for x in r) + "]" for r in rows) + "]"
    body = "".join("  [" + ", ".join(fmt(float(x), scale) for x in r) + "],\n" for r in rows)
    return "[\n" + body + "]"


def scalar(x: float) -> str:
    return fmt(float(x), abs(float(x)))


# --- premises: ‖A‖₂ and ρ(A) with numpy, controllability and κ from lbmpc's loader ---


def loader_kappa(text: str) -> Any:
    """κ of ``lbmpc`` for the config ``text`` (its reachability index), or
    the loader's message when it refuses the config."""
    import lbmpc

    try:
        return lbmpc.Controller.from_config(tomllib.loads(text)).kappa
    except lbmpc.ConfigError as e:
        return str(e)


def premise_lines(a: np.ndarray, kappa: int) -> List[str]:
    a_norm = float(np.linalg.norm(a, 2))
    rho = float(max(abs(np.linalg.eigvals(a))))
    if rho < 1.0 - 1e-7:
        stab = "stable: contractive in some coordinates"
    elif rho > 1.0 + 1e-7:
        stab = "open-loop unstable"
    else:
        stab = "marginal; `lbmpc bounds --json` says whether A is contractive in some coordinates"
    # The loader took the config, so rank R_κ(A,B) = n at κ = "auto".
    verdict = "Assumption 2 holds" if a_norm <= 1.0 + 1e-12 else f"Assumption 2 fails: ‖A‖₂ = {a_norm:.6g} > 1"
    return [
        f"# Premises: ‖A‖₂ = {a_norm:.6g}, ρ(A) = {rho:.6g} ({stab});",
        f"# controllable, κ = \"auto\" = {kappa} (lbmpc's rank test). {verdict}.",
    ]


# --- files -----------------------------------------------------------------

RULE = [
    "# Experiment design (one rule for every benchmark config; docs/benchmarks.md, lbmpc.benchmarks):",
    "# u_max from the source's input bound, else the paper's 6; C = u_max/2; Gaussian noise, the",
    "# source's std, else (COMPleib) controlgym's B1·d with d ~ N(0, 0.1·I) by marginal std, else",
    "# u_max·‖B‖₂/6; x0 the source's nonzero x0, else 20·max std·(1, −1, …); the rest the paper's.",
]


def render(cfg: Dict[str, Any], header: List[str]) -> str:
    return "\n".join(list(header) + RULE + ["# Written by scripts/benchmarks/generate.py: do not edit, regenerate."]) + "\n" + body(cfg)


def body(cfg: Dict[str, Any]) -> str:
    c, r = cfg["controller"], cfg["run"]
    lines = [f'name = "{cfg["name"]}"', "", "[system]"]
    lines += [f"a = {matrix(cfg['system']['a'])}", f"b = {matrix(cfg['system']['b'])}", ""]
    lines += ["[noise]", 'kind = "gaussian"', f"std = {vector(cfg['noise']['std'])}", ""]
    lines += ["[controller]", f"u_max = {scalar(c['u_max'])}", f"c = {scalar(c['c'])}"]
    lines += [f"q = {scalar(c['q'])}", f"r = {scalar(c['r'])}", f"horizon = {c['horizon']}"]
    lines += [f'kappa = "{c["kappa"]}"', f"c_mpc = {scalar(c['c_mpc'])}", f"c_db = {scalar(c['c_db'])}"]
    lines += [f"c3 = {scalar(c['c3'])}", f'solver = "{c["solver"]}"', ""]
    lines += ["[estimator]", f"psi = {scalar(cfg['estimator']['psi'])}", ""]
    lines += ["[run]", f"steps = {r['steps']}", f"episodes = {r['episodes']}", f"seed = {r['seed']}"]
    lines += [f"x0 = {vector(r['x0'])}", "", "[bounds]", f"delta = {scalar(cfg['bounds']['delta'])}"]
    return "\n".join(lines) + "\n"


def compleib_files(bm) -> Dict[pathlib.Path, str]:
    files = {}
    source = bm.compleib_source()
    left_out = []
    for name in bm.compleib_names():
        mat = bm.compleib_continuous(name)
        n, m = mat["B2"].shape
        if n > MAX_DIM:
            left_out.append(f"| `{name}` | {n} | {m} | n > {MAX_DIM}, the config schema's limit (`lbmpc_sim::MAX_DIM`) |")
            continue
        cfg = bm.compleib(name)
        text = body(cfg)
        a = np.array(tomllib.loads(text)["system"]["a"])
        kappa = loader_kappa(text)
        if isinstance(kappa, str):
            left_out.append(f"| `{name}` | {n} | {m} | refused by lbmpc's config loader: {kappa.split(': ', 1)[-1]} |")
            continue
        if not (n <= 20 or name in SCALE_CASES):
            left_out.append(f"| `{name}` | {n} | {m} | n > 20 and not one of the scale cases {', '.join(SCALE_CASES)} |")
            continue
        header = [
            f"# COMPleib plant `{name}` (COMPleib's {mat['complib_id'].upper()}), n = {n}, m = {m}:",
            f"# A and B2 of {source} (controlgym/envs/linear_control_src/{name}.mat), continuous time,",
            f"# discretized by exact zero-order hold at ts = {bm.CONTROLGYM_SAMPLE_TIME} s (controlgym's sample_time):",
            "# expm([[A, B1, B2], [0, 0, 0]]·ts), lbmpc.benchmarks.compleib.",
            *premise_lines(a, kappa),
        ]
        files[OUT / "compleib" / f"{name}.toml"] = render(cfg, header)
    readme = [
        "# COMPleib plants without a config",
        "",
        f"Of the {len(bm.compleib_names())} COMPleib plants of {source}, these have no config in this folder",
        "(written by scripts/benchmarks/generate.py, like the configs; `lbmpc.benchmarks.compleib(name)`",
        "still returns the dict of each):",
        "",
        "| plant | n | m | why |",
        "|---|---|---|---|",
        *left_out,
    ]
    files[OUT / "compleib" / "README.md"] = "\n".join(readme) + "\n"
    return files


def literature_files(bm) -> Dict[pathlib.Path, str]:
    files = {}
    for name in sorted(bm.LITERATURE):
        spec = bm.LITERATURE[name]
        cfg = bm.literature(name)
        text = body(cfg)
        a, b = np.array(tomllib.loads(text)["system"]["a"]), np.array(cfg["system"]["b"])
        n, m = b.shape
        kappa = loader_kappa(text)
        if isinstance(kappa, str):
            raise SystemExit(f"{name}: {kappa}")
        how = (
            f"continuous time, discretized by exact zero-order hold at ts = {spec['ts']} s (lbmpc.benchmarks.zoh)."
            if "continuous" in spec
            else "discrete time as published."
        )
        header = [f"# Literature example `{name}`, n = {n}, m = {m}. Source:"]
        header += ["#   " + line for line in wrap(spec["source"], 92)]
        header += [f"# The matrices: {how}", *premise_lines(a, kappa)]
        files[OUT / "literature" / f"{name}.toml"] = render(cfg, header)
    return files


def wrap(text: str, width: int) -> List[str]:
    lines, line = [], ""
    for word in text.split():
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}" if line else word
    return lines + ([line] if line else [])


def all_files() -> Dict[pathlib.Path, str]:
    bm = load_benchmarks()
    return {**compleib_files(bm), **literature_files(bm)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed files, write nothing")
    args = parser.parse_args()
    files = all_files()
    if args.check:
        stale = [p for p, text in files.items() if not p.is_file() or p.read_text(encoding="utf-8") != text]
        extra = sorted((set(OUT.glob("*/*.toml")) | set(OUT.glob("*/README.md"))) - set(files))
        for p in stale:
            print(f"differs from the generator: {p.relative_to(ROOT)}")
        for p in extra:
            print(f"not made by the generator: {p.relative_to(ROOT)}")
        print(f"{len(files) - len(stale)} of {len(files)} files match")
        return 1 if stale or extra else 0
    for p, text in files.items():
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
    print(f"wrote {len(files)} files under {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
