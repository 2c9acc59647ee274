"""The live view of an `odolab check --web` run, watched in headless Chromium while it runs (issue
21 item 12): the page's time cursor on sim_time (rerun's own state, read from the page) must
move on while the check runs and reach the check's last step; a screenshot of tab 6 is kept.

    python live_check_view.py URL LAST_SIM_TIME SHOT.png CHECK_LOG

URL: the page `odolab check --web` printed; LAST_SIM_TIME: the sim time of the check's last step
(seconds); CHECK_LOG: the check's output, which says "the check is over" when it has ended (it
then goes on serving the viewer). The view must show at least two sim times while the check
runs. Exits 1 with one line saying what the view did instead."""
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tools"))
from headless_chromium import Chromium  # noqa: E402


def running(log):
    with open(log, errors="replace") as f:
        return "the check is over" not in f.read()


def main():
    url, last, shot, log = sys.argv[1], float(sys.argv[2]), sys.argv[3], sys.argv[4]
    samples = []  # (wall s since the page opened, shown sim s, the check still running)
    with Chromium() as browser:
        browser.open(url)
        opened = time.monotonic()
        browser.catch_rerun_handle()
        # Generous: software WebGL on a busy 2-core machine takes minutes to catch up.
        deadline = opened + 600
        while time.monotonic() < deadline:
            shown = browser.rerun_time("sim_time")
            if shown is not None and (not samples or shown != samples[-1][1]):
                samples.append((time.monotonic() - opened, shown, running(log)))
            if shown is not None and shown >= last - 1e-6:
                break
            time.sleep(0.5)
        browser.screenshot(shot)
    trace = " ".join(f"{w:.0f}:{s:.2f}{'' if live else '(ended)'}"
                     for w, s, live in samples[:: max(1, len(samples) // 12)])
    during = [s for _, s, live in samples if live]
    if not samples or samples[-1][1] < last - 1e-6:
        shown = samples[-1][1] if samples else None
        sys.exit(f"live_check_view: FAIL: the view never reached the check's last step "
                 f"({last:.2f} s) within 600 s; it showed {shown} (wall s:sim s {trace})")
    if len(during) < 2:
        sys.exit(f"live_check_view: FAIL: the view showed {len(during)} sim time(s) while the "
                 f"check ran (wall s:sim s {trace})")
    print(f"live_check_view: {len(during)} sim times shown while the check ran "
          f"({during[0]:.2f} → {during[-1]:.2f} s), its last step {last:.2f} s "
          f"{samples[-1][0]:.0f} s after the page opened (wall s:sim s {trace})")


if __name__ == "__main__":
    main()
