"""The twin's `sim` API through the official Python client (coppeliasim-zmqremoteapi-client),
one group of functions at a time, each value checked against the scene `serve-sim --scene arena`
serves: the stock P3DX (R = 0.0975 m, L_half = 0.1655 m, dt = 0.05 s) in a 6 m x 6 m walled
arena (inner faces at x, y = +-3 m), starting at (-1.6, -1.9) facing 35 degrees.

Usage: twin_api.py --port PORT

Exits non-zero, saying which check failed, if any does.
"""

import argparse
import math
import sys
import threading
import time

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

failures = []
R, L_HALF, DT = 0.0975, 0.1655, 0.05


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what, flush=True)
    if not ok:
        failures.append(what)


def close(a, b, tol=1e-9):
    return all(abs(x - y) <= tol for x, y in zip(a, b)) if isinstance(a, (list, tuple)) \
        else abs(a - b) <= tol


def raises(f, *needles):
    try:
        f()
    except Exception as e:  # the client raises a plain Exception with the server's text
        return all(n in str(e) for n in needles)
    return False


def quat_mul(a, b):  # x y z w
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz]


def names(sim):
    # Attribute lookups succeed as against CoppeliaSim: the whole sim-1 table is listed.
    for f in ["getObjectFloatParam", "readProximitySensor", "setObjectPosition",
              "getObjectVelocity", "getObjectMatrix", "setFloatProperty", "setFloatSignal",
              "getVisionSensorImg", "addDrawingObject"]:
        check(callable(getattr(sim, f, None)), f"sim.{f} is a function")
    check(sim.handleflag_wxyzquat == 0x01000000, "sim.handleflag_wxyzquat = 0x01000000")
    check(sim.objfloatparam_objbbox_max_x == 18 and sim.handle_scene == -12,
          "bounding-box parameter and handle_scene constants have CoppeliaSim's values")
    check(raises(lambda: sim.getVisionSensorImg(1), "sim.getVisionSensorImg", "does not simulate"),
          "a function the twin does not simulate fails, naming itself")


def geometry(sim):
    left_wheel = sim.getObject("/PioneerP3DX/leftMotor/leftWheel")
    right_wheel = sim.getObject("/PioneerP3DX/rightMotor/rightWheel")
    p = sim.objfloatparam_objbbox_min_x
    lo = [sim.getObjectFloatParam(right_wheel, p + i) for i in range(3)]
    hi = [sim.getObjectFloatParam(right_wheel, p + 3 + i) for i in range(3)]
    check(close(hi[0] - lo[0], 2 * R) and close(hi[1] - lo[1], 2 * R),
          f"the wheel's bounding box is 2R wide in x and y ({hi[0] - lo[0]})")
    check(close(sim.getObjectFloatParam(left_wheel, sim.objfloatparam_objbbox_max_x), R),
          "objbbox_max_x of the left wheel is R")
    lm = sim.getObjectPosition(sim.getObject("/PioneerP3DX/leftMotor"), sim.handle_world)
    rm = sim.getObjectPosition(sim.getObject("/PioneerP3DX/rightMotor"), sim.handle_world)
    check(close(math.dist(lm, rm), 2 * L_HALF, 1e-12), "the motors' world positions are 2 L_half apart")
    motor = sim.getObject("/PioneerP3DX/leftMotor")
    check(raises(lambda: sim.getObjectFloatParam(motor, sim.objfloatparam_objbbox_max_x),
                 "getObjectFloatParam"), "a joint has no bounding box: an error, not a value")
    check(sim.getObjectInt32Param(motor, sim.jointintparam_motor_enabled) == 1,
          "the motor is enabled")


