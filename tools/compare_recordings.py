#!/usr/bin/env python3
"""Are two odolab recordings the same, value for value? (rerun-sdk 0.36.3's own reader)

Usage: compare_recordings.py A.rrd B.rrd
Compares, for the recording and for its blueprint, every entity's component values on each
timeline (sorted by that timeline), ignoring what differs between any two runs by design: row
ids, chunk boundaries, wall-clock time and the store's random recording id. Prints each
difference and exits 1 if there is any, 0 if the two are equal."""
import sys
from collections import defaultdict

from rerun.experimental import RrdReader

IGNORED = ("rerun.controls.RowId", "log_time", "log_tick", "RecordingInfo:start_time")


def values(reader, store):
    """{(entity, column): sorted list of (time, value)} over every chunk of `store`."""
    out = defaultdict(list)
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        names = batch.schema.names
        time_col = next((n for n in ("step", "blueprint", "sim_time") if n in names), None)
        times = batch.column(time_col).to_pylist() if time_col else [None] * batch.num_rows
        for name in names:
            if name in IGNORED or name == time_col or any(i in name for i in IGNORED):
                continue
            for t, v in zip(times, batch.column(name).to_pylist()):
                out[(chunk.entity_path, name)].append((t, v))
    return {k: sorted(v, key=lambda tv: (tv[0] is None, tv[0] or 0, repr(tv[1]))) for k, v in out.items()}


def compare(label, a, b):
    diffs = 0
    for key in sorted(set(a) | set(b)):
        if key not in a or key not in b:
            print(f"{label}: {key} only in {'B' if key not in a else 'A'}")
            diffs += 1
        elif a[key] != b[key]:
            first = next(i for i, (x, y) in enumerate(zip(a[key], b[key])) if x != y) \
                if len(a[key]) == len(b[key]) else "row count"
            print(f"{label}: {key} differs ({len(a[key])} vs {len(b[key])} rows; first at {first})")
            diffs += 1
    return diffs


def main():
    ra, rb = RrdReader(sys.argv[1]), RrdReader(sys.argv[2])
    diffs = compare("recording", values(ra, ra.recordings()[0]), values(rb, rb.recordings()[0]))
    diffs += compare("blueprint", values(ra, ra.blueprints()[0]), values(rb, rb.blueprints()[0]))
    if diffs:
        sys.exit(f"compare_recordings: {diffs} difference(s)")
    print("compare_recordings: equal value for value")


main()
