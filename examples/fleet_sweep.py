"""Tune a fleet: every vehicle variant (payload, tired battery, slow motors) times every profile,
fanned out over Dask distributed, the results gathered into one table.

    pip install landing_autotuner-*.whl "dask[distributed]"
    python examples/fleet_sweep.py --workers 2                 # a LocalCluster on this machine
    python examples/fleet_sweep.py --scheduler tcp://host:8786 # an existing cluster
    python examples/fleet_sweep.py --compare                   # 1 worker vs --workers, timed

Each task is one `tune` of one profile on one variant, run with one rayon thread
(RAYON_NUM_THREADS=1 in the workers), so a worker process is a core; a task's result does not
depend on the worker or the thread count. On a real cluster every worker needs the wheel
installed (the same code runs there unchanged).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import os
import statistics
import sys
import time
from typing import Any, Dict, List, Optional, Tuple

#: The variants: the true plant the tuned gains fly (mass [kg], top rotor speed [rad/s],
#: motor lag [s]) against the nominal Rolling Spider (0.068 kg, 2630.7 rad/s, no lag).
VARIANTS: Dict[str, Dict[str, float]] = {
    "nominal": {},
    "payload_10g": {"plant_mass": 0.078},
    "tired_battery": {"plant_omega_max": 2400.0},
    "slow_motors": {"tau_motor": 0.03},
    "payload_tired": {"plant_mass": 0.078, "plant_omega_max": 2400.0},
}
PROFILES = ("minimum_time", "minimum_energy", "velocity_penalized", "energy_optimal")
#: The profiles by how long their tunes take, longest first (minimum_time's spend the most
#: closed-loop runs): submitted in this order, the last task to finish is a short one.
LONGEST_FIRST = ("minimum_time", "energy_optimal", "minimum_energy", "velocity_penalized")


def tune_one(variant: str, profile: str, budget: Dict[str, Any]) -> Dict[str, Any]:
    """One task: the tuned gains and their landing for one (variant, profile)."""
    import landing_autotuner as lt

    options: Dict[str, Any] = {"profile": profile, "quiet": True, **VARIANTS[variant], **budget}
    r = lt.tune(**options)[profile]
    m = r.evaluation.metrics or {}
    return {
        "variant": variant,
        "profile": profile,
        "kp": r.gains.kp,
        "kd": r.gains.kd,
        "ki": r.gains.ki,
        "cost": r.evaluation.cost,
        "ise": m.get("ise"),
        "undershoot_m": m.get("undershoot"),
        "energy_j": m.get("energy"),
        "runs": r.evaluations,
    }


def sweep(client: Any, variants: List[str], profiles: List[str], budget: Dict[str, Any]) -> List[Dict[str, Any]]:
    """Every (variant, profile) as a task on `client`, the longest first; the rows in sweep order."""
    pairs = list(itertools.product(variants, profiles))
    order = sorted(range(len(pairs)), key=lambda i: LONGEST_FIRST.index(pairs[i][1]))
    futures = client.map(tune_one, [pairs[i][0] for i in order], [pairs[i][1] for i in order], budget=budget,
                         pure=False)
    done: List[Dict[str, Any]] = client.gather(futures)
    rows: List[Dict[str, Any]] = [{}] * len(pairs)
    for i, row in zip(order, done):
        rows[i] = row
    return rows


def local_cluster(workers: int) -> Any:
    """A LocalCluster of `workers` single-threaded processes, each with one rayon thread."""
    from dask.distributed import LocalCluster

    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                        env={"RAYON_NUM_THREADS": "1"})


def timed_sweep(
    workers: int, variants: List[str], profiles: List[str], budget: Dict[str, Any]
) -> Tuple[List[Dict[str, Any]], float]:
    from dask.distributed import Client

    with local_cluster(workers) as cluster, Client(cluster) as client:
        client.run(lambda: __import__("landing_autotuner"))  # imports outside the timing
        start = time.perf_counter()
        rows = sweep(client, variants, profiles, budget)
        return rows, time.perf_counter() - start


def write(rows: List[Dict[str, Any]], path: Optional[str]) -> None:
    out = open(path, "w", newline="") if path else sys.stdout
    w = csv.DictWriter(out, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    if path:
        out.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scheduler", help="address of an existing Dask scheduler")
    parser.add_argument("--variant", action="append", choices=sorted(VARIANTS), help="default: all")
    parser.add_argument("--profile", action="append", choices=PROFILES, help="default: all")
    parser.add_argument("--starts", type=int, help="optimiser starts per tune (default: the tuner's)")
    parser.add_argument("--max-iters", type=int, help="iterations per start (default: the tuner's)")
    parser.add_argument("--csv", help="write the table here (default: stdout)")
    parser.add_argument("--compare", action="store_true", help="time the sweep on 1 worker and on --workers")
    parser.add_argument("--rounds", type=int, default=1, help="with --compare: alternating rounds (median)")
    args = parser.parse_args()
    if args.workers < 1:
        parser.error(f"--workers = {args.workers}: must be at least 1")
    if args.rounds < 1:
        parser.error(f"--rounds = {args.rounds}: must be at least 1")
    variants = args.variant or list(VARIANTS)
    profiles = args.profile or list(PROFILES)
    budget = {k: v for k, v in {"starts": args.starts, "max_iters": args.max_iters}.items() if v is not None}
    os.environ.setdefault("RAYON_NUM_THREADS", "1")  # for the processes the cluster starts

    if args.scheduler:
        from dask.distributed import Client

        with Client(args.scheduler) as client:
            rows = sweep(client, variants, profiles, budget)
    elif args.compare:
        ones, ns = [], []
        for _ in range(args.rounds):
            one, t1 = timed_sweep(1, variants, profiles, budget)
            rows, tn = timed_sweep(args.workers, variants, profiles, budget)
            if one != rows:
                raise SystemExit("the sweep differs between 1 and %d workers" % args.workers)
            ones.append(t1)
            ns.append(tn)
            print(f"{len(rows)} tunes: 1 worker {t1:.2f} s, {args.workers} workers {tn:.2f} s, "
                  f"speed-up {t1 / tn:.2f}x (same table)", file=sys.stderr)
        t1, tn = statistics.median(ones), statistics.median(ns)
        print(f"median of {args.rounds} alternating rounds: 1 worker {t1:.2f} s, {args.workers} workers "
              f"{tn:.2f} s, speed-up {t1 / tn:.2f}x", file=sys.stderr)
    else:
        rows, took = timed_sweep(args.workers, variants, profiles, budget)
        print(f"{len(rows)} tunes on {args.workers} workers: {took:.2f} s", file=sys.stderr)
    write(rows, args.csv)


if __name__ == "__main__":
    main()