def handles_with_flags(sim):
    base = sim.getObject("/PioneerP3DX")
    q = sim.getObjectQuaternion(base, sim.handle_world)
    qw = sim.getObjectQuaternion(base | sim.handleflag_wxyzquat, sim.handle_world)
    check(close(qw, [q[3], q[0], q[1], q[2]]), "with handleflag_wxyzquat the quaternion is w-first")
    check(close(q, [0, 0, math.sin(math.radians(35) / 2), math.cos(math.radians(35) / 2)], 1e-9),
          "the base faces 35 degrees")
    pose = sim.getObjectPose(base | sim.handleflag_wxyzquat, sim.handle_world)
    check(close(pose[:2], [-1.6, -1.9]) and close(pose[3:], qw), "getObjectPose takes the flag too")
    m = sim.getObjectMatrix(base, sim.handle_world)
    c, s = math.cos(math.radians(35)), math.sin(math.radians(35))
    check(len(m) == 12 and close([m[0], m[1], m[4], m[5], m[3], m[7]], [c, -s, s, c, -1.6, -1.9]),
          "getObjectMatrix is [R | t] row by row")
    wheel = sim.getObject("/PioneerP3DX/leftMotor/leftWheel")
    motor = sim.getObject("/PioneerP3DX/leftMotor")
    check(close(sim.getObjectPosition(wheel, sim.handle_parent), [0, 0, 0]),
          "the wheel sits on its motor (handle_parent)")
    check(close(sim.getObjectPosition(motor, base), [0, L_HALF, 0]), "the left motor at +L_half")


def sonars(sim):
    sensors = [sim.getObject(f"/PioneerP3DX/ultrasonicSensor[{i}]") for i in range(16)]
    check(len(set(sensors)) == 16, "16 distinct ultrasonic sensors")
    base = sim.getObject("/PioneerP3DX")
    left, right = sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")
    sim.setJointTargetVelocity(left, 0)
    sim.setJointTargetVelocity(right, 0)
    # Face the east wall (inner face x = 3) from x = 2: sensors 4 and 5 (index 3, 4) sit at
    # x = 0.166 and look 10 degrees left and right; their cones' straight-ahead edge meets the
    # wall 3 - 2.166 = 0.834 m away.
    sim.setObjectPosition(base, [2.0, 0.0, R], sim.handle_world)
    sim.setObjectOrientation(base, [0, 0, 0], sim.handle_world)
    sim.step()
    res, dist, point, obj, normal = sim.readProximitySensor(sensors[3])
    check(res == 1 and close(dist, 0.834, 1e-6), f"sensor 4 reads the wall 0.834 m away ({dist})")
    check(close(math.sqrt(sum(p * p for p in point)), dist, 1e-9),
          "the detected point is `distance` from the sensor")
    wall = sim.getObject("/wall[3]")
    check(obj == wall, "the detected object is the east wall")
    check(close(normal[1], 0.0) and normal[2] < 0, "the surface normal faces the sensor")
    res5 = sim.readProximitySensor(sensors[4])
    check(res5[0] == 1 and close(res5[1], 0.834, 1e-6), "sensor 5 too")
    check(sim.readProximitySensor(sensors[11])[0] == 0, "the rear sensor 12 sees nothing within 1 m")
    check(sim.checkProximitySensor(sensors[3], wall)[0] == 1 and
          sim.checkProximitySensor(sensors[3], sim.getObject("/Floor"))[0] == 0,
          "checkProximitySensor detects the wall, not the floor")
    # A reading is the last step's sensing: after a teleport it changes at the next step;
    # checkProximitySensor computes now.
    sim.setObjectPosition(base, [2.3, 0.0, R], sim.handle_world)
    check(sim.readProximitySensor(sensors[3])[1] == dist, "right after a teleport: the last step's reading")
    now = sim.checkProximitySensor(sensors[3], sim.handle_all)
    check(now[0] == 1 and close(now[1], 0.534, 1e-6), f"checkProximitySensor computes now ({now[1]})")
    sim.step()
    check(close(sim.readProximitySensor(sensors[3])[1], 0.534, 1e-6), "after the next step: the new reading")
    sim.setObjectPosition(base, [2.0, 0.0, R], sim.handle_world)
    closest = sim.handleProximitySensor(sim.handle_all)
    check(closest[0] == 1 and closest[1] <= dist + 1e-9, "handleProximitySensor(handle_all): the closest of all, now")
    check(close(sim.readProximitySensor(sensors[3])[1], dist, 1e-6), "... and every sensor reads anew")
    check(raises(lambda: sim.handleProximitySensor(sensors[3]), "not tagged for explicit handling"),
          "one sensor alone is not handled explicitly (the stock sensors are not tagged for it)")
    check(raises(lambda: sim.resetProximitySensor(sensors[3]), "not tagged for explicit handling"),
          "nor reset alone")
    sim.resetProximitySensor(sim.handle_all)
    check(sim.readProximitySensor(sensors[3])[0] == 0, "resetProximitySensor(handle_all): nothing detected")
    check(raises(lambda: sim.readProximitySensor(base), "readProximitySensor"),
          "the base is not a proximity sensor")


