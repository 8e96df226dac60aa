"""Ctrl-C stops the long calls: SIGINT during `run`, `check` and `sweep`
raises KeyboardInterrupt within a fraction of a second, leaves no staging
folder behind, and the interpreter carries on."""

from __future__ import annotations

import json
import os
import pathlib
import select
import signal
import subprocess
import sys
import time

import pytest

# The largest delay from the signal to the KeyboardInterrupt that passes:
# the calls poll every 20 ms and the closed loop every 250 steps (about
# 1 ms of work on the paper's system); the rest is a margin for a loaded
# machine (the time also counts the child's write to the pipe).
LATENCY_S = 0.5

CHILD = r"""
import json, signal, sys, time
import lbmpc

# Python's own Ctrl-C handler, also when this process was started with
# SIGINT ignored (a background job of a non-interactive shell, as CI may
# run the tests): the ignored disposition is inherited and Python would
# then install no handler at all.
signal.signal(signal.SIGINT, signal.default_int_handler)

which, out = sys.argv[1], sys.argv[2]
config = lbmpc.paper_config()
if which == "sweep":
    config["sweep"] = {"controller.horizon": [3, 4, 5, 6]}
print("ready", flush=True)
try:
    if which == "run":
        lbmpc.run(config, episodes=10**6, steps=8000, threads=2)
    elif which == "check":
        # Long closed-loop episodes of the slya1 item (about 10 s per 10⁶ steps).
        config["bounds"]["slya1"] = {"episodes": 2, "steps": 10**7}
        lbmpc.check(config, samples=1)
    else:
        lbmpc.sweep(config, out, episodes=10**5, steps=8000, threads=2)
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
# The interpreter is usable afterwards, and a short call works.
result = lbmpc.run(lbmpc.paper_config(), episodes=1, steps=10)
print(json.dumps({"after": result.table.shape[0]}), flush=True)
"""


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process is POSIX")
@pytest.mark.parametrize("which", ["run", "check", "sweep"])
def test_sigint_raises_keyboard_interrupt_promptly(which: str, tmp_path: pathlib.Path) -> None:
    out = tmp_path / "sweep"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, which, str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "ready"
        time.sleep(1.0)  # well inside the call, which takes minutes
        assert child.poll() is None, "the call ended before the signal"
        sent = time.monotonic()
        os.kill(child.pid, signal.SIGINT)
        # Bounded: a child that ignores the signal fails the test, it does
        # not hang it.
        readable, _, _ = select.select([child.stdout], [], [], 30.0)
        line = child.stdout.readline().strip() if readable else "(no answer within 30 s)"
        latency = time.monotonic() - sent
        rest, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
    assert line == "interrupted", err
    print(f"{which}: KeyboardInterrupt {latency * 1000:.0f} ms after SIGINT")
    assert latency < LATENCY_S, f"{which}: {latency:.3f} s from SIGINT to KeyboardInterrupt"
    assert json.loads(rest.splitlines()[-1]) == {"after": 11}
    assert child.returncode == 0, err
    assert "PanicException" not in err and "panicked" not in err, err
    # Nothing half-written: no staging folder anywhere under the child's
    # working directory, and every combination folder of the sweep is
    # complete (has its result) or absent.
    staging = [p for p in tmp_path.rglob("*") if ".tmp-" in p.name or p.name == ".lbmpc-staging"]
    assert staging == [], staging
    if which == "sweep" and (out / "runs").is_dir():
        for combination in (out / "runs").iterdir():
            assert (combination / "summary.json").is_file(), sorted(combination.iterdir())
