"""The browser bench's baseline: a minimal live stream from rerun's own Python SDK, the issue's
"five scalars and one line segment per step at 20 Hz", served the way odolab serves its lesson
(gRPC, history for late joiners) on a `sim_time` timeline, paced at 1x.
    python bench/baseline_stream.py GRPC_PORT SECONDS"""
import math
import sys
import time

import rerun as rr

port, seconds = int(sys.argv[1]), float(sys.argv[2])
rr.init("baseline")
rr.serve_grpc(grpc_port=port, server_memory_limit="2GiB")
for k in range(5):
    rr.log(f"plots/s{k}", rr.SeriesLines(names=f"s{k}"), static=True)
print("serving", flush=True)
start = time.monotonic()
dt = 0.05
x = y = 0.0
step = 0
while step * dt <= seconds:
    t = step * dt
    # Paced like odolab: step k at start + k·dt.
    delay = start + t - time.monotonic()
    if delay > 0:
        time.sleep(delay)
    rr.set_time("sim_time", duration=t)
    rr.set_time("step", sequence=step)
    for k in range(5):
        rr.log(f"plots/s{k}", rr.Scalars(math.sin(0.1 * t + k)))
    nx, ny = math.cos(0.05 * t) * 3, math.sin(0.05 * t) * 3
    rr.log("world/path", rr.LineStrips2D([[[x, y], [nx, ny]]]))
    x, y = nx, ny
    step += 1
print("done", flush=True)
time.sleep(5)
