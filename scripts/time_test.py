"""Time one pytest node on this machine: its wall time, its CPU time and the load around it.

    python scripts/time_test.py tests/studies/test_ak_sys.py::test_a3_island_within_20_percent_in_18_of_20_seeds

The CPU time (user + system of the pytest process) is about the wall time the test takes on
one idle core; the wall time depends on what else runs. Tests are never timed inside the suite.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("node", help="a pytest node id, e.g. tests/x.py::test_y")
    args = ap.parse_args()
    before = os.getloadavg()
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", args.node],
                          check=False)
    wall = time.perf_counter() - t0
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    after = os.getloadavg()
    print(f"{args.node}: exit {proc.returncode}, wall {wall:.1f} s, CPU {use.ru_utime + use.ru_stime:.1f} s; "
          f"load average (1 min) {before[0]:.1f} before, {after[0]:.1f} after, on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
