#!/usr/bin/env python3
"""The real Rerun viewer (headless, software Vulkan) shows an odolab recording the way a student
sees it: on the "4 Overlay" tab, all five paths in their colours; on the "5 Frames" tab, the
triads' axis colours (x, y, z) and the GT and ODO paths.

Usage: viewer_check.py RECORDING.rrd LAYOUT.rbl OUT.png [overlay|frames]
Starts `rerun --headless` (the viewer binary of rerun-sdk==0.36.3, next to this Python) on the
recording and the layout (opened on that tab), then takes screenshots until the view shows every
colour it should (see src/viz/style.rs, and rerun's own axis colours for the triads), or fails
after VIEWER_PATIENCE seconds (default 120) with the pixel counts it saw. Needs
mesa-vulkan-drivers.

Besides, with rerun's own reader: the E1, E2 and E3 panels of tab 3 have the same visual bounds
in the recording's blueprint (one scale and framing for the three)."""
import os
import sys
import time

import numpy as np
from PIL import Image

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tools"))
import headless_viewer  # noqa: E402  (the viewer start and screenshot the docs use too)
from marker_labels import TRACK_COLOURS  # noqa: E402

# A path 1-2 px wide and several metres long covers hundreds of pixels.
MIN_PIXELS = 150
# The tracks' colours, as their paths are drawn.
PATHS = TRACK_COLOURS
# What each tab must show, and where: (colours, region as fractions top, bottom, left, right,
# and the pixels each colour must cover).
CHECKS = {
    # The Overlay view: left three fifths, below the tab bar and above the time panel.
    "overlay": (PATHS, (0.08, 0.95, 0.0, 0.58), MIN_PIXELS),
    # The 3D view: left three quarters. Triads in rerun's axis colours, and the floor paths.
    "frames": (
        {
            "x axes": (255, 105, 129),
            "y axes": (0, 178, 102),
            "z axes": (122, 149, 255),
            "GT": PATHS["GT"],
            "ODO": PATHS["ODO"],
        },
        (0.08, 0.95, 0.0, 0.74),
        # A triad's axis is a few pixels wide and half a metre long: dozens of pixels each.
        60,
    ),
}
TOLERANCE = 30


def colour_counts(png, check):
    colours, (top, bottom, left, right), _ = CHECKS[check]
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    h, w, _ = img.shape
    view = img[int(top * h):int(bottom * h), int(left * w):int(right * w)]
    return {
        name: int(np.all(np.abs(view - np.array(rgb)) <= TOLERANCE, axis=-1).sum())
        for name, rgb in colours.items()
    }


def experiment_panel_bounds(rrd):
    """The VisualBounds2D of tab 3's E1, E2, E3 panels, read from the recording's blueprint."""
    from rerun.experimental import RrdReader

    reader = RrdReader(rrd)
    names, bounds = {}, {}
    for chunk in reader.stream(store=reader.blueprints()[0]):
        batch = chunk.to_record_batch()
        path = str(chunk.entity_path)
        if "ViewBlueprint:display_name" in batch.schema.names:
            names[path] = str(batch.column("ViewBlueprint:display_name")[0][0])
        if path.endswith("/VisualBounds2D") and "VisualBounds2D:range" in batch.schema.names:
            bounds[path[: -len("/VisualBounds2D")]] = batch.column("VisualBounds2D:range")[0].as_py()
    panels = {
        prefix: bounds.get(path)
        for path, name in names.items()
        for prefix in ("E1 = R·p", "E2 = T·R·p", "E3 = R·T·p")
        if name.startswith(prefix)
    }
    return panels


def main():
    if len(sys.argv) not in (4, 5):
        sys.exit(__doc__)
    rrd, layout, out = sys.argv[1:4]
    check = sys.argv[4] if len(sys.argv) == 5 else "overlay"
    panels = experiment_panel_bounds(rrd)
    if len(panels) != 3 or None in panels.values() or len({str(b) for b in panels.values()}) != 1:
        sys.exit(f"viewer_check: FAIL: tab 3's panels are not framed alike: {panels}")
    print(f"viewer_check: tab 3's three panels share one framing: {panels['E2 = T·R·p']}")
    out = os.path.abspath(out)
    viewer, url = headless_viewer.start([rrd, layout], out + ".log")
    deadline = time.monotonic() + float(os.environ.get("VIEWER_PATIENCE", "120"))
    counts = None
    try:
        time.sleep(8)
        while time.monotonic() < deadline:
            try:
                headless_viewer.screenshot(url, out)
                counts = colour_counts(out, check)
            except Exception as e:  # the viewer may still be starting
                counts = f"no screenshot yet ({e})"
            need = CHECKS[check][2]
            if isinstance(counts, dict) and all(n >= need for n in counts.values()):
                print(f"viewer_check: {check}: every colour is drawn, pixels per colour: {counts}")
                return
            time.sleep(3)
    finally:
        headless_viewer.stop(viewer)
    sys.exit(f"viewer_check: FAIL: {check}: not every colour is visible in {out}: {counts} "
             f"(need {CHECKS[check][2]} pixels of each colour; viewer log: {out}.log)")


if __name__ == "__main__":
    main()
