#!/usr/bin/env python3
"""Screenshot of the web viewer as a student's browser shows it, headless.

Needs Debian's chromium (apt-get install -y chromium) and websocket-client in the Python that
runs this. Drives Chromium over the DevTools protocol: a one-shot --screenshot does not wait for
the viewer's wasm to load. WebGL2 on SwiftShader renders correctly (WebGPU on SwiftShader does not).
Usage: web-screenshot.py URL OUT.png      (env WAIT: seconds before the shot, default 25;
       CLICK=x,y: click there first, e.g. on a tab, then shoot 3 s later;
       SHOTS=N INTERVAL=S: N shots S seconds apart in the same page, OUT-1.png … OUT-N.png)
Example: odolab run --web --speed 2 &  then
         web-screenshot.py 'http://127.0.0.1:9090/?url=rerun%2Bhttp://127.0.0.1:9877/proxy' shot.png"""
import base64, json, os, socket, subprocess, sys, tempfile, time, urllib.request

import websocket

if len(sys.argv) != 3:
    sys.exit(__doc__)
url, out = sys.argv[1], sys.argv[2]
if "renderer=" not in url:
    url += ("&" if "?" in url else "?") + "renderer=webgl"
with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
browser = subprocess.Popen(
    ["/usr/bin/chromium", "--headless", "--no-sandbox", "--use-angle=swiftshader",
     "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
     "--disable-sync", "--no-first-run", f"--user-data-dir={tempfile.mkdtemp()}",
     f"--remote-debugging-port={port}", "--remote-allow-origins=*", "--window-size=1600,1000",
     "about:blank"],
    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
try:
    for _ in range(100):
        try:
            pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json"))
            break
        except OSError:
            time.sleep(0.2)
    ws = websocket.create_connection(
        next(p for p in pages if p["type"] == "page")["webSocketDebuggerUrl"], timeout=60)
    calls = iter(range(1, 1000))

    def call(method, **params):
        i = next(calls)
        ws.send(json.dumps({"id": i, "method": method, "params": params}))
        while True:
            reply = json.loads(ws.recv())
            if reply.get("id") == i:
                return reply

    call("Page.enable")
    call("Emulation.setDeviceMetricsOverride", width=1600, height=1000, deviceScaleFactor=1, mobile=False)
    call("Page.navigate", url=url)
    time.sleep(float(os.environ.get("WAIT", "25")))
    if os.environ.get("CLICK"):
        x, y = (float(v) for v in os.environ["CLICK"].split(","))
        for kind in ("mousePressed", "mouseReleased"):
            call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)
        time.sleep(3)
    shots = int(os.environ.get("SHOTS", "1"))
    for n in range(1, shots + 1):
        if n > 1:
            time.sleep(float(os.environ.get("INTERVAL", "5")))
        path = out if shots == 1 else out.replace(".png", f"-{n}.png")
        shot = call("Page.captureScreenshot", format="png")["result"]["data"]
        with open(path, "wb") as f:
            f.write(base64.b64decode(shot))
        print(path, os.path.getsize(path), "bytes")
finally:
    browser.terminate()
