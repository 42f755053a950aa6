"""Time the gait library: loading the shipped file, a query, evaluating the reference.

Prints the load time (checksum and model-hash verification included), the median and
99th-percentile time of ``GaitLibrary.query(l0, l1)`` at random step lengths inside the
grid, and of ``GaitParameters.evaluate(phase)`` (one reference state), in µs.

    python benchmarks/library_query.py [--queries 2000]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from stepstone.library import GaitLibrary
from stepstone.provenance import source_fingerprint


def main() -> None:
    """Load, query, evaluate; print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=2000)
    args = parser.parse_args()
    print(
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}; "
        f"source {source_fingerprint()}"
    )
    t0 = time.perf_counter()
    lib = GaitLibrary.load()
    print(f"load (verify checksum + model hash): {1e3 * (time.perf_counter() - t0):.0f} ms")
    rng = np.random.default_rng(0)
    steps = rng.uniform(-0.2, 0.2, (args.queries, 4))
    tq, te = [], []
    for s in steps:
        a = time.perf_counter()
        q = lib.query(s[:2], s[2:])
        b = time.perf_counter()
        q.gait.evaluate(float(rng.uniform(0.0, 1.0)))
        c = time.perf_counter()
        tq.append(b - a)
        te.append(c - b)
    for name, t in (("query", tq), ("evaluate", te)):
        p = 1e6 * np.percentile(t, [50, 99])
        print(f"{name:>9}: median {p[0]:.0f} µs, p99 {p[1]:.0f} µs over {args.queries} calls")


if __name__ == "__main__":
    main()
