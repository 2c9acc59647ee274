"""The official Python client (coppeliasim-zmqremoteapi-client) against a ZMQ Remote API server:
requests per second and stepped sim.step latency (the reference program's whole loop is timed by
tests/python/reference_experiment.py). Run by bench/coppelia.sh next to odolab's figures.

Usage: coppelia.py --port PORT
"""

import argparse
import statistics
import time

from coppeliasim_zmqremoteapi_client import RemoteAPIClient


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    a = ap.parse_args()
    client = RemoteAPIClient(a.host, a.port)
    sim = client.require("sim")
    import coppeliasim_zmqremoteapi_client as official
    print(f"official Python client ({official.cbor.__name__}) against tcp://{a.host}:{a.port}")

    n = 5000
    t0 = time.perf_counter()
    for _ in range(n):
        sim.getSimulationTime()
    rps = n / (time.perf_counter() - t0)
    print(f"  requests/s, sequential (sim.getSimulationTime)    {rps:9.0f}  ({1e6 / rps:.1f} µs per round trip)")

    sim.setStepping(True)
    sim.startSimulation()
    lat = []
    for _ in range(2000):
        t = time.perf_counter()
        sim.step()
        lat.append((time.perf_counter() - t) * 1e6)
    lat.sort()
    print(f"  stepped sim.step latency, µs                       mean {statistics.mean(lat):.1f}, "
          f"p50 {lat[len(lat) // 2]:.1f}, p99 {lat[int(len(lat) * 0.99)]:.1f}")
    sim.stopSimulation()
    sim.setStepping(False)


if __name__ == "__main__":
    main()
