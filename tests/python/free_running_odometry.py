"""A student's odometry program that does not step the simulation: CoppeliaSim (here the twin
under `odolab check`) runs on its own clock, and the program polls it — reads the time, and when
it has moved on, both wheels — integrates Euler odometry with each step's own Δt and publishes
its estimate through `signal.odolab.pose`, until the simulation is stopped. Official client
(coppeliasim-zmqremoteapi-client); connects where `odolab check` says (ODOLAB_CHECK_PORT), else
to the client's default port. Used by .ci/checks/check-program.sh for the live view."""
import math
import os
import time

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

client = RemoteAPIClient("localhost", int(os.environ.get("ODOLAB_CHECK_PORT", "23000")))
sim = client.require("sim")
base = sim.getObject("/PioneerP3DX")
left = sim.getObject("/PioneerP3DX/leftMotor")
right = sim.getObject("/PioneerP3DX/rightMotor")
wheel = sim.getObject("/PioneerP3DX/rightMotor/rightWheel")
r = sim.getShapeGeomInfo(wheel)[2][0] / 2
l_half = abs(sim.getObjectPosition(right, base)[1] - sim.getObjectPosition(left, base)[1]) / 2
print(f"free running: R = {r} m, L_half = {l_half} m", flush=True)

sim.startSimulation()
x = y = yaw = 0.0
last_t = sim.getSimulationTime()
steps = 0
while sim.getSimulationState() != sim.simulation_stopped:
    t = sim.getSimulationTime()
    if t <= last_t:
        time.sleep(0.005)
        continue
    wl, wr = sim.getJointVelocity(left), sim.getJointVelocity(right)
    dt, last_t = t - last_t, t
    v, w = r * (wr + wl) / 2, r * (wr - wl) / (2 * l_half)
    x, y = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt
    yaw = math.atan2(math.sin(yaw + w * dt), math.cos(yaw + w * dt))
    sim.setFloatArrayProperty(sim.handle_scene, "signal.odolab.pose", [t, x, y, yaw])
    steps += 1
    if steps % 100 == 0:
        print(f"t = {t:.2f} s: ({x:.3f}, {y:.3f}, {math.degrees(yaw):.1f} deg)", flush=True)
print(f"stopped after {steps} steps read", flush=True)
