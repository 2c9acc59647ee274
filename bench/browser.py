"""Browser ingest rate of a live --web lesson against a minimal rerun stream, side by side, and
how fast a student who joins a long lesson late catches up.

Rates (the default): for each tab asked for, one `odolab run --web --tab N` lesson and one
baseline stream (bench/baseline_stream.py: five scalars and one line segment per step at 20 Hz,
rerun's Python SDK) run at the same time, at 1x, each watched by its own headless Chromium
(Debian's, software WebGL via SwiftShader, tools/headless_chromium.py). Every SAMPLE seconds the
bench reads from each page rerun's own state (the web viewer's `window._handle`): the time cursor
on `sim_time`, which in a live viewer follows the newest data it has taken in. Ingest rate = sim
seconds shown per wall second over the window (from the first sample a minute in, once the page
is loaded, to the last); lag = the stream's own sim time (1x since odolab said "running") minus
the shown time, at the end. Also printed: the page's frames per second (requestAnimationFrame
callbacks) and main-thread busy share (DevTools' TaskDuration), the load average and odolab's
CPU share (the machine is shared).
    python bench/browser.py ODOLAB_BIN [--tabs 1,2,3,4,5] [--minutes 5] [--only odolab]

Late join (`--late-join MINUTES`): a lesson is run at --speed 16 (its keys on a pseudo-terminal)
until MINUTES of sim time are recorded, slowed to 1x with four presses of `-`, and a headless
Chromium opens it then: the time from opening the page until it shows the lesson's latest step
(the shown time within 0.5 s of the sim time odolab's status line reports), and the lag for a
minute after.
    python bench/browser.py ODOLAB_BIN --late-join 30 [--tabs 1]
The late-join trace prints, every sample, the page's shown / newest / latest sim time, its frames
per second and its main thread's busy share (what the page spends on taking in and laying out,
against the GPU process's drawing)."""
import argparse
import json
import os
import pty
import re
import socket
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tools"))
from headless_chromium import Chromium  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ENV = dict(os.environ, RERUN_ANALYTICS="0")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def load():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def cpu_seconds(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except OSError:
        return None


# What the page shows: the time cursor on sim_time (seconds; duration timelines come back in
# nanoseconds), the newest sim_time taken in, and the frames drawn so far (a requestAnimationFrame
# counter installed on the first call).
STATE = """(() => {
  if (window.__frames === undefined) {
    window.__frames = 0;
    const tick = () => { window.__frames++; requestAnimationFrame(tick); };
    requestAnimationFrame(tick);
  }
  const out = {frames: window.__frames, shown: null, newest: null};
  const h = window.__odolab_handle || window._handle; if (!h) return JSON.stringify(out);
  const r = h.get_active_recording_id(); if (!r) return JSON.stringify(out);
  const t = h.get_time_for_timeline(r, "sim_time");
  if (t !== undefined && t !== null) out.shown = t;
  try {
    const range = h.get_timeline_time_range(r, "sim_time");
    if (range && range.max !== undefined) out.newest = range.max;
  } catch (e) {}
  return JSON.stringify(out);
})()"""


def seconds(v):
    if v is None:
        return None
    v = float(v)
    return v / 1e9 if abs(v) > 1e5 else v


class Page:
    """A headless Chromium on one viewer URL, and what it showed."""

    def __init__(self, url):
        self.browser = Chromium()
        self.browser.call("Performance.enable")
        self.browser.open(url)
        self.opened = time.monotonic()
        self.browser.catch_rerun_handle()
        self.last = None  # (wall, frames, busy)

    def state(self):
        value = self.browser.evaluate(STATE)
        s = json.loads(value) if value else {}
        metrics = self.browser.call("Performance.getMetrics").get("result", {}).get("metrics", [])
        busy = next((m["value"] for m in metrics if m["name"] == "TaskDuration"), None)
        now = time.monotonic()
        fps = share = None
        if self.last and s.get("frames") is not None and busy is not None:
            w, f, b = self.last
            fps = (s["frames"] - f) / (now - w)
            share = 100 * (busy - b) / (now - w)
        if s.get("frames") is not None and busy is not None:
            self.last = (now, s["frames"], busy)
        return now, seconds(s.get("shown")), seconds(s.get("newest")), fps, share

    def close(self):
        self.browser.close()


def start_lesson(odolab, tab, duration, speed=1, flags=(), terminal=False):
    """An `odolab run --web` lesson; returns (process, URL, the moment it said "running",
    the pseudo-terminal's master end or None)."""
    web, grpc = free_port(), free_port()
    cmd = [odolab, "run", "--web", "--no-linger", "--speed", str(speed), "--duration",
           str(duration), "--tab", str(tab), "--web-port", str(web), "--grpc-port", str(grpc),
           *flags]
    master = None
    if terminal:
        # The keys (and the status line with the sim time) need a terminal.
        master, slave = pty.openpty()
        lesson = subprocess.Popen(cmd, stdin=slave, stderr=slave, stdout=subprocess.PIPE,
                                  text=True, env=ENV)
        os.close(slave)
    else:
        lesson = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                  text=True, env=ENV)
    url = None
    for line in lesson.stdout:
        if line.startswith("web viewer: open "):
            url = line.split("open ", 1)[1].strip()
        if line.startswith("running "):
            break
    if url is None:
        sys.exit("browser.py: odolab printed no web viewer URL")
    # Keep reading (a full pipe would stop the run).
    threading.Thread(target=lambda: [None for _ in lesson.stdout], daemon=True).start()
    return lesson, url, time.monotonic(), master, web


