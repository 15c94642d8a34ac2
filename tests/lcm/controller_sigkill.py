#!/usr/bin/env python3
"""The real controller killed with SIGKILL mid-run leaves its LCM log readable
up to the last flush (docs/logging.md).

wmr-controller (ideal HAL, the paper's path) logs to file://LOG?flush_s=F; after
a while it is killed with SIGKILL. The log must then end exactly on an event
boundary, every event must decode with the generated Python types (through
tools/logtool/wmr-logtool), and it must hold at least the messages of the
time up to the last flush (run time - 2 flush intervals, at the configured
rate).

usage: controller_sigkill.py --controller EXE --source-dir DIR --types DIR
                             [--run-s 2.0] [--flush-s 0.1]
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                                "tools", "python"))
import wmr_tools  # noqa: E402


def walk_events(path):
    """Count the whole events; return (events, the byte the last one ends at, size)."""
    try:
        ends = [ev.end for ev in wmr_tools.read_lcm_log(path)]
    except wmr_tools.LcmLogError as e:
        sys.exit("FAIL: %s" % e)
    return len(ends), (ends[-1] if ends else 0), os.path.getsize(path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--controller", required=True)
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--types", required=True)
    ap.add_argument("--run-s", type=float, default=2.0)
    ap.add_argument("--flush-s", type=float, default=0.1)
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="wmr_sigkill_")
    log = os.path.join(work, "killed.lcmlog")
    url = "file://%s?mode=w&flush_s=%g" % (log, a.flush_s)
    # --duration keeps the loop (and its logging) going even if this shared
    # machine's latency faults the run: the safe state is logged too
    err = os.path.join(work, "controller.err")
    ctl = wmr_tools.start([a.controller, "--plan", "builtin:paper", "--hal", "ideal", "--duration", "60",
                           "--lcm", url], err_path=err)
    time.sleep(a.run_s)
    if ctl.poll() is not None:
        sys.exit("FAIL: the controller ended before the kill (exit %d): %s" % (ctl.returncode, open(err).read()))
    wmr_tools.stop(ctl, signal.SIGKILL, 10)
    print("controller killed with SIGKILL after %.1f s (exit status %d)" % (a.run_s, ctl.returncode))
    if ctl.returncode != -signal.SIGKILL:
        sys.exit("FAIL: the controller was not killed by SIGKILL")
    events, walked, size = walk_events(log)
    print("log: %d events, %d bytes; last event ends at byte %d" % (events, size, walked))
    failures = []
    if walked != size:
        failures.append("the log ends in the middle of an event (%d of %d bytes)" % (walked, size))
    out = os.path.join(work, "summary.json")
    tool = os.path.join(a.source_dir, "tools", "logtool", "wmr-logtool")
    r = subprocess.run([tool, log, "--types", a.types, "--json", out, "--quiet"], capture_output=True, text=True)
    if r.returncode != 0:
        failures.append("wmr-logtool cannot read the log (exit %d): %s" % (r.returncode, r.stderr.strip()))
    else:
        s = json.load(open(out))
        counts = s.get("counts", s.get("messages", {}))
        state = counts.get("WMR_STATE", 0) if isinstance(counts, dict) else 0
        undecodable = s.get("undecodable", 0)
        # configured 100 Hz on WMR_STATE; at least the time up to the last
        # flush, minus start-up (1 s slack for starting the program)
        expected_min = int(100 * max(0.0, a.run_s - 2 * a.flush_s - 1.0))
        print("decoded: WMR_STATE %d messages (at least %d expected), undecodable %d" % (state, expected_min,
                                                                                           undecodable))
        if undecodable:
            failures.append("%d undecodable messages" % undecodable)
        if state < expected_min:
            failures.append("only %d WMR_STATE messages on disk, expected at least %d" % (state, expected_min))
    for f in failures:
        print("FAIL:", f)
    print("PASS" if not failures else "FAILED")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
