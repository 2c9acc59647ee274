"""Obstacle avoidance with the P3DX's 16 ultrasonic sensors, in the style of the stock
Braitenberg script, run from outside through the ZMQ remote API: for 60 s of simulation the
robot wanders the arena and must never touch a wall or an obstacle.

Usage: sonar_avoid.py --port PORT [--seconds 60]
The walls and obstacles are read from the scene (/wall, /Cuboid, /Cylinder: position and
bounding box); touching means one coming within the robot's reach (the farthest corner of its
bounding box from the axle centre). Prints the closest approach; exits 1 on a touch or if the robot hardly
moved.
"""
import argparse
import math
import sys

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

ap = argparse.ArgumentParser()
ap.add_argument("--port", type=int, default=23000)
ap.add_argument("--seconds", type=float, default=60.0)
args = ap.parse_args()

client = RemoteAPIClient("127.0.0.1", args.port)
sim = client.require("sim")

robot = sim.getObject("/PioneerP3DX")
motor_left = sim.getObject("/PioneerP3DX/leftMotor")
motor_right = sim.getObject("/PioneerP3DX/rightMotor")
sensors = [sim.getObject("/PioneerP3DX/ultrasonicSensor", {"index": i}) for i in range(16)]

# The robot's reach: the farthest corner of its bounding box from the axle centre, seen from
# above.
corners = [(sim.getObjectFloatParam(robot, px), sim.getObjectFloatParam(robot, py))
           for px in (sim.objfloatparam_objbbox_min_x, sim.objfloatparam_objbbox_max_x)
           for py in (sim.objfloatparam_objbbox_min_y, sim.objfloatparam_objbbox_max_y)]
reach = max(math.hypot(cx, cy) for cx, cy in corners)

# Everything solid in the scene: axis-aligned boxes and upright cylinders.
solids = []
for alias in ["wall", "Cuboid", "Cylinder"]:
    i = 0
    while True:
        h = sim.getObject(f"/{alias}", {"index": i, "noError": True})
        if h < 0:
            break
        cx, cy, _ = sim.getObjectPosition(h, sim.handle_world)
        hx = sim.getObjectFloatParam(h, sim.objfloatparam_objbbox_max_x)
        hy = sim.getObjectFloatParam(h, sim.objfloatparam_objbbox_max_y)
        _, pure, _ = sim.getShapeGeomInfo(h)
        solids.append((pure == sim.primitiveshape_cylinder, cx, cy, hx, hy))
        i += 1
print(f"{len(solids)} walls and obstacles; robot reach {reach:.3f} m")

def clearance(x, y):
    best = math.inf
    for round_, cx, cy, hx, hy in solids:
        if round_:
            d = math.hypot(x - cx, y - cy) - hx
        else:
            dx, dy = max(abs(x - cx) - hx, 0.0), max(abs(y - cy) - hy, 0.0)
            d = math.hypot(dx, dy)
        best = min(best, d)
    return best

no_detection, max_detection, v0 = 0.5, 0.2, 2.0
brait_left = [-0.2, -0.4, -0.6, -0.8, -1, -1.2, -1.4, -1.6] + [0.0] * 8
brait_right = [-1.6, -1.4, -1.2, -1, -0.8, -0.6, -0.4, -0.2] + [0.0] * 8

sim.setStepping(True)
sim.startSimulation()
start = sim.getObjectPosition(robot, sim.handle_world)
closest, travelled, last = math.inf, 0.0, start
while sim.getSimulationTime() < args.seconds:
    detect = [0.0] * 16
    for i, s in enumerate(sensors):
        res, dist, _, _, _ = sim.readProximitySensor(s)
        if res > 0 and dist < no_detection:
            dist = max(dist, max_detection)
            detect[i] = 1 - (dist - max_detection) / (no_detection - max_detection)
    vl = v0 + sum(w * d for w, d in zip(brait_left, detect))
    vr = v0 + sum(w * d for w, d in zip(brait_right, detect))
    sim.setJointTargetVelocity(motor_left, vl)
    sim.setJointTargetVelocity(motor_right, vr)
    sim.step()
    p = sim.getObjectPosition(robot, sim.handle_world)
    closest = min(closest, clearance(p[0], p[1]))
    travelled += math.dist(p[:2], last[:2])
    last = p
t = sim.getSimulationTime()
sim.stopSimulation()
print(f"{t:.1f} s, {travelled:.1f} m travelled, closest approach {closest:.3f} m "
      f"(the body reaches {reach:.3f} m)")
if closest <= reach or travelled < 3.0:
    print("FAIL: the robot touched something, or hardly moved", file=sys.stderr)
    sys.exit(1)
