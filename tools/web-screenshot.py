#!/usr/bin/env python3
"""Screenshot of the web viewer as a student's browser shows it, headless (tools/headless_chromium.py).

Usage: web-screenshot.py URL OUT.png      (env WAIT: seconds before the shot, default 25;
       CLICK=x,y: click there first, e.g. on a tab, then shoot 3 s later;
       SHOTS=N INTERVAL=S: N shots S seconds apart in the same page, OUT-1.png … OUT-N.png)
Example: odolab run --web --speed 2 &  then
         web-screenshot.py 'http://127.0.0.1:9090/?url=rerun%2Bhttp://127.0.0.1:9877/proxy' shot.png"""
import os
import sys
import time

from headless_chromium import Chromium

if len(sys.argv) != 3:
    sys.exit(__doc__)
url, out = sys.argv[1], sys.argv[2]
with Chromium() as browser:
    browser.open(url)
    time.sleep(float(os.environ.get("WAIT", "25")))
    if os.environ.get("CLICK"):
        x, y = (float(v) for v in os.environ["CLICK"].split(","))
        browser.click(x, y)
        time.sleep(3)
    shots = int(os.environ.get("SHOTS", "1"))
    for n in range(1, shots + 1):
        if n > 1:
            time.sleep(float(os.environ.get("INTERVAL", "5")))
        path = out if shots == 1 else out.replace(".png", f"-{n}.png")
        browser.screenshot(path)
        print(path, os.path.getsize(path), "bytes")
