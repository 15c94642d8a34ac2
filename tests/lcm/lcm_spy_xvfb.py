#!/usr/bin/env python3
"""lcm-spy, started by tools/lcm-spy under Xvfb inside a private network
namespace while a control loop publishes the project's channels there. Saves a
screenshot PNG as the test's artefact and passes when lcm-spy's output says
it found the project's types (one per lcmtypes/*.lcm) and the screenshot
shows a window (not a blank screen).

  lcm_spy_xvfb.py --publisher PROGRAM [--publisher-args "..."] --source-dir DIR
                  --jar TYPES.jar --png OUT.png
"""

import argparse
import glob
import os
import re
import shlex
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                                "tools", "python"))
from netns import NetNs  # noqa: E402
from wmr_tools import stop  # noqa: E402

URL = "udpm://239.255.76.67:7667?ttl=0"


def png_colours(path):
    """Distinct pixel values in a sample of the PNG (matplotlib reads PNGs), or
    -1 if it cannot be read."""
    try:
        import matplotlib.image as mpimg
        img = mpimg.imread(path)
    except Exception as e:  # noqa: BLE001
        print("cannot read %s: %s" % (path, e))
        return -1
    h, w = img.shape[0], img.shape[1]
    seen = set()
    for y in range(0, h, max(1, h // 100)):
        for x in range(0, w, max(1, w // 100)):
            seen.add(tuple(round(float(c), 3) for c in img[y][x][:3]))
    return len(seen)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--publisher", required=True)
    ap.add_argument("--publisher-args", default="")
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--jar", required=True)
    ap.add_argument("--png", required=True)
    ap.add_argument("--seconds", type=float, default=8.0, help="how long lcm-spy runs before the screenshot")
    ap.add_argument("--no-netns", action="store_true",
                    help="stay in this namespace (only inside the vcan guest, where lo is the only network)")
    a = ap.parse_args()
    os.makedirs(os.path.dirname(os.path.abspath(a.png)), exist_ok=True)
    if os.path.exists(a.png):
        os.remove(a.png)
    n_types = len(glob.glob(os.path.join(a.source_dir, "lcmtypes", "*.lcm")))
    failures = []
    xvfb = pub = spy = None
    spy_log = os.path.splitext(a.png)[0] + ".spy.log"
    with NetNs("spy", enabled=not a.no_netns) as ns:
        try:
            # Xvfb picks a free display and writes its number to the pipe
            r, w = os.pipe()
            xvfb = subprocess.Popen(ns.cmd(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x900x24",
                                            "-nolisten", "tcp"]), pass_fds=(w,),
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            os.close(w)
            with os.fdopen(r) as f:
                display = ":" + f.readline().strip()
            print("Xvfb on display", display)
            env = dict(os.environ, DISPLAY=display)
            pub_argv = [a.publisher] + shlex.split(a.publisher_args) + ["--lcm", URL]
            print("publisher:", " ".join(shlex.quote(x) for x in pub_argv))
            pub = subprocess.Popen(ns.cmd(pub_argv), stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
            launcher = os.path.join(a.source_dir, "tools", "lcm-spy")
            with open(spy_log, "w") as out:
                spy = subprocess.Popen(ns.cmd([launcher, "--jar", a.jar, "--lcm-url", URL]), env=env,
                                       stdout=out, stderr=subprocess.STDOUT)
                time.sleep(a.seconds)
                shot = subprocess.run(ns.cmd(["java", os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                                    "Screenshot.java"), a.png]),
                                      env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                      timeout=120)
                print(shot.stdout.strip())
                if spy.poll() is not None:
                    failures.append("lcm-spy exited early with %d" % spy.returncode)
        finally:
            stop(spy)
            stop(pub, signal.SIGINT)
            stop(xvfb)
    text = open(spy_log).read()
    print("lcm-spy output:\n" + text.strip())
    m = re.search(r"Found (\d+) LCM types", text)
    if m is None:
        failures.append("lcm-spy did not report the types it found")
    elif int(m.group(1)) != n_types:
        failures.append("lcm-spy found %s LCM types, the project has %d (lcmtypes/*.lcm)" % (m.group(1), n_types))
    if not os.path.exists(a.png):
        failures.append("no screenshot")
    else:
        colours = png_colours(a.png)
        print("screenshot %s: %d bytes, %d distinct colours sampled" % (a.png, os.path.getsize(a.png), colours))
        if colours < 3:
            failures.append("the screenshot is blank (%d colours)" % colours)
    for f in failures:
        print("FAIL:", f)
    print("PASS" if not failures else "%d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