def start_baseline(seconds_):
    port = free_port()
    baseline = subprocess.Popen(
        [sys.executable, os.path.join(HERE, "baseline_stream.py"), str(port), str(seconds_)],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=ENV)
    baseline.stdout.readline()
    return baseline, port, time.monotonic()


def summary(samples):
    """(rate, lag at the end, frames per second, main-thread busy %) over the window."""
    if len(samples) < 3:
        return (float("nan"),) * 4
    first = next((x for x in samples if x[0] >= 60), samples[0])
    last = samples[-1]
    rate = (last[1] - first[1]) / (last[0] - first[0]) if last[0] > first[0] else float("nan")
    window = [x for x in samples if x[0] >= first[0]]
    fps = [x[3] for x in window if x[3] is not None]
    busy = [x[4] for x in window if x[4] is not None]
    mean = lambda v: sum(v) / len(v) if v else float("nan")  # noqa: E731
    return rate, last[2] - last[1], mean(fps), mean(busy)


def rates(tab, minutes, odolab, sample, only, flags):
    duration = int(minutes * 60 + 30)
    lesson = baseline = None
    pages = {}
    try:
        if only in ("both", "odolab"):
            lesson, url, lesson_start, _, web = start_lesson(odolab, tab, duration, flags=flags)
        else:
            # The baseline needs a page server: a lesson's, without a browser on it.
            lesson, url, lesson_start, _, web = start_lesson(odolab, tab, duration, flags=flags)
        if only in ("both", "baseline"):
            baseline, port, baseline_start = start_baseline(duration)
        cpu0, wall0 = cpu_seconds(lesson.pid), time.monotonic()
        if only in ("both", "odolab"):
            pages["odolab"] = (Page(url), lesson_start)
        if only in ("both", "baseline"):
            base_url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp://127.0.0.1:{port}/proxy"
            pages["baseline"] = (Page(base_url), baseline_start)
        samples = {name: [] for name in pages}
        opened = time.monotonic()
        while time.monotonic() - opened < minutes * 60:
            time.sleep(sample)
            for name, (page, start) in pages.items():
                now, shown, newest, fps, busy = page.state()
                # The baseline sends no blueprint, so its viewer has no cursor on sim_time: the
                # newest sim_time it has taken in is what a live viewer shows (for odolab's
                # stream the two are equal).
                if shown is None:
                    shown = newest
                if shown is not None:
                    samples[name].append((now - opened, shown, now - start, fps, busy, newest))
        cpu = cpu_seconds(lesson.pid)
        cpu_share = (100 * (cpu - cpu0) / (time.monotonic() - wall0)
                     if cpu is not None and cpu0 is not None else float("nan"))
    finally:
        for page, _ in pages.values():
            page.close()
        for p in (lesson, baseline):
            if p is not None:
                p.terminate()
                p.wait(60)
    rows = {name: summary(s) for name, s in samples.items()}
    parts = [f"{name} {r[0]:.3f}x (lag {r[1]:.1f} s after {minutes:g} min, {r[2]:.1f} fps, "
             f"main thread {r[3]:.0f} % busy)" for name, r in rows.items()]
    ratio = ""
    if len(rows) == 2 and rows["baseline"][0]:
        ratio = f", ratio {rows['odolab'][0] / rows['baseline'][0]:.2f}"
    print(f"tab {tab}: " + ", ".join(parts) + f"{ratio}; load {load()}; odolab CPU "
          f"{cpu_share:.1f} %", flush=True)
    for name, s in samples.items():
        print(f"  {name} (wall s: shown/stream sim s, fps): "
              + " ".join(f"{a:.0f}:{b:.1f}/{c:.1f},{d or 0:.0f}"
                         for a, b, c, d, *_ in s[:: max(1, len(s) // 12)]), flush=True)


STATUS = re.compile(r"(\d+\.\d)/\d+\.\d s · step (\d+)")


def late_join(odolab, minutes, tab, flags):
    """Runs a lesson at 16x until `minutes` of it exist, slows it to 1x, opens a browser."""
    history = minutes * 60
    lesson, url, start, master, _ = start_lesson(
        odolab, tab, history + 300, speed=16, flags=flags, terminal=True)
    sim = {"t": 0.0, "at": time.monotonic()}

    def read_terminal():
        buffer = ""
        while True:
            try:
                chunk = os.read(master, 4096).decode("utf-8", "replace")
            except OSError:
                return
            buffer = (buffer + chunk)[-2000:]
            found = STATUS.findall(buffer)
            if found:
                sim["t"], sim["at"] = float(found[-1][0]), time.monotonic()

    threading.Thread(target=read_terminal, daemon=True).start()
    page = None
    try:
        while sim["t"] < history:
            if lesson.poll() is not None:
                sys.exit("browser.py: the lesson ended before its history was recorded")
            time.sleep(0.2)
        for _ in range(4):
            os.write(master, b"-")
            time.sleep(0.05)
        slowed = sim["t"]
        time.sleep(3)
        print(f"late join: {history / 60:g} min of lesson recorded in "
              f"{time.monotonic() - start:.0f} s at 16x, slowed to 1x at sim {slowed:.1f} s; "
              f"load {load()}", flush=True)
        page = Page(url)
        caught = None
        trace = []
        while time.monotonic() - page.opened < 120:
            time.sleep(0.5)
            now, shown, newest, fps, busy = page.state()
            latest = sim["t"] + (now - sim["at"])  # 1x since the last status line
            waited = now - page.opened
            if shown is not None:
                trace.append((waited, shown, latest, newest, fps, busy))
            if caught is None and shown is not None and shown >= latest - 0.5:
                caught = waited
            if caught is not None and waited > caught + 60:
                break
        after = [t[2] - t[1] for t in trace if caught and t[0] >= caught]
        print(f"tab {tab}: joined a {history / 60:g}-minute-old lesson: shows the latest step "
              f"{caught:.1f} s after opening the page" if caught is not None else
              f"tab {tab}: joined a {history / 60:g}-minute-old lesson: did not show the latest "
              f"step within 120 s", flush=True)
        if after:
            print(f"  then lag {min(after):.1f}–{max(after):.1f} s over "
                  f"{trace[-1][0] - caught:.0f} s; load {load()}", flush=True)
        # newest: the newest sim_time the page has taken in (its cursor may be behind it).
        def opt(v, fmt):
            return "-" if v is None else format(v, fmt)

        print("  (s after opening: shown/newest/latest sim s, frames/s, main thread % busy) "
              + " ".join(f"{w:.1f}:{s:.1f}/{opt(n, '.1f')}/{lt:.1f},{opt(f, '.1f')},{opt(b, '.0f')}"
                         for w, s, lt, n, f, b in trace[:: max(1, len(trace) // 16)]),
              flush=True)
    finally:
        if page:
            page.close()
        lesson.terminate()
        lesson.wait(60)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("odolab")
    ap.add_argument("--tabs", default="1,2,3,4,5")
    ap.add_argument("--minutes", type=float, default=5)
    ap.add_argument("--sample", type=float, default=10)
    ap.add_argument("--only", choices=["both", "odolab", "baseline"], default="both")
    ap.add_argument("--late-join", type=float, metavar="MINUTES")
    ap.add_argument("--flags", default="", help="more `odolab run` flags")
    a = ap.parse_args()
    flags = a.flags.split()
    print(f"headless Chromium, SwiftShader WebGL, 1x; start load {load()}", flush=True)
    for tab in a.tabs.split(","):
        if a.late_join:
            late_join(a.odolab, a.late_join, int(tab), flags)
        else:
            rates(int(tab), a.minutes, a.odolab, a.sample, a.only, flags)


if __name__ == "__main__":
    main()
