"""Benchmark: start-up of ``cdpr-reconfig --help`` and ``check`` (the paper's C_init at r_init).

For each command: the cumulative import time of the interpreter's ``-X importtime`` report (all
top-level imports, the interpreter's own ``site`` included) and the wall time of the whole
process, medians of RUNS runs. Target: imports < 0.15 s for both (issue 19). Run: make bench
"""

import os
import statistics
import subprocess
import sys
import time

from common import ROBOT_FILE, pin_one_core

RUNS = 7
TARGET_S = 0.15
COMMANDS = {
    "--help": ["--help"],
    "check": [
        "check",
        "--robot",
        str(ROBOT_FILE),
        "--cables",
        "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8",
        "--position",
        "1.35,2,1.83",
    ],
}


def import_seconds(stderr: str) -> float:
    """Sum of the cumulative times [s] of the top-level imports in a ``-X importtime`` report."""
    total = 0
    for line in stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            _, cumulative, name = line.split("|")
            if not name.startswith("  ") and cumulative.strip().isdigit():  # top level: one leading space
                total += int(cumulative)
    return total / 1e6


def run_once(args: list[str]) -> tuple[float, float]:
    """(import time [s], wall time [s]) of one ``python -X importtime -m cdpr_reconfig_ros.cli``."""
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "cdpr_reconfig_ros.cli", *args],
        capture_output=True,
        text=True,
        env=os.environ,
        check=False,
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"cdpr-reconfig {' '.join(args)} failed: {proc.stderr[-500:]}")
    return import_seconds(proc.stderr), wall


def main() -> None:
    pin_one_core()
    for name, args in COMMANDS.items():
        runs = [run_once(args) for _ in range(RUNS)]
        imports = statistics.median(r[0] for r in runs)
        wall = statistics.median(r[1] for r in runs)
        verdict = "ok" if imports < TARGET_S else "OVER TARGET"
        print(
            f"cdpr-reconfig {name}: imports {imports:.3f} s, process {wall:.3f} s "
            f"(median of {RUNS}; target imports < {TARGET_S} s: {verdict})"
        )


if __name__ == "__main__":
    main()
