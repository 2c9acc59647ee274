#!/usr/bin/env python3
"""A recording odolab wrote with Rerun 0.36.3 opens in another viewer version — the newest one
PyPI serves — with its own layout, and the viewer draws it: on the "4 Overlay" tab (the recording
opens there: `odolab run --tab 4`), all five paths in their colours (the same pixel check as
tests/python/viewer_check.py).

Usage: viewer_compat.py RECORDING.rrd OUT.png
Runs the `rerun` viewer binary next to this Python (the venv of the version under test),
headless on software Vulkan (Debian's mesa-vulkan-drivers); takes screenshots until every colour
shows or VIEWER_PATIENCE seconds (default 180) pass. Screenshots go through the viewer's gRPC
client (rerun.experimental.ViewerClient) where that version has it, else through the viewer's
own `--screenshot-to`. Prints the version and what it found; exits 1 if the colours do not show."""
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from viewer_check import CHECKS, colour_counts  # noqa: E402

import rerun  # noqa: E402


def shot_with_client(rrd, out, deadline):
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tools"))
    import headless_viewer

    viewer, url = headless_viewer.start([rrd], out + ".log")
    counts = None
    try:
        time.sleep(8)
        while time.monotonic() < deadline:
            try:
                headless_viewer.screenshot(url, out)
                counts = colour_counts(out, "overlay")
                if all(n >= CHECKS["overlay"][2] for n in counts.values()):
                    return counts
            except Exception as e:  # still starting
                counts = f"no screenshot yet ({e})"
            time.sleep(3)
    finally:
        headless_viewer.stop(viewer)
    return counts


def shot_with_cli(rrd, out, deadline):
    rerun_bin = os.path.join(os.path.dirname(sys.executable), "rerun")
    counts = None
    while time.monotonic() < deadline:
        if os.path.exists(out):
            os.remove(out)
        subprocess.run([rerun_bin, "--headless", "--window-size", "1600x1000",
                        "--screenshot-to", out, rrd],
                       stdout=subprocess.DEVNULL, stderr=open(out + ".log", "a"),
                       env=dict(os.environ, RERUN_ANALYTICS="0"), timeout=300)
        if os.path.exists(out):
            counts = colour_counts(out, "overlay")
            if all(n >= CHECKS["overlay"][2] for n in counts.values()):
                return counts
    return counts


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    rrd, out = sys.argv[1], os.path.abspath(sys.argv[2])
    version = rerun.__version__
    deadline = time.monotonic() + float(os.environ.get("VIEWER_PATIENCE", "180"))
    try:
        from rerun.experimental import ViewerClient  # noqa: F401
        how, counts = "ViewerClient.save_screenshot", shot_with_client(rrd, out, deadline)
    except ImportError:
        how, counts = "--screenshot-to", shot_with_cli(rrd, out, deadline)
    if isinstance(counts, dict) and all(n >= CHECKS["overlay"][2] for n in counts.values()):
        print(f"viewer_compat: Rerun viewer {version} opens the 0.36.3 recording with its layout "
              f"(tab 4 Overlay) and draws all five paths; pixels per colour: {counts} "
              f"(screenshot: {how})")
        return
    sys.exit(f"viewer_compat: FAIL: Rerun viewer {version}: not every path is drawn in {out}: "
             f"{counts} (screenshot: {how}; viewer log: {out}.log)")


if __name__ == "__main__":
    main()
