"""Debian's headless Chromium driven over the DevTools protocol, showing a page as a student's
browser does (used by tools/web-screenshot.py and tests/python/live_markers_check.py).

Needs Debian's chromium (apt-get install -y chromium) and websocket-client in the Python that
imports this. A one-shot `chromium --screenshot` does not wait for the viewer's wasm to load, so
the page stays open and is shot when asked. WebGL2 on SwiftShader renders rerun's web viewer
correctly (WebGPU on SwiftShader does not), hence `renderer=webgl`."""
import base64
import json
import socket
import subprocess
import tempfile
import time
import urllib.request

import websocket


# rerun 0.36's index.html sets `window._handle` from what `handle.start()` resolves with, which is
# undefined. This wraps the page's on_wasm_loaded (called by its global name once the wasm is in) so that the
# WebHandle it constructs is kept as window.__odolab_handle; "caught" once installed.
CATCH_HANDLE = """(() => {
  if (window.__odolab_caught) return "caught";
  if (typeof window.on_wasm_loaded !== "function") return "not yet";
  const loaded = window.on_wasm_loaded;
  window.on_wasm_loaded = function () {
    const Handle = wasm_bindgen.WebHandle;
    wasm_bindgen.WebHandle = new Proxy(Handle, {
      construct(target, args) { const h = new target(...args); window.__odolab_handle = h; return h; }
    });
    return loaded.apply(this, arguments);
  };
  window.__odolab_caught = true;
  return "caught";
})()"""

# The time cursor of the active recording on a timeline (seconds; duration timelines come back in
# nanoseconds), or null before the viewer has a recording.
RERUN_TIME = """((timeline) => {
  const h = window.__odolab_handle; if (!h) return null;
  const r = h.get_active_recording_id(); if (!r) return null;
  const t = h.get_time_for_timeline(r, timeline);
  return (t === undefined || t === null) ? null : t;
})"""


class Chromium:
    def __init__(self, width=1600, height=1000):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.process = subprocess.Popen(
            ["/usr/bin/chromium", "--headless", "--no-sandbox", "--use-angle=swiftshader",
             "--enable-unsafe-swiftshader", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run",
             f"--user-data-dir={tempfile.mkdtemp()}", f"--remote-debugging-port={port}",
             "--remote-allow-origins=*", f"--window-size={width},{height}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        pages = None
        deadline = time.monotonic() + 60
        while pages is None:
            try:
                pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json"))
            except OSError:
                if time.monotonic() > deadline:
                    self.close()
                    raise RuntimeError("chromium did not open its DevTools port within 60 s")
                time.sleep(0.2)
        page = next(p for p in pages if p["type"] == "page")
        self.ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=60)
        self.ids = iter(range(1, 1 << 30))
        self.call("Page.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                  deviceScaleFactor=1, mobile=False)

    def call(self, method, **params):
        i = next(self.ids)
        self.ws.send(json.dumps({"id": i, "method": method, "params": params}))
        while True:
            reply = json.loads(self.ws.recv())
            if reply.get("id") == i:
                return reply

    def open(self, url):
        """Opens `url` (rerun's web viewer: forced onto WebGL, see above)."""
        if "renderer=" not in url:
            url += ("&" if "?" in url else "?") + "renderer=webgl"
        self.call("Page.navigate", url=url)

    def evaluate(self, expression):
        """The value of a JavaScript expression in the page (None if it failed)."""
        reply = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        return reply.get("result", {}).get("result", {}).get("value")

    def catch_rerun_handle(self):
        """Right after `open` of rerun's web viewer: keeps the WebHandle the page creates as
        `window.__odolab_handle` (rerun's own `window._handle` stays undefined in 0.36)."""
        deadline = time.monotonic() + 60
        while self.evaluate(CATCH_HANDLE) != "caught":
            if time.monotonic() > deadline:
                raise RuntimeError("the viewer page never defined on_wasm_loaded")
            time.sleep(0.05)

    def rerun_time(self, timeline):
        """The viewer's time cursor on `timeline`, in seconds (None until it has one)."""
        value = self.evaluate(f"{RERUN_TIME}({json.dumps(timeline)})")
        if value is None:
            return None
        value = float(value)
        return value / 1e9 if abs(value) > 1e5 else value

    def click(self, x, y):
        for kind in ("mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)

    def screenshot(self, path):
        # While a page is still being created Chromium answers with an error: ask again.
        deadline = time.monotonic() + 60
        while "result" not in (reply := self.call("Page.captureScreenshot", format="png")):
            if time.monotonic() > deadline:
                raise RuntimeError(f"chromium takes no screenshot: {reply.get('error')}")
            time.sleep(0.5)
        data = reply["result"]["data"]
        with open(path, "wb") as f:
            f.write(base64.b64decode(data))

    def close(self):
        self.process.terminate()
        self.process.wait(10)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
