"""The reference odometry experiment's CoppeliaSim calls, made with the official Python client
(coppeliasim-zmqremoteapi-client) against `odolab serve-sim`, checking what comes back.

Usage: reference_experiment.py --port PORT --expect-cbor cbor2|cbor --stop-after SECONDS
                               [--switch-timing SECONDS]

Exits non-zero, saying which check failed, if any does. Prints the stepped loop's speed
(`loop: N steps in W s …`), which bench/coppelia.sh reads. --switch-timing calls
sim.setThreadSwitchTiming once the simulation runs (the add-on's request window before each step,
as `odolab run --sim-queue-window` does); the run ends stopped, so it is not set back.
"""

import argparse
import math
import sys
import time

import coppeliasim_zmqremoteapi_client as official
from coppeliasim_zmqremoteapi_client import RemoteAPIClient

failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what, flush=True)
    if not ok:
        failures.append(what)


def close(a, b, tol=1e-9):
    return abs(a - b) <= tol


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--expect-cbor", choices=["cbor2", "cbor"], required=True)
    ap.add_argument("--stop-after", type=float, required=True)
    ap.add_argument("--switch-timing", type=float)
    a = ap.parse_args()

    # The official client imports cbor2 if it can, else cbor: make sure this run uses the one
    # it is meant to test.
    check(official.cbor.__name__ == a.expect_cbor,
          f"the official client uses the `{a.expect_cbor}` module (it uses `{official.cbor.__name__}`)")

    client = RemoteAPIClient(a.host, a.port)
    sim = client.require("sim")

    # Set-up, as the reference program does it.
    sim.setStepping(True)
    sim.startSimulation()
    base = sim.getObject("/PioneerP3DX")
    left = sim.getObject("/PioneerP3DX/leftMotor")
    right = sim.getObject("/PioneerP3DX/rightMotor")
    right_wheel = sim.getObject("/PioneerP3DX/rightMotor/rightWheel")
    check(len({base, left, right, right_wheel}) == 4, "four distinct object handles")
    check(sim.getObject("/leftMotor") == left and sim.getObject("/rightMotor/rightWheel") == right_wheel,
          "unique aliases resolve from the root")
    dt = sim.getSimulationTimeStep()
    pl = sim.getObjectPosition(left, base)
    pr = sim.getObjectPosition(right, base)
    l_half = 0.5 * abs(pr[1] - pl[1])
    result, pure_type, dims = sim.getShapeGeomInfo(right_wheel)
    r = dims[0] / 2
    check(result & 2 != 0 and pure_type == sim.primitiveshape_cylinder,
          f"the right wheel is a primitive cylinder (result {result}, type {pure_type})")
    check(close(r, 0.0975), f"R = {r} (0.0975 expected)")
    check(close(l_half, 0.1655), f"L_half = {l_half} (0.1655 expected)")
    check(close(dt, 0.05), f"dt = {dt} (0.05 expected)")
    p0 = sim.getObjectPosition(base, -1)
    o0 = sim.getObjectOrientation(base, -1)
    sim.addLog(sim.verbosity_scriptinfos, f"reference experiment: R={r} L_half={l_half} dt={dt}")

    # Errors come back in CoppeliaSim's words.
    try:
        sim.getObject("/NoSuchRobot")
        check(False, "an unknown path raises")
    except Exception as e:
        check("object does not exist" in str(e), f"an unknown path raises: {str(e).splitlines()[0]}")
    try:
        client.call("sim.noSuchFunction", [])
        check(False, "an unknown function raises")
    except Exception as e:
        check(str(e) == "No such function: sim.noSuchFunction", f"an unknown function raises: {e}")

    # A versioned module, as newer scripts ask for it: the add-on's zmqRemoteApi.require strips
    # the `-N` and serves `sim`; `info` of a name that does not exist is null. The official
    # client's require strips the suffix too since upstream 92b2fc5 (June 2025); PyPI's 2.0.4
    # (April 2024) asks info('sim-2'), which the add-on answers null, and fails on it (against
    # CoppeliaSim too): with that client, make the newer client's two calls.
    client2 = RemoteAPIClient(a.host, a.port)
    try:
        sim2 = client2.require("sim-2")
        how = "client.require('sim-2')"
    except AttributeError:
        check(client2.call("zmqRemoteApi.info", ["sim-2"]) is None,
              "info('sim-2') is null, as the add-on answers it")
        client2.call("zmqRemoteApi.require", ["sim-2"])
        sim2 = client2.getObject("sim")
        how = "zmqRemoteApi.require('sim-2'), then the sim object (as the newer client's require)"
    check(sim2.getObject("/PioneerP3DX") == base, f"{how} serves the sim module")
    check(sim2.simulation_stopped == 0, "sim-2 has sim's constants")
    check(client.call("zmqRemoteApi.info", ["noSuchModule"]) is None,
          "info of an unknown name is null")
    del sim2, client2

    if a.switch_timing is not None:
        sim.setThreadSwitchTiming(a.switch_timing)

    # The stepped loop, until the twin presses Stop (--stop-after).
    steps, last_t, times = 0, sim.getSimulationTime(), []
    step_latency = []
    start = time.monotonic()
    while True:
        state = sim.getSimulationState()
        if state == sim.simulation_stopped:
            break
        if state & sim.simulation_paused:
            time.sleep(0.05)
            continue
        t_step = time.perf_counter()
        sim.step()
        step_latency.append(time.perf_counter() - t_step)
        t = sim.getSimulationTime()
        if t <= last_t:
            continue  # the step that found the simulation stopped: the loop ends above
        w_r = sim.getJointVelocity(right)
        w_l = sim.getJointVelocity(left)
        pos = sim.getObjectPosition(base, -1)
        ori = sim.getObjectOrientation(base, -1)
        times.append(t - last_t)
        last_t = t
        steps += 1
        if time.monotonic() - start > 120:
            check(False, "the twin stopped the run within 120 s")
            break

    wall = time.monotonic() - start
    step_latency.sort()
    print(f"loop: {steps} steps in {wall:.3f} s: {steps / wall:.0f} steps/s, "
          f"{1000 * wall / max(steps, 1):.3f} ms per step; sim.step latency p50 "
          f"{1000 * step_latency[len(step_latency) // 2]:.3f} ms", flush=True)

    expected_steps = round(a.stop_after / 0.05)
    check(steps == expected_steps, f"{steps} steps before the twin stopped ({expected_steps} expected)")
    check(all(close(d, dt) for d in times), "sim time advanced by dt at every step")
    moved = math.hypot(pos[0] - p0[0], pos[1] - p0[1])
    check(moved > 0.1, f"the robot moved {moved:.3f} m")
    check(abs(ori[2] - o0[2]) > 1e-3, "the heading changed")
    check(abs(w_l) > 0.1 and abs(w_r) > 0.1, f"the wheels turn ({w_l:.3f}, {w_r:.3f} rad/s)")
    check(sim.getSimulationState() == sim.simulation_stopped, "the simulation ended stopped")

    if failures:
        print(f"{len(failures)} check(s) failed", file=sys.stderr)
        sys.exit(1)
    print(f"all checks passed ({steps} steps, cbor module {official.cbor.__name__})")


if __name__ == "__main__":
    main()
