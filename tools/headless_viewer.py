"""The real Rerun viewer, headless (no display, no GPU: Debian's mesa-vulkan-drivers), as used by
tools/viewer-screenshot.py and tests/python/viewer_check.py.

Needs rerun-sdk==0.36.3 in the Python that imports this (its `rerun` viewer binary sits next to
that Python)."""
import os
import socket
import subprocess
import sys
import time

from rerun.experimental import ViewerClient


def start(files, log_path, size="1600x1000"):
    """Starts `rerun --headless` on `files` (a recording, then layouts); returns (process, url)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rerun_bin = os.path.join(os.path.dirname(sys.executable), "rerun")
    viewer = subprocess.Popen(
        [rerun_bin, "--headless", "--bind", "127.0.0.1", "--port", str(port),
         "--window-size", size, "--hide-welcome-screen", *files],
        stdout=subprocess.DEVNULL, stderr=open(log_path, "w"),
        env=dict(os.environ, RERUN_ANALYTICS="0"), start_new_session=True)
    return viewer, f"rerun+http://127.0.0.1:{port}/proxy"


def screenshot(url, out):
    """Saves what the viewer at `url` shows to `out` (PNG) and waits until the file is whole."""
    if os.path.exists(out):
        os.remove(out)
    ViewerClient.connect(url).save_screenshot(out)
    # The viewer writes the file asynchronously: wait until it stops growing.
    last = -1
    for _ in range(100):
        size = os.path.getsize(out) if os.path.exists(out) else 0
        if size > 0 and size == last:
            return
        last = size
        time.sleep(0.2)


def stop(viewer):
    os.killpg(viewer.pid, 15)
    viewer.wait(10)