def caster(sim):
    wheel = sim.getObject("/PioneerP3DX/caster_freeJoint1/caster_link/caster_freeJoint2/caster_wheel")
    check(sim.getObject("/PioneerP3DX/caster_wheel") == wheel,
          "a path segment is found anywhere below the previous one")
    chain, h = [], wheel
    while h != -1:
        chain.append(sim.getObjectAlias(h))
        h = sim.getObjectParent(h)
    check(chain == ["caster_wheel", "caster_freeJoint2", "caster_link", "caster_freeJoint1", "PioneerP3DX"],
          f"the caster's chain below the base ({chain})")
    p = sim.objfloatparam_objbbox_min_x
    width = sim.getObjectFloatParam(wheel, p + 3) - sim.getObjectFloatParam(wheel, p)
    check(close(width, 0.075, 1e-12), f"the caster wheel is 75 mm across ({width})")
    check(close(sim.getObjectPosition(wheel, sim.handle_world)[2], 0.0375, 1e-12),
          "the caster wheel touches the floor")
    swivel = sim.getObject("/PioneerP3DX/caster_freeJoint1")
    check(sim.getJointType(swivel) == sim.joint_revolute, "the swivel is a revolute joint")
    check(raises(lambda: sim.getJointPosition(swivel), "caster"),
          "the caster's free joints are not simulated: an error, not an angle")


def paths(sim):
    base = sim.getObject("/PioneerP3DX")
    left = sim.getObject("/PioneerP3DX/leftMotor")
    check(sim.getObject("./leftMotor", {"proxy": base}) == left, "a relative path from a proxy object")
    check(sim.getObject("/PioneerP3DX/left*") == left, "a wildcard")
    by_index = [sim.getObject("/PioneerP3DX/ultrasonic*", {"index": i}) for i in range(16)]
    check(by_index == [sim.getObject(f"/PioneerP3DX/ultrasonicSensor[{i}]") for i in range(16)],
          "the index option over a wildcard counts the 16 sensors in order")
    check(sim.getObject("/PioneerP3DX/ultrasonic*", {"index": 16, "noError": True}) == -1,
          "past the last match: -1 with noError")
    check(raises(lambda: sim.getObject("PioneerP3DX_leftMotor"),
                 "alias/path ('PioneerP3DX_leftMotor') is ill formatted"),
          "sim.getObject takes paths only, as CoppeliaSim's")
    check(sim.getObjectHandle("PioneerP3DX_leftMotor") == left, "sim.getObjectHandle still finds old names")
    check(raises(lambda: sim.getObject("./leftMotor", {"proxy": 4242}), "proxy object does not exist"),
          "an unknown proxy")


def joints(sim):
    left = sim.getObject("/PioneerP3DX/leftMotor")
    sim.setJointTargetPosition(left, 0.7)
    check(sim.getJointTargetPosition(left) == 0.7,
          "setJointTargetPosition is stored (and ignored in velocity control)")
    sim.setJointPosition(left, 1.25)
    check(sim.getJointPosition(left) == 1.25, "setJointPosition shows until the next step")
    check(raises(lambda: sim.getJointForce(left), "no dynamics engine"),
          "getJointForce: the twin has no torques to give")


