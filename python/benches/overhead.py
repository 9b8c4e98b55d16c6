"""What calling the tuner from Python costs: the same job through `landing_autotuner` and
through the `autotuner` binary (a subprocess over the same FMUs), alternated round by round on
one machine, and the cost of a `simulate()` call's arrays.

    python python/benches/overhead.py [--rounds 5] [--cli target/release/autotuner]

Prints the median wall time of each and their ratio (docs/python.md, "What it costs").
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import time

import landing_autotuner as lt
from landing_autotuner import results

JOB = {"profile": ["minimum_time", "minimum_energy", "velocity_penalized"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--cli", default="target/release/autotuner")
    args = parser.parse_args()
    fmus = str(lt.fmu_path("QuadrotorPlant").parent)
    argv = [args.cli, "tune", "--json", "--quiet", "--fmu-dir", fmus]
    for p in JOB["profile"]:
        argv += ["--profile", p]
    python_s, cli_s = [], []
    for _ in range(args.rounds):
        start = time.perf_counter()
        got = lt.tune(quiet=True, **JOB)
        python_s.append(time.perf_counter() - start)
        start = time.perf_counter()
        want = subprocess.run(argv, capture_output=True, text=True, check=True).stdout
        cli_s.append(time.perf_counter() - start)
        assert got.gains == {p["profile"]: lt.Gains.of(p["gains"]) for p in json.loads(want)["profiles"]}
    py, cli = statistics.median(python_s), statistics.median(cli_s)
    print(f"tune {' '.join('--profile ' + p for p in JOB['profile'])}: Python {py:.3f} s, CLI {cli:.3f} s "
          f"(medians of {args.rounds} alternating rounds), Python / CLI = {py / cli:.3f}")
    print("  rounds (Python, CLI):", ", ".join(f"({a:.2f}, {b:.2f})" for a, b in zip(python_s, cli_s)))

    # simulate(): one closed-loop run with a trace, and the part that makes the arrays.
    calls = 50
    start = time.perf_counter()
    for _ in range(calls):
        trace = lt.simulate(profile="minimum_energy")
    per_call = (time.perf_counter() - start) / calls
    pairs = [(k, v.tobytes()) for k, v in trace.columns.items()]
    start = time.perf_counter()
    for _ in range(1000):
        results.columns(pairs)
    arrays_us = (time.perf_counter() - start) / 1000 * 1e6
    n = len(trace.t)
    print(f"simulate(profile='minimum_energy'): {per_call * 1e3:.2f} ms a call ({n} samples x {len(pairs)} signals); "
          f"making its arrays from the native bytes: {arrays_us:.1f} us (np.frombuffer, no per-sample loop)")


if __name__ == "__main__":
    main()
