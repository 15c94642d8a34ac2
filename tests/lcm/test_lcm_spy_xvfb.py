"""lcm-spy, started by tools/lcm-spy under Xvfb inside a private network
namespace while a control loop publishes the project's channels there
(pytest). Saves a screenshot PNG as the test's artefact; lcm-spy's output must
say it found the project's types (one per lcmtypes/*.lcm) and the screenshot
must show a window (not a blank screen).

  python3 -m pytest -s tests/lcm/test_lcm_spy_xvfb.py --publisher PROGRAM [--publisher-args "..."]
                    --source-dir DIR --jar TYPES.jar --png OUT.png [--seconds 8]
"""
import glob
import os
import re
import shlex
import signal
import subprocess
import time

import pytest

from netns import NetNs
from wmr_tools import stop

URL = "udpm://239.255.76.67:7667?ttl=0"
HERE = os.path.dirname(os.path.abspath(__file__))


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


def start_xvfb(ns):
    """Xvfb in ns on a free display (it writes the number to a pipe): (process, ":N")."""
    r, w = os.pipe()
    xvfb = subprocess.Popen(ns.cmd(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x900x24",
                                    "-nolisten", "tcp"]), pass_fds=(w,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        return xvfb, ":" + f.readline().strip()


@pytest.fixture(scope="module")
def spy(opt):
    """Runs lcm-spy for --seconds beside the publisher and takes the screenshot:
    (lcm-spy's exit status while the screenshot was taken, None: running; its output)."""
    png = opt("--png")
    assert png and opt("--publisher") and opt("--jar"), "needs --png, --publisher and --jar"
    os.makedirs(os.path.dirname(os.path.abspath(png)), exist_ok=True)
    if os.path.exists(png):
        os.remove(png)
    xvfb = pub = proc = None
    spy_log = os.path.splitext(png)[0] + ".spy.log"
    with NetNs("spy", enabled=not opt("--no-netns")) as ns:
        try:
            xvfb, display = start_xvfb(ns)
            print("Xvfb on display", display)
            env = dict(os.environ, DISPLAY=display)
            pub_argv = [opt("--publisher")] + shlex.split(opt("--publisher-args")) + ["--lcm", URL]
            print("publisher:", " ".join(shlex.quote(x) for x in pub_argv))
            pub = subprocess.Popen(ns.cmd(pub_argv), stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
            launcher = os.path.join(opt("--source-dir"), "tools", "lcm-spy")
            with open(spy_log, "w") as out:
                proc = subprocess.Popen(ns.cmd([launcher, "--jar", opt("--jar"), "--lcm-url", URL]), env=env,
                                        stdout=out, stderr=subprocess.STDOUT)
                time.sleep(opt("--seconds"))
                shot = subprocess.run(ns.cmd(["java", os.path.join(HERE, "Screenshot.java"), png]),
                                      env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                      timeout=120)
                print(shot.stdout.strip())
                status = proc.poll()
        finally:
            stop(proc)
            stop(pub, signal.SIGINT)
            stop(xvfb)
    with open(spy_log) as f:
        text = f.read()
    print("lcm-spy output:\n" + text.strip())
    return status, text


def test_spy_runs(spy):
    status, _ = spy
    assert status is None, "lcm-spy exited early with %d" % status


def test_types_found(spy, opt):
    """lcm-spy loaded one type per lcmtypes/*.lcm."""
    n_types = len(glob.glob(os.path.join(opt("--source-dir"), "lcmtypes", "*.lcm")))
    m = re.search(r"Found (\d+) LCM types", spy[1])
    assert m is not None, "lcm-spy did not report the types it found"
    assert int(m.group(1)) == n_types, "lcm-spy found %s LCM types, the project has %d (lcmtypes/*.lcm)" % (
        m.group(1), n_types)


def test_screenshot(spy, opt):
    """The screenshot shows more than a blank screen."""
    png = opt("--png")
    assert os.path.exists(png), "no screenshot"
    colours = png_colours(png)
    print("screenshot %s: %d bytes, %d distinct colours sampled" % (png, os.path.getsize(png), colours))
    assert colours >= 3, "the screenshot is blank (%d colours)" % colours
