"""Pioneer P3DX wheel odometry against ground truth, with the three homogeneous transforms of
the path — written the way a student writes the assignment, as a test program of `odolab check`.

Mistake: E2 and E3 exchanged (E2 computed as R T p, E3 as T R p).

Run it against CoppeliaSim (the scene's P3DX) or against odolab's twin:
    odolab check -- python tests/python/check_e2_e3_swapped.py [PORT]
PORT is where the ZMQ Remote API listens (if not given: $ODOLAB_CHECK_PORT, which `check` sets,
else 23000, the official client's default).
"""

import math
import os
import sys

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

PORT = int(sys.argv[1]) if len(sys.argv) > 1 else int(os.environ.get('ODOLAB_CHECK_PORT', 23000))
DURATION = 16.0                      # simulated seconds
ROT_DEG, TX, TY = 90.0, 2.0, 3.0     # E1 = R p, E2 = T R p, E3 = R T p


def wrap_pi(a):
    """Angle into [-pi, pi)."""
    return math.atan2(math.sin(a), math.cos(a))


def wheel_speeds(t):
    """The drive: a left curve, then a gentler right one (rad/s, left and right)."""
    if t < 9.0:
        return 1.5, 3.0
    return 3.0, 2.2


def transforms(x, y, th):
    """E1, E2, E3 of the odometry point (x, y)."""
    c, s = math.cos(math.radians(ROT_DEG)), math.sin(math.radians(ROT_DEG))
    e1 = [c * x - s * y, s * x + c * y]
    e2 = [c * (x + TX) - s * (y + TY), s * (x + TX) + c * (y + TY)]  # T, then R
    e3 = [e1[0] + TX, e1[1] + TY]                         # R, then T
    return e1, e2, e3


def publish(sim, t, x, y, th):
    """odolab's signals: the estimate and the three transformed points."""
    sim.setFloatArrayProperty(sim.handle_scene, 'signal.odolab.pose', [t, x, y, th])
    e1, e2, e3 = transforms(x, y, th)
    sim.setFloatArrayProperty(sim.handle_scene, 'signal.odolab.e1', e1)
    sim.setFloatArrayProperty(sim.handle_scene, 'signal.odolab.e2', e2)
    sim.setFloatArrayProperty(sim.handle_scene, 'signal.odolab.e3', e3)


def main():
    client = RemoteAPIClient('localhost', PORT)
    sim = client.require('sim')
    base = sim.getObject('/PioneerP3DX')
    left_motor = sim.getObject('/PioneerP3DX/leftMotor')
    right_motor = sim.getObject('/PioneerP3DX/rightMotor')
    wheel = sim.getObject('/PioneerP3DX/rightMotor/rightWheel')

    # The geometry, read from the scene.
    _, _, dims = sim.getShapeGeomInfo(wheel)
    R = dims[0] / 2.0                 # dims[0] is the wheel's diameter
    y_left = sim.getObjectPosition(left_motor, base)[1]
    y_right = sim.getObjectPosition(right_motor, base)[1]
    L_half = abs(y_right - y_left) / 2.0
    print(f'R = {R:.4f} m, L_half = {L_half:.4f} m')

    sim.setStepping(True)
    sim.startSimulation()
    x = y = th = 0.0
    t_prev = sim.getSimulationTime()

    while (t := sim.getSimulationTime()) < DURATION:
        wl_cmd, wr_cmd = wheel_speeds(t)
        sim.setJointTargetVelocity(left_motor, wl_cmd)
        sim.setJointTargetVelocity(right_motor, wr_cmd)
        sim.step()
        t = sim.getSimulationTime()
        dt = t - t_prev                   # this step's own time step
        t_prev = t
        wl = sim.getJointVelocity(left_motor)
        wr = sim.getJointVelocity(right_motor)
        v = R * (wr + wl) / 2.0
        omega = R * (wr - wl) / (2.0 * L_half)
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th = wrap_pi(th + omega * dt)
        publish(sim, t, x, y, th)

    sim.stopSimulation()
    print(f'odometry at t = {t:.2f} s: x = {x:.4f} m, y = {y:.4f} m, yaw = {th:.4f}')


if __name__ == '__main__':
    main()
