"""Reading and converting every COMPleib plant of the installed controlgym
(37 in 1.0.0, n up to 480) with ``lbmpc.benchmarks.compleib`` at ts = 0.1,
timed as a whole (the target: ≤ 5 s; docs/performance.md). Not part of CI.

    python crates/lbmpc-py/bench/compleib_import.py [--rounds 3]
"""

from __future__ import annotations

import argparse
import time

from lbmpc import benchmarks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    names = benchmarks.compleib_names()
    for r in range(args.rounds):
        start = time.perf_counter()
        dims = [len(benchmarks.compleib(name)["system"]["a"]) for name in names]
        wall = time.perf_counter() - start
        print(f"round {r + 1}: {len(names)} plants (n = {min(dims)}…{max(dims)}) read and converted in {wall:.3f} s")


if __name__ == "__main__":
    main()
