#!/usr/bin/env python3
"""Checks that the three builds of `cargo xtask test` enable the same
features of every dependency they share, so each is compiled once
(crates/lbmpc-workspace-hack/Cargo.toml, docs/development.md "CI").

The builds: xtask alone (`cargo xtask` = `cargo run -p xtask`), every member
but lbmpc-py with dev-dependencies (`cargo test --workspace --exclude
lbmpc-py`), and lbmpc-py alone (the Python extension). Prints each shared
package whose features differ and exits 1 if there is one.

    python3 scripts/ci/feature-unification.py
"""
import subprocess
import sys


def features(selection, dev, target_only):
    # Cargo compiles a package once for the target and once for the host
    # (build scripts, proc-macros), with separate features; `target_only`
    # leaves out build-dependencies and proc-macros, so the target units'
    # features are seen apart from the host's.
    edges = "normal,dev" if dev else "normal"
    edges += ",no-proc-macro" if target_only else ",build"
    out = subprocess.run(
        ["cargo", "tree", "--offline", *selection, "-e", edges, "-f", "{p} {f}", "--prefix", "none"],
        capture_output=True, text=True, check=True,
    ).stdout
    found = {}
    for line in out.splitlines():
        line = line.replace(" (*)", "").strip()
        parts = line.split(" ")
        if len(parts) < 2:
            continue
        package, rest = f"{parts[0]} {parts[1]}", " ".join(parts[2:])
        if rest.startswith("("):  # a path or registry source in parentheses
            rest = rest[rest.index(")") + 1 :].strip()
        found.setdefault(package, set()).update(f for f in rest.split(",") if f)
    return found


def main():
    bad = 0
    for units, target_only in (("target", True), ("all", False)):
        tests = features(["--workspace", "--exclude", "lbmpc-py"], dev=True, target_only=target_only)
        for name, selection in [("xtask", ["-p", "xtask"]), ("lbmpc-py", ["-p", "lbmpc-py"])]:
            for package, feats in sorted(features(selection, dev=False, target_only=target_only).items()):
                other = tests.get(package)
                if other is not None and other != feats:
                    bad += 1
                    print(
                        f"{package} ({units} units): the {name} build enables {sorted(feats - other)} "
                        f"and the test build {sorted(other - feats)} besides the common ones; "
                        "add them to crates/lbmpc-workspace-hack/Cargo.toml",
                        file=sys.stderr,
                    )
    if bad:
        sys.exit(1)
    print("feature unification: xtask, the test build and lbmpc-py agree on every shared dependency")


if __name__ == "__main__":
    main()
