"""Tune the altitude controller for one landing profile, plot Figure 13 from the returned
arrays, and fly the tuned gains in fmpy over the wheel's own FMUs.

    pip install landing_autotuner-*.whl matplotlib fmpy
    python examples/tune_and_fly.py [--profile minimum_energy] [--out figure13.png]

fmpy flies an SSP package of the loop (the four FMI 2.0 FMUs and the tuned gains) with its
`simulate_ssp`, which starts every connector at 0: the tuner's `initial_inputs="zero"` run is
that same loop, and the script checks that both give the same altitude, bit for bit.
"""

from __future__ import annotations

import argparse
import pathlib
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy.ssp.simulation import simulate_ssp  # noqa: E402
from fmpy.ssp.ssd import ParameterSet, read_ssd  # noqa: E402

import landing_autotuner as lt  # noqa: E402

DT = 0.005  # the loop's period [s]


def ssd_parameters(package: pathlib.Path) -> ParameterSet:
    """The package's parameter bindings as the one ParameterSet fmpy's simulate_ssp takes."""
    out = ParameterSet(name="ssd")
    for component in read_ssd(str(package)).system.elements:
        for binding in component.parameterBindings:
            for values in binding.parameterValues:
                for p in values.parameters:
                    p.name = f"{component.name}.{p.name}"
                    out.parameters.append(p)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="minimum_energy")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("figure13.png"))
    parser.add_argument("--starts", type=int, default=None, help="optimiser starts (default: the tuner's)")
    args = parser.parse_args()

    # 1. Tune, with a tqdm bar if tqdm is installed.
    try:
        progress = lt.tqdm_progress()
    except ImportError:
        progress = None
    tuned = lt.tune(profile=args.profile, starts=args.starts, progress=progress)
    gains = tuned.gains[args.profile]
    metrics = tuned[args.profile].evaluation.metrics or {}
    print(f"{args.profile}: Kp = {gains.kp:.4f}, Kd = {gains.kd:.4f}, Ki = {gains.ki:.4f}, "
          f"ISE {metrics['ise']:.3e} m^2 s")

    # 2. Figure 13 from the arrays of one run with those gains.
    run = lt.simulate(profile=args.profile, kp=gains.kp, kd=gains.kd, ki=gains.ki)
    fig, (alt, err, thrust) = plt.subplots(3, 1, sharex=True, figsize=(7, 7))
    alt.plot(run.t, run.z_ref, "k--", label="reference")
    alt.plot(run.t, run.z, label="altitude")
    alt.plot(run.t, run.estimate, alpha=0.6, label="estimate")
    alt.set_ylabel("z [m]")
    alt.legend()
    err.plot(run.t, run.z_ref - run.z)
    err.set_ylabel("error [m]")
    thrust.plot(run.t, run.thrust_cmd, label="command")
    thrust.plot(run.t, run.thrust, label="rotors")
    thrust.set_ylabel("thrust [N]")
    thrust.set_xlabel("t [s]")
    thrust.legend()
    fig.suptitle(f"{args.profile}: Kp = {gains.kp:.3f}, Kd = {gains.kd:.3f}")
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")

    # 3. The tuned gains flown by fmpy over the wheel's FMUs, against the tuner's own run.
    with tempfile.TemporaryDirectory() as tmp:
        package = lt.ssp(profile=args.profile, kp=gains.kp, kd=gains.kd, ki=gains.ki,
                         out=pathlib.Path(tmp) / "loop.ssp")
        steps = len(run.t) - 1
        # fmpy steps while time < stop_time: stop half a step early for exactly `steps` steps.
        flown = simulate_ssp(str(package), stop_time=(steps - 0.5) * DT, step_size=DT,
                             parameter_set=ssd_parameters(package))
    same_loop = lt.simulate(profile=args.profile, kp=gains.kp, kd=gains.kd, ki=gains.ki, initial_inputs="zero")
    z_fmpy = np.asarray(flown["plant.z"])
    apart = np.max(np.abs(z_fmpy - same_loop.z[1:]))
    print(f"fmpy vs the tuner (both starting on zero inputs): largest altitude difference {apart:.1e} m "
          f"over {steps} steps")
    if not np.array_equal(z_fmpy, same_loop.z[1:]):
        raise SystemExit("fmpy's flight differs from the tuner's")


if __name__ == "__main__":
    main()