def wait_for_signal(sim, host, port):
    def setter():
        other = RemoteAPIClient(host, port).require("sim")
        t0 = other.getSimulationTime()
        deadline = time.time() + 60
        while other.getSimulationTime() < t0 + 0.2 and time.time() < deadline:
            time.sleep(0.005)
        other.setInt32Signal("odolab.go", 9)
    t0 = sim.getSimulationTime()
    thread = threading.Thread(target=setter)
    thread.start()
    got = sim.waitForSignal("odolab.go")
    thread.join()
    check(got == 9 and sim.getSimulationTime() >= t0 + 0.2,
          f"sim.waitForSignal steps until another client sets the signal ({got})")
    sim.setFloatProperty(sim.handle_scene, "signal.odolab.ready", 1.5)
    check(sim.waitForSignal(sim.handle_scene, "odolab.ready") == 1.5,
          "sim.waitForSignal(target, name) on a signal property")


def velocity(sim):
    base = sim.getObject("/PioneerP3DX")
    left, right = sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")
    sim.setObjectPosition(base, [0.0, -2.0, R], sim.handle_world)
    sim.setObjectOrientation(base, [0, 0, 0], sim.handle_world)
    sim.setJointTargetVelocity(left, 2.0)
    sim.setJointTargetVelocity(right, 2.0)
    for _ in range(30):
        sim.step()
    lin, ang = sim.getObjectVelocity(base)
    check(1.5 * R < lin[0] < 2.1 * R and abs(lin[1]) < 0.05 and abs(ang[2]) < 0.2,
          f"driving straight along +x at about 2 rad/s x R ({lin}, {ang})")
    p0 = sim.getObjectPosition(base, sim.handle_world)
    sim.step()
    p1 = sim.getObjectPosition(base, sim.handle_world)
    lin2, _ = sim.getObjectVelocity(base)
    check(close(lin2[0], (p1[0] - p0[0]) / DT, 1e-9), "the velocity is the step's displacement / dt")


def teleport(sim):
    base = sim.getObject("/PioneerP3DX")
    sim.setObjectPosition(base, [1.0, 2.0, R], sim.handle_world)
    check(close(sim.getObjectPosition(base, sim.handle_world)[:2], [1.0, 2.0]),
          "a teleport while running: the ground truth follows at once")
    sim.setObjectPose(base | sim.handleflag_wxyzquat,
                      [0.5, 0.5, R, math.cos(0.25), 0, 0, math.sin(0.25)], sim.handle_world)
    check(close(sim.getObjectOrientation(base, sim.handle_world)[2], 0.5, 1e-12),
          "setObjectPose with a w-first quaternion turns the base by 0.5 rad")
    sim.setObjectQuaternion(base | sim.handleflag_wxyzquat, [math.cos(0.4), 0, 0, math.sin(0.4)],
                            sim.handle_world)
    check(close(sim.getObjectOrientation(base, sim.handle_world)[2], 0.8, 1e-12) and
          close(sim.getObjectPosition(base, sim.handle_world)[:2], [0.5, 0.5]),
          "setObjectQuaternion with a w-first quaternion turns the base in place by 0.8 rad")
    c, s = math.cos(-1.0), math.sin(-1.0)
    sim.setObjectMatrix(base, [c, -s, 0, 0.2, s, c, 0, -0.3, 0, 0, 1, R], sim.handle_world)
    check(close(sim.getObjectPosition(base, sim.handle_world), [0.2, -0.3, R]) and
          close(sim.getObjectOrientation(base, sim.handle_world)[2], -1.0, 1e-12),
          "setObjectMatrix places and turns the base")
    wheel = sim.getObject("/PioneerP3DX/leftMotor/leftWheel")
    check(raises(lambda: sim.setObjectPosition(wheel, [0, 0, 0], sim.handle_world), "only the robot base"),
          "only the base can be placed")


