#!/usr/bin/env python3
"""Independent check of an odolab recording with rerun-sdk's own reader (rerun 0.36.3).

Usage: check_rrd.py RECORDING.rrd EXPECTED_STEPS [LAYOUT.rbl]
Checks: every per-step entity has EXPECTED_STEPS rows on the sim_time timeline (the label
places a marker's entity also holds every few steps, a Points2D of their own, not counted); the
blueprint (embedded, and in LAYOUT.rbl if given) is a Tabs container whose tabs are, in order, the
four windows and "5 Frames". Exits non-zero with a message on the first failure."""
import sys
from collections import Counter

from rerun.experimental import RrdReader

PER_STEP = [
    "/plots/x/odo", "/plots/x/gt", "/plots/y/odo", "/plots/y/gt", "/plots/yaw/odo", "/plots/yaw/gt",
    "/plots/error/x", "/plots/error/y", "/plots/error/yaw", "/plots/offset", "/plots/yaw_unwrapped",
    "/wheels/left", "/wheels/right",
] + [f"/world/{t}/{k}" for t in ("gt", "odo", "e1", "e2", "e3") for k in ("path", "pose")] + [
    "/world/e3_minus_e2", "/raw/sample",
]
TABS = ["1 ODO vs GT", "2 Error", "3 Experiments", "4 Overlay", "5 Frames"]
NOT_COMPONENTS = {"rerun.controls.RowId", "sim_time", "step"}


def fail(msg):
    sys.exit(f"check_rrd: FAIL: {msg}")


def tab_names(reader, store):
    names, kinds, contents = {}, {}, {}
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        cols = batch.schema.names
        path = chunk.entity_path.lstrip("/")
        if "ContainerBlueprint:display_name" in cols:
            names[path] = batch.column("ContainerBlueprint:display_name").to_pylist()[0][0]
        if "ContainerBlueprint:container_kind" in cols:
            kinds[path] = batch.column("ContainerBlueprint:container_kind").to_pylist()[0][0]
        if "ContainerBlueprint:contents" in cols:
            contents[path] = batch.column("ContainerBlueprint:contents").to_pylist()[0]
    roots = [p for p, k in kinds.items() if k == 1]  # 1 = Tabs
    if len(roots) != 1:
        fail(f"expected one Tabs container, found {len(roots)}")
    return [names.get(child.lstrip("/")) for child in contents[roots[0]]]


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    path, steps = sys.argv[1], int(sys.argv[2])
    reader = RrdReader(path)
    recordings = reader.recordings()
    if len(recordings) != 1 or recordings[0].application_id != "odolab":
        fail(f"expected one odolab recording, found {recordings}")
    rows = Counter()
    for chunk in reader.stream():
        batch = chunk.to_record_batch()
        components = [n for n in batch.schema.names if n not in NOT_COMPONENTS]
        if "sim_time" in batch.schema.names and components != ["Points2D:positions"]:
            rows[chunk.entity_path] += batch.num_rows
    for entity in PER_STEP:
        if rows[entity] != steps:
            fail(f"{entity}: {rows[entity]} rows, expected {steps}")
    blueprints = reader.blueprints()
    if len(blueprints) != 1:
        fail(f"expected one embedded blueprint, found {blueprints}")
    tabs = tab_names(reader, blueprints[0])
    if tabs != TABS:
        fail(f"embedded blueprint tabs {tabs}, expected {TABS}")
    print(f"check_rrd: {path}: {len(PER_STEP)} entities x {steps} rows, tabs {tabs}")
    for layout in sys.argv[3:]:
        r = RrdReader(layout)
        tabs = tab_names(r, r.blueprints()[0])
        if tabs != TABS:
            fail(f"{layout}: tabs {tabs}, expected {TABS}")
        print(f"check_rrd: {layout}: tabs {tabs}")


main()
