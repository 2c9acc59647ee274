"""Place the robot, then drive a 1 m square with sim.wait (straights) and sim.step (turns),
reading the base's velocity with getObjectVelocity on the way — in the style of course code.

Usage: square_wait.py --port PORT
Checks that the robot starts where it was placed, that its speed on the straights is what the
wheels command (v = R w), that it turns left by about 90 degrees each corner, and that it comes
back near the corner it started from (odometry-free: the wheels and the floor are not perfect);
exits 1 otherwise.
"""
import argparse
import math
import sys

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

ap = argparse.ArgumentParser()
ap.add_argument("--port", type=int, default=23000)
args = ap.parse_args()

client = RemoteAPIClient("127.0.0.1", args.port)
sim = client.require("sim")
robot = sim.getObject("/PioneerP3DX")
left = sim.getObject("/PioneerP3DX/leftMotor")
right = sim.getObject("/PioneerP3DX/rightMotor")
R = sim.getObjectFloatParam(sim.getObject("/PioneerP3DX/leftMotor/leftWheel"),
                            sim.objfloatparam_objbbox_max_x)
L = math.dist(sim.getObjectPosition(left, -1), sim.getObjectPosition(right, -1))

failures = []
def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)

# Place the robot before the run: a corner of the square, facing +x.
corner = [-2.3, -2.3]
sim.setObjectPosition(robot, [corner[0], corner[1], R], sim.handle_world)
sim.setObjectOrientation(robot, [0, 0, 0], sim.handle_world)
sim.setStepping(True)
sim.startSimulation()
p = sim.getObjectPosition(robot, sim.handle_world)
check(abs(p[0] - corner[0]) < 1e-9 and abs(p[1] - corner[1]) < 1e-9, "the run starts where placed")

def wheels(v, w):
    sim.setJointTargetVelocity(left, (v - w * L / 2) / R)
    sim.setJointTargetVelocity(right, (v + w * L / 2) / R)

v, w = 0.2, 0.5
for side in range(4):
    wheels(v, 0.0)
    sim.wait(1.0 / v)
    lin, ang = sim.getObjectVelocity(robot)
    speed = math.hypot(lin[0], lin[1])
    check(abs(speed - v) < 0.02 and abs(ang[2]) < 0.05,
          f"side {side + 1}: {speed:.3f} m/s straight ahead")
    yaw0 = sim.getObjectOrientation(robot, -1)[2]
    wheels(0.0, w)
    t0 = sim.getSimulationTime()
    while sim.getSimulationTime() - t0 < (math.pi / 2) / w:
        sim.step()
    _, ang = sim.getObjectVelocity(robot)
    turned = math.atan2(math.sin(sim.getObjectOrientation(robot, -1)[2] - yaw0),
                        math.cos(sim.getObjectOrientation(robot, -1)[2] - yaw0))
    check(abs(turned - math.pi / 2) < 0.2 and ang[2] > 0.3,
          f"corner {side + 1}: turned {math.degrees(turned):.1f} degrees left")
wheels(0.0, 0.0)
sim.wait(0.5)
p = sim.getObjectPosition(robot, sim.handle_world)
gap = math.dist(p[:2], corner)
check(gap < 0.35, f"back {gap:.3f} m from the starting corner")
sim.stopSimulation()
if failures:
    sys.exit(1)
