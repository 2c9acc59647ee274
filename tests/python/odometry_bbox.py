"""A student's odometry program, as course code for the P3DX writes it: the wheel radius from
the wheel's bounding box, the track from the motors' world positions, the wheels driven by
setJointTargetVelocity, the pose integrated from getJointVelocity each step and compared with
the ground truth the simulator gives (getObjectPosition / getObjectOrientation of the base).

Usage: odometry_bbox.py --port PORT [--seconds 20] [--max-rmse 0.15]
Prints the geometry it read and the position RMSE; exits 1 if the RMSE is above --max-rmse or
the geometry is not the stock P3DX's.
"""
import argparse
import math
import sys

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

ap = argparse.ArgumentParser()
ap.add_argument("--port", type=int, default=23000)
ap.add_argument("--seconds", type=float, default=20.0)
ap.add_argument("--max-rmse", type=float, default=0.15)
args = ap.parse_args()

client = RemoteAPIClient("127.0.0.1", args.port)
sim = client.require("sim")

robot = sim.getObject("/PioneerP3DX")
left_motor = sim.getObject("/PioneerP3DX/leftMotor")
right_motor = sim.getObject("/PioneerP3DX/rightMotor")
left_wheel = sim.getObject("/PioneerP3DX/leftMotor/leftWheel")

# Wheel radius: half the bounding box's extent across the wheel.
xmin = sim.getObjectFloatParam(left_wheel, sim.objfloatparam_objbbox_min_x)
xmax = sim.getObjectFloatParam(left_wheel, sim.objfloatparam_objbbox_max_x)
r = (xmax - xmin) / 2
# Track: the distance between the two motors, in the world.
pl = sim.getObjectPosition(left_motor, sim.handle_world)
pr = sim.getObjectPosition(right_motor, sim.handle_world)
track = math.dist(pl, pr)
print(f"wheel radius {r:.4f} m, track {track:.4f} m")

sim.setStepping(True)
sim.startSimulation()
dt = sim.getSimulationTimeStep()

def ground_truth():
    p = sim.getObjectPosition(robot, sim.handle_world)
    yaw = sim.getObjectOrientation(robot, sim.handle_world)[2]
    return p[0], p[1], yaw

x0, y0, th0 = ground_truth()
x, y, th = 0.0, 0.0, 0.0
sq_err, n = 0.0, 0
t = 0.0
while t < args.seconds:
    # A gentle curve: 0.2 m/s forward, 0.4 rad/s to the left.
    v, w = 0.2, 0.4
    sim.setJointTargetVelocity(left_motor, (v - w * track / 2) / r)
    sim.setJointTargetVelocity(right_motor, (v + w * track / 2) / r)
    sim.step()
    t = sim.getSimulationTime()
    wl = sim.getJointVelocity(left_motor)
    wr = sim.getJointVelocity(right_motor)
    vel = r * (wr + wl) / 2
    omega = r * (wr - wl) / track
    x += vel * math.cos(th + omega * dt / 2) * dt
    y += vel * math.sin(th + omega * dt / 2) * dt
    th += omega * dt
    gx, gy, _ = ground_truth()
    # Ground truth in the robot's initial frame.
    dx, dy = gx - x0, gy - y0
    ex = x - (math.cos(th0) * dx + math.sin(th0) * dy)
    ey = y - (-math.sin(th0) * dx + math.cos(th0) * dy)
    sq_err += ex * ex + ey * ey
    n += 1
sim.stopSimulation()

rmse = math.sqrt(sq_err / n)
print(f"{n} steps, {t:.2f} s: position RMSE {rmse:.4f} m")
ok = abs(r - 0.0975) < 1e-9 and abs(track - 0.331) < 1e-9 and n > 0 and rmse < args.max_rmse
if not ok:
    print("FAIL: geometry not the stock P3DX's, or RMSE too large", file=sys.stderr)
    sys.exit(1)
