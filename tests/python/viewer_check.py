#!/usr/bin/env python3
"""The real Rerun viewer (headless, software Vulkan) shows an odolab recording the way a student
sees it: on the "4 Overlay" tab, all five paths in their colours.

Usage: viewer_check.py RECORDING.rrd LAYOUT.rbl OUT.png
Starts `rerun --headless` (the viewer binary of rerun-sdk==0.36.3, next to this Python) on the
recording and the layout, then takes screenshots until the 2D view shows every path colour
(GT orange, ODO blue, E1 purple, E2 green, E3 red; see src/viz/style.rs), or fails after
VIEWER_PATIENCE seconds (default 120) with the pixel counts it saw. Needs mesa-vulkan-drivers."""
import os
import sys
import time

import numpy as np
from PIL import Image

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tools"))
import headless_viewer  # noqa: E402  (the viewer start and screenshot the docs use too)
from marker_labels import TRACK_COLOURS as COLOURS  # noqa: E402
# A path 1-2 px wide and several metres long covers hundreds of pixels.
MIN_PIXELS = 150
TOLERANCE = 30


def colour_counts(png):
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    h, w, _ = img.shape
    # The Overlay view: left two thirds, below the tab bar and above the time panel.
    view = img[int(0.08 * h):int(0.95 * h), :int(0.66 * w)]
    return {
        name: int(np.all(np.abs(view - np.array(rgb)) <= TOLERANCE, axis=-1).sum())
        for name, rgb in COLOURS.items()
    }


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    rrd, layout, out = sys.argv[1:]
    out = os.path.abspath(out)
    viewer, url = headless_viewer.start([rrd, layout], out + ".log")
    deadline = time.monotonic() + float(os.environ.get("VIEWER_PATIENCE", "120"))
    counts = None
    try:
        time.sleep(8)
        while time.monotonic() < deadline:
            try:
                headless_viewer.screenshot(url, out)
                counts = colour_counts(out)
            except Exception as e:  # the viewer may still be starting
                counts = f"no screenshot yet ({e})"
            if isinstance(counts, dict) and all(n >= MIN_PIXELS for n in counts.values()):
                print(f"viewer_check: every path is drawn, pixels per colour: {counts}")
                return
            time.sleep(3)
    finally:
        headless_viewer.stop(viewer)
    sys.exit(f"viewer_check: FAIL: not every path is visible in {out}: {counts} "
             f"(need {MIN_PIXELS} pixels of each colour; viewer log: {out}.log)")


if __name__ == "__main__":
    main()
