#!/usr/bin/env python3
"""Issue 11, item 1: during a live run, the viewer shows exactly one current-pose marker per track
(GT, ODO, E1, E2, E3) and the E2 → E3 arrow, in every screenshot.

Usage: live_markers_check.py web|native ODOLAB OUT_DIR NAME [odolab run flags…]
web:    `odolab run --web` on free ports, its URL opened in headless Chromium
        (tools/headless_chromium.py): what a student's browser shows.
native: the real viewer headless (`rerun --headless`, tools/headless_viewer.py), fed live by
        `odolab run --connect`.
The run opens on tab "4 Overlay" (`--tab 4`). Once the viewer shows data, SHOTS screenshots
(default 5) are taken INTERVAL seconds apart (default 4) while the run still goes, and the
markers are found by their labels (tools/marker_labels.py). Fails, naming the shot and what was
missing or doubled; fails too if the run ended before the last shot (the shots would not show a
live run). Needs websocket-client, numpy, pillow, scipy, and chromium (web) or rerun-sdk==0.36.3
and mesa-vulkan-drivers (native)."""
import os
import re
import signal
import socket
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tools"))
from marker_labels import COLOURS, find_labels  # noqa: E402

PATIENCE = float(os.environ.get("WEB_PATIENCE", "180"))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_run(odolab, outputs, rrd, flags, log_path):
    log = open(log_path, "w")
    return subprocess.Popen(
        [odolab, "run", *outputs, "--tab", "4", "--save", rrd, *flags],
        stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ, RERUN_ANALYTICS="0"))


def web_url(run, log_path):
    """The viewer URL the run prints."""
    deadline = time.monotonic() + PATIENCE
    while time.monotonic() < deadline:
        match = re.search(r"web viewer: open (\S+)", open(log_path).read())
        if match:
            return match.group(1)
        if run.poll() is not None:
            break
        time.sleep(0.2)
    run.kill()
    sys.exit(f"live_markers_check: FAIL: odolab printed no web viewer URL:\n{open(log_path).read()}")


class WebViewer:
    """A student's browser on a live `--web` run."""

    def __init__(self, odolab, prefix, flags):
        from headless_chromium import Chromium
        outputs = ["--web", "--web-port", str(free_port()), "--grpc-port", str(free_port()),
                   "--no-linger"]
        self.run = start_run(odolab, outputs, prefix + ".rrd", flags, prefix + ".log")
        self.browser = Chromium()
        self.browser.open(web_url(self.run, prefix + ".log"))

    def screenshot(self, path):
        self.browser.screenshot(path)

    def close(self):
        self.browser.close()


class NativeViewer:
    """The native viewer (headless) fed live by `--connect`."""

    def __init__(self, odolab, prefix, flags):
        import headless_viewer
        self.headless_viewer = headless_viewer
        self.viewer, self.url = headless_viewer.start([], prefix + "-viewer.log")
        port = int(self.url.rsplit(":", 1)[1].split("/")[0])
        deadline = time.monotonic() + PATIENCE
        while True:  # odolab --connect refuses a viewer that is not listening yet
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    sys.exit(f"live_markers_check: FAIL: the viewer did not listen on {port}")
                time.sleep(0.2)
        self.run = start_run(odolab, ["--connect", self.url], prefix + ".rrd", flags,
                             prefix + ".log")

    def screenshot(self, path):
        self.headless_viewer.screenshot(self.url, path)

    def close(self):
        self.headless_viewer.stop(self.viewer)


def main():
    if len(sys.argv) < 5 or sys.argv[1] not in ("web", "native"):
        sys.exit(__doc__)
    kind, odolab, out_dir, name, flags = *sys.argv[1:5], sys.argv[5:]
    shots = int(os.environ.get("SHOTS", "5"))
    interval = float(os.environ.get("INTERVAL", "4"))
    os.makedirs(out_dir, exist_ok=True)
    prefix = os.path.join(out_dir, name)
    viewer = (WebViewer if kind == "web" else NativeViewer)(odolab, prefix, flags)
    run = viewer.run
    failures = []
    try:
        # The viewer has loaded and data has arrived once some marker label is on screen.
        deadline = time.monotonic() + PATIENCE
        while True:
            try:
                viewer.screenshot(prefix + "-loading.png")
                if find_labels(prefix + "-loading.png"):
                    break
            except Exception as e:  # the viewer may still be starting
                print(f"live_markers_check ({name}): waiting for the viewer ({e})")
            if time.monotonic() > deadline or run.poll() is not None:
                sys.exit(f"live_markers_check: FAIL ({name}): no marker on screen after "
                         f"{PATIENCE:.0f} s (see {prefix}-loading.png, {prefix}.log)")
            time.sleep(2)
        for n in range(1, shots + 1):
            if n > 1:
                time.sleep(interval)
            shot = f"{prefix}-{n}.png"
            viewer.screenshot(shot)
            labels = [label for label, _, _ in find_labels(shot)]
            counts = {track: labels.count(track) for track in COLOURS}
            wrong = {track: k for track, k in counts.items() if k != 1}
            print(f"live_markers_check ({name}): {shot}: " +
                  ", ".join(f"{track} {k}" for track, k in counts.items()))
            if wrong:
                failures.append(f"{shot}: " + ", ".join(
                    f"{track} shown {k}×" for track, k in wrong.items()))
        if run.poll() is not None:
            failures.append(f"the run ended (exit {run.returncode}) before the last shot: "
                            "the shots do not show a live run; give it a longer --duration")
    finally:
        viewer.close()
        if run.poll() is None:
            run.send_signal(signal.SIGINT)
            run.wait(60)
    if failures:
        sys.exit(f"live_markers_check: FAIL ({name}): every shot must show exactly one marker "
                 "per track:\n  " + "\n  ".join(failures))
    print(f"live_markers_check ({name}): every track's marker in all {shots} shots")


if __name__ == "__main__":
    main()