def signals(sim, other):
    sim.setFloatArrayProperty(sim.handle_scene, "signal.odolab.pose", [1.0, 2.0, 3.0, 0.5])
    check(other.getFloatArrayProperty(other.handle_scene, "signal.odolab.pose") == [1.0, 2.0, 3.0, 0.5],
          "a float-array signal set by one client is read by another")
    sim.setFloatSignal("odolab.x", 0.25)
    check(other.getFloatSignal("odolab.x") == 0.25, "a legacy float signal too")
    check(other.getFloatSignal("nobody") is None, "a signal nobody set reads None")
    check(other.getFloatProperty(other.handle_scene, "signal.nobody", {"noError": True}) is None,
          "noError turns the missing signal into None")
    check(raises(lambda: other.getFloatProperty(other.handle_scene, "signal.nobody"),
                 "property is unknown"), "without noError it is an error")
    sim.setIntProperty(sim.handle_scene, "signal.n", 37)
    sim.setStringProperty(sim.handle_scene, "signal.who", "twin")
    check(other.getIntProperty(other.handle_scene, "signal.n") == 37 and
          other.getStringProperty(other.handle_scene, "signal.who") == "twin",
          "int and string signals")
    other.removeProperty(other.handle_scene, "signal.n")
    check(sim.getIntProperty(sim.handle_scene, "signal.n", {"noError": True}) is None,
          "removeProperty removes it for everyone")
    sim.setInt32Signal("k", 5)
    sim.clearInt32Signal("k")
    check(other.getInt32Signal("k") is None, "clearInt32Signal")
    sim.setStringSignal("s", "hello")
    check(other.getStringSignal("s") == "hello", "string signals")


def params(sim):
    check(sim.getFloatParam(sim.floatparam_simulation_time_step) == DT, "the time step parameter")
    check(sim.getInt32Param(sim.intparam_program_version) >= 40600, "a CoppeliaSim 4.x version")
    check(sim.getBoolParam(sim.boolparam_realtime_simulation) is False, "not real time")
    t0 = sim.getSystemTime()
    time.sleep(0.05)
    check(sim.getSystemTime() - t0 >= 0.04, "getSystemTime counts seconds")
    sim.addLog(sim.verbosity_scriptinfos, "twin_api.py says hello")
    check(raises(lambda: sim.addLog(12345, "x"), "verbosity"), "an invalid verbosity is refused")
    # sim-1's sim.wait: step while `getSimulationTime() - start < dt`, return the overshoot.
    t = sim.getSimulationTime()
    left = sim.wait(0.12)
    elapsed = sim.getSimulationTime() - t
    check(close(elapsed, 0.15, 1e-9) and close(left, elapsed - 0.12, 1e-12),
          f"sim.wait(0.12) steps 3 steps and returns the overshoot ({elapsed}, {left})")
    t = sim.getSimulationTime()
    left = sim.wait(0.2)
    elapsed = sim.getSimulationTime() - t
    check(elapsed > 0.2 - 1e-9 and elapsed < 0.25 + 1e-9 and close(left, elapsed - 0.2, 1e-12),
          f"sim.wait(0.2) steps until 0.2 s have passed ({elapsed}, {left})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    a = ap.parse_args()
    client = RemoteAPIClient(a.host, a.port)
    sim = client.require("sim")
    other_client = RemoteAPIClient(a.host, a.port)
    other = other_client.require("sim")

    names(sim)
    geometry(sim)
    caster(sim)
    paths(sim)
    handles_with_flags(sim)
    sim.setStepping(True)
    sim.startSimulation()
    sonars(sim)
    velocity(sim)
    teleport(sim)
    joints(sim)
    signals(sim, other)
    wait_for_signal(sim, a.host, a.port)
    params(sim)
    sim.stopSimulation()
    check(other.getFloatSignal("odolab.x") == 0.25, "signals outlive the simulation run")

    if failures:
        print(f"{len(failures)} check(s) failed", file=sys.stderr)
        sys.exit(1)
    print("twin API: every check passed")


if __name__ == "__main__":
    main()
