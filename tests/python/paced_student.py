"""Runs a student's program with each `sim.step()` taking at least one 50 ms step of wall time,
as a program that plots while it drives does — so that a browser watching `odolab check --web`
sees the check while it runs, not only after it (a bare program steps the twin far faster than
real time).

    python paced_student.py PROGRAM [ARGS...]"""
import runpy
import sys
import time

from coppeliasim_zmqremoteapi_client import RemoteAPIClient

STEP_S = 0.05
require = RemoteAPIClient.require


def paced_require(client, name, *args, **kwargs):
    module = require(client, name, *args, **kwargs)
    if name == "sim":
        step = module.step

        def paced_step(*a, **k):
            due = paced_step.last + STEP_S
            now = time.monotonic()
            if now < due:
                time.sleep(due - now)
            paced_step.last = time.monotonic()
            return step(*a, **k)

        paced_step.last = 0.0
        module.step = paced_step
    return module


RemoteAPIClient.require = paced_require
sys.argv = sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
