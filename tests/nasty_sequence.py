"""A long sequence of misuse of all four FMUs through fmpy, run in a child process by
test_misuse.py::test_nasty_sequence_survives_in_a_subprocess: the process must survive it
(exit code 0, "survived" printed). Every call's status is accepted as long as it is an FMI
status; what matters is that nothing crashes, hangs or unwinds into Python.

Run it by hand with `.venv/bin/python tests/nasty_sequence.py`.
"""

import math
import pathlib
import random
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from conftest import (DT, MODELS, PLANT_OUTPUTS, REFERENCE_OUTPUTS, SENSING_OUTPUTS, CONTROLLER_OUTPUTS,  # noqa: E402
                      VERSIONS, Sim, status_of)

OUTPUTS = {"QuadrotorPlant": PLANT_OUTPUTS, "LandingReference": REFERENCE_OUTPUTS, "AltitudeSensing": SENSING_OUTPUTS,
           "AltitudeController": CONTROLLER_OUTPUTS}

calls = 0


def poke(fn, *args, **kwargs):
    global calls
    calls += 1
    status = status_of(fn, *args, **kwargs)
    assert status in range(5), f"{fn} returned the illegal status {status}"
    return status


def recover(sim):
    """Back to step mode whatever happened."""
    poke(sim.fmu.reset)
    poke(sim.init)


def all_calls(sim, rng):
    """Every kind of call once, with plausible and implausible arguments."""
    outputs = OUTPUTS[sim.model]
    t = sim.time
    for fn, args in [
        (sim.fmu.doStep, (t, DT)),
        (sim.fmu.doStep, (t, -1.0)),
        (sim.fmu.doStep, (math.nan, DT)),
        (sim.get, outputs),
        (sim.get_vr, ("Float64", rng.randrange(2**32))),
        (sim.set_vr, ("Float64", rng.randrange(2**32), math.nan)),
        (sim.set_vr, ("Int32", 108, -(2**31))),
        (sim.set_vr, ("Boolean", 9, True)),
        (sim.enter_init, ()),
        (sim.exit_init, ()),
        (sim.terminate, ()),
        (sim.get_state, ()),
        (sim.deserialize, (bytes(rng.randrange(256) for _ in range(rng.randrange(300))),)),
        (sim.fmu.setDebugLogging, (True, ["logEvents", "no such category"])),
    ]:
        poke(fn, *args)


def null_arguments(sim):
    """NULL arrays with a non-zero count, and a NULL instance, for the raw C functions."""
    f, c = sim.fmu, sim.component
    if sim.v2:
        poke(f.fmi2GetReal, c, None, 1, None)
        poke(f.fmi2SetReal, c, None, 1, None)
        poke(f.fmi2GetBoolean, c, None, 3, None)
        poke(f.fmi2GetReal, None, None, 1, None)
        poke(f.fmi2SetDebugLogging, c, 1, 2, None)
        poke(f.fmi2SerializedFMUstateSize, c, None, None)
        poke(f.fmi2DeSerializeFMUstate, c, None, 10, None)
        poke(f.fmi2GetFMUstate, c, None)
    else:
        poke(f.fmi3GetFloat64, c, None, 1, None, 1)
        poke(f.fmi3SetFloat64, c, None, 1, None, 1)
        poke(f.fmi3GetBoolean, c, None, 3, None, 3)
        poke(f.fmi3GetFloat64, None, None, 1, None, 1)
        poke(f.fmi3SetDebugLogging, c, True, 2, None)
        poke(f.fmi3SerializedFMUStateSize, c, None, None)
        poke(f.fmi3DeserializeFMUState, c, None, 10, None)
        poke(f.fmi3GetFMUState, c, None)
        poke(f.fmi3DoStep, c, sim.time, DT, True, None, None, None, None)


def fuzz_states(sim, rng):
    """Every byte of a real serialized state flipped in turn: deserialize, and if accepted,
    set it and step a little."""
    recover(sim)
    for _ in range(50):
        poke(sim.step)
    state = sim.get_state()
    data = sim.serialize(state)
    sim.free_state(state)
    for i in range(len(data)):
        corrupt = bytearray(data)
        corrupt[i] ^= 1 << rng.randrange(8)
        holder = []
        if poke(lambda: holder.append(sim.deserialize(bytes(corrupt)))) == 0:
            poke(sim.set_state, holder[0])
            poke(sim.free_state, holder[0])
            for _ in range(3):
                poke(sim.step)
            poke(sim.get, *OUTPUTS[sim.model])
        recover(sim)


def main():
    rng = random.Random(20240613)
    for model in MODELS:
        for version in VERSIONS:
            # instantiate failures, many times
            bad = Sim(model, version, token="{not-the-token}", instantiate=False)
            for name in [None, b"", b" ", b"x"] * 25:
                assert not bad.try_instantiate(name=name)
            bad.close()

            sim = Sim(model, version, logging_on=True)  # every log category on: lots of messages
            all_calls(sim, rng)  # from Instantiated into Error
            all_calls(sim, rng)  # in Error
            recover(sim)
            all_calls(sim, rng)  # from step mode
            null_arguments(sim)
            recover(sim)
            fuzz_states(sim, rng)
            sim.close()

            # many live instances, freed in random order, some right after instantiation
            sims = [Sim(model, version, name=f"i{k}") for k in range(100)]
            for s in sims[::2]:
                s.init()
                s.step()
            rng.shuffle(sims)
            for s in sims:
                s.close()
            print(f"{model} FMI {version}: done, {calls} calls so far", flush=True)
    print(f"survived {calls} calls")


if __name__ == "__main__":
    main()
