"""A client other than the official Python one: DQ Robotics' CoppeliaSim interface
(`dqrobotics-interface-coppeliasim-zmq` on PyPI), a C++ library built on CoppeliaSim's own C++
ZMQ remote API client (cppzmq + jsoncons), wrapped for Python. It asks for poses with handles
or-ed with sim.handleflag_wxyzquat and w-first quaternions, drives joints by name, and steps
with sim.step — the calls of item 3 as another client library makes them.

Usage: dqrobotics_client.py --port PORT
Exits 1, saying which check failed, if any does.
"""
import argparse
import math
import sys

import numpy as np
from dqrobotics import DQ, E_, k_, vec3, vec4
from dqrobotics.interfaces.coppeliasim import DQ_CoppeliaSimInterfaceZMQ

ap = argparse.ArgumentParser()
ap.add_argument("--port", type=int, required=True)
args = ap.parse_args()

failures = []
def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what, flush=True)
    if not ok:
        failures.append(what)

R = 0.0975
cs = DQ_CoppeliaSimInterfaceZMQ()
check(cs.connect("127.0.0.1", args.port, 5000), "connected")
base = "/PioneerP3DX"
motors = ["/PioneerP3DX/leftMotor", "/PioneerP3DX/rightMotor"]

t = vec3(cs.get_object_translation(base))
check(np.allclose(t, [-1.6, -1.9, R], atol=1e-9), f"the base's translation {t}")
r = vec4(cs.get_object_rotation(base))
half = math.radians(35) / 2
check(np.allclose(r, [math.cos(half), 0, 0, math.sin(half)], atol=1e-9),
      f"the base's rotation is 35 degrees about z, w first ({r})")
pose = cs.get_object_pose(base)
check(np.allclose(vec3(pose.translation()), t, atol=1e-9), "get_object_pose agrees")

cs.set_stepping_mode(True)
cs.start_simulation()
cs.set_joint_target_velocities(motors, np.array([2.0, 2.0]))
for _ in range(40):
    cs.trigger_next_simulation_step()
w = cs.get_joint_velocities(motors)
check(np.all(np.abs(np.asarray(w).ravel() - 2.0) < 0.2), f"both wheels turn at about 2 rad/s ({w})")
moved = vec3(cs.get_object_translation(base))
check(math.dist(moved[:2], t[:2]) > 0.2 * R * 40 * 0.05 * 2,
      f"the base moved forward ({moved})")
q = cs.get_joint_positions(motors)
check(np.all(np.isfinite(q)), "joint positions")

# Teleport: a unit dual quaternion x = r + 1/2 E t r.
rot = math.cos(0.25) + k_ * math.sin(0.25)
target = DQ([0.0, 0.5, -0.5, R])
x = rot + 0.5 * E_ * target * rot
cs.set_object_pose(base, x)
cs.trigger_next_simulation_step()
after = vec3(cs.get_object_translation(base))
check(math.dist(after[:2], [0.5, -0.5]) < 0.05, f"set_object_pose teleported the base ({after})")
yaw = 2 * math.atan2(vec4(cs.get_object_rotation(base))[3], vec4(cs.get_object_rotation(base))[0])
check(abs(yaw - 0.5) < 0.05, f"and turned it to 0.5 rad ({yaw:.3f})")
cs.stop_simulation()

if failures:
    sys.exit(1)
print("dqrobotics client: every check passed")
