"""Browser ingest rate of a live --web lesson against a minimal rerun stream, side by side.

For each tab asked for: one `odolab run --web --tab N` lesson and one baseline stream
(bench/baseline_stream.py: five scalars and one line segment per step, rerun's Python SDK) run
at the same time, at 1x, each watched by its own headless Chromium (Debian's, software WebGL via
SwiftShader, tools/headless_chromium.py). Every SAMPLE seconds the bench reads from each page
rerun's own state (the web viewer's `window._handle`): the time cursor on `sim_time`, which
follows the newest data the viewer has taken in. Ingest rate = sim seconds shown per wall second
over the measured window; lag = how far the shown time is behind the stream's own sim time.
Prints the load average and odolab's CPU share with each figure (the machine is shared).
    python bench/browser.py ODOLAB_BIN [--tabs 1,2,3,4,5] [--minutes 5]"""
import argparse
import os
import socket
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tools"))
from headless_chromium import Chromium  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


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


SHOWN = """(() => { const h = window._handle; if (!h) return null;
  const r = h.get_active_recording_id(); if (!r) return null;
  const t = h.get_time_for_timeline(r, "sim_time");
  return t === undefined ? null : t; })()"""


def shown_time(browser):
    reply = browser.call("Runtime.evaluate", expression=SHOWN, returnByValue=True)
    v = reply.get("result", {}).get("result", {}).get("value")
    if v is None:
        return None
    # Duration timelines come back in nanoseconds.
    return v / 1e9 if v > 1e5 else v


def measure(tab, minutes, odolab, sample):
    seconds = int(minutes * 60 + 90)
    web, grpc, base = free_port(), free_port(), free_port()
    lesson = subprocess.Popen(
        [odolab, "run", "--web", "--no-linger", "--speed", "1", "--duration", str(seconds),
         "--tab", str(tab), "--web-port", str(web), "--grpc-port", str(grpc)],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    url = None
    for line in lesson.stdout:
        if line.startswith("web viewer: open "):
            url = line.split("open ", 1)[1].strip()
        if line.startswith("running "):
            break
    lesson_start = time.monotonic()
    baseline = subprocess.Popen(
        [sys.executable, os.path.join(HERE, "baseline_stream.py"), str(base), str(seconds)],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    baseline.stdout.readline()
    baseline_start = time.monotonic()
    base_url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp://127.0.0.1:{base}/proxy"
    samples = {"odolab": [], "baseline": []}
    cpu0, wall0 = cpu_seconds(lesson.pid), time.monotonic()
    with Chromium() as ours, Chromium() as theirs:
        ours.open(url)
        theirs.open(base_url)
        opened = time.monotonic()
        while time.monotonic() - opened < minutes * 60:
            time.sleep(sample)
            now = time.monotonic()
            for name, browser, start in (("odolab", ours, lesson_start),
                                         ("baseline", theirs, baseline_start)):
                t = shown_time(browser)
                if t is not None:
                    samples[name].append((now - opened, t, now - start))
    cpu = cpu_seconds(lesson.pid)
    cpu_share = 100 * (cpu - cpu0) / (time.monotonic() - wall0) if cpu and cpu0 is not None else float("nan")
    for p in (lesson, baseline):
        p.terminate()
        p.wait(30)
    rows = {}
    for name, s in samples.items():
        # The window: from the first sample after the first minute (page loaded, history in) to
        # the last; the lag at the end.
        if len(s) < 3:
            rows[name] = (float("nan"), float("nan"))
            continue
        first = next((x for x in s if x[0] >= 60), s[0])
        last = s[-1]
        rate = (last[1] - first[1]) / (last[0] - first[0]) if last[0] > first[0] else float("nan")
        rows[name] = (rate, last[2] - last[1])
    ratio = rows["odolab"][0] / rows["baseline"][0] if rows["baseline"][0] else float("nan")
    print(f"tab {tab}: odolab {rows['odolab'][0]:.3f}x (lag {rows['odolab'][1]:.1f} s), "
          f"baseline {rows['baseline'][0]:.3f}x (lag {rows['baseline'][1]:.1f} s), "
          f"ratio {ratio:.2f} over {minutes:g} min; load {load()}; odolab CPU {cpu_share:.1f} %",
          flush=True)
    for name, s in samples.items():
        print(f"  {name} (wall s, shown sim s, stream sim s): "
              + " ".join(f"{a:.0f}:{b:.1f}/{c:.1f}" for a, b, c in s[:: max(1, len(s) // 10)]),
              flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("odolab")
    ap.add_argument("--tabs", default="1,2,3,4,5")
    ap.add_argument("--minutes", type=float, default=5)
    ap.add_argument("--sample", type=float, default=10)
    a = ap.parse_args()
    print(f"headless Chromium, SwiftShader WebGL, 1x; start load {load()}", flush=True)
    for tab in a.tabs.split(","):
        measure(int(tab), a.minutes, a.odolab, a.sample)


if __name__ == "__main__":
    main()
