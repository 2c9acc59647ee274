"""Records the bytes the official Python client (coppeliasim-zmqremoteapi-client) sends for a few
calls with float, negative, wide-integer, long-text and map arguments, for the byte-comparison
test of odolab's request encoder (tests/fixtures/official-client-requests-args.tsv).

Usage: record_requests.py > tests/fixtures/official-client-requests-args.tsv
"""

import threading
from importlib.metadata import version

import cbor2
import zmq

import coppeliasim_zmqremoteapi_client as official
from coppeliasim_zmqremoteapi_client import RemoteAPIClient

UUID = "aafef914-4f96-4e06-856b-d84cdcdd9c93"
CALLS = [
    ("zmqRemoteApi.require", ["sim"]),
    ("sim.setJointTargetVelocity", [50, 1.5]),
    ("sim.setJointTargetVelocity", [51, -0.25]),
    ("sim.setJointTargetVelocity", [51, 0.0]),
    ("sim.setJointTargetVelocity", [50, 2.0512820512820515]),
    ("sim.addLog", [450, "odolab: R = 0.0975 m, L_half = 0.1655 m, dt = 0.05 s"]),
    ("sim.setStepping", [False]),
    ("sim.getObject", ["/PioneerP3DX", {"noError": True}]),
    ("sim.getObjectPose", [15, -1]),
    ("sim.getObjectPosition", [300, 70000]),
    ("sim.getObjectPosition", [15, -11]),
    ("sim.stopSimulation", []),
]


def main():
    ctx = zmq.Context()
    rep = ctx.socket(zmq.REP)
    port = rep.bind_to_random_port("tcp://127.0.0.1")
    recorded = []

    def serve():
        for _ in CALLS:
            recorded.append(rep.recv())
            rep.send(bytes.fromhex("a163726574a0"))  # {ret: {}}

    t = threading.Thread(target=serve)
    t.start()
    client = RemoteAPIClient("127.0.0.1", port)
    client.uuid = UUID
    for func, args in CALLS:
        client.call(func, args)
    t.join()
    print(f"# Requests sent by the official Python client coppeliasim-zmqremoteapi-client 2.0.4 "
          f"({official.cbor.__name__} {version(official.cbor.__name__)}), "
          f"recorded on the wire by tests/python/record_requests.py.")
    print(f"# One line per call: hex bytes <TAB> the decoded request. The client's uuid was {UUID}.")
    for raw in recorded:
        print(f"{raw.hex()}\t{cbor2.loads(raw)}")


if __name__ == "__main__":
    main()
