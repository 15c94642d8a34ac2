"""The real controller killed with SIGKILL mid-run leaves its LCM log readable
up to the last flush (docs/logging.md), under pytest.

wmr-controller (ideal HAL, the paper's path) logs to file://LOG?flush_s=F; after
--run-s it is killed with SIGKILL. The log must then end exactly on an event
boundary, every event must decode with the generated Python types (through
tools/logtool/wmr-logtool), and it must hold at least the messages of the
time up to the last flush (run time - 2 flush intervals, at the configured
rate).

  python3 -m pytest -s tests/lcm/test_controller_sigkill.py --controller EXE --source-dir DIR --types DIR
                    [--run-s 2.0] [--flush-s 0.1]
"""
import json
import os
import signal
import subprocess
import time

import pytest

import wmr_tools


@pytest.fixture(scope="module")
def killed(ctx, opt):
    """(the log, its work directory) of a controller killed with SIGKILL after --run-s."""
    run_s, flush_s = opt("--run-s"), opt("--flush-s")
    log = os.path.join(ctx.work, "killed.lcmlog")
    if os.path.exists(log):
        os.remove(log)
    url = "file://%s?mode=w&flush_s=%g" % (log, flush_s)
    # --duration keeps the loop (and its logging) going even if this shared
    # machine's latency faults the run: the safe state is logged too
    err = os.path.join(ctx.work, "controller.err")
    ctl = wmr_tools.start([ctx.controller, "--plan", "builtin:paper", "--hal", "ideal", "--duration", "60",
                           "--lcm", url], err_path=err)
    time.sleep(run_s)
    ended = ctl.poll()
    wmr_tools.stop(ctl, signal.SIGKILL, 10)
    with open(err) as f:
        assert ended is None, "the controller ended before the kill (exit %d): %s" % (ended, f.read())
    print("controller killed with SIGKILL after %.1f s (exit status %d)" % (run_s, ctl.returncode))
    assert ctl.returncode == -signal.SIGKILL, "the controller was not killed by SIGKILL (exit %d)" % ctl.returncode
    return log


def test_log_ends_on_event_boundary(killed):
    """Every event of the log is whole: the last one ends at the file's last byte."""
    ends = [ev.end for ev in wmr_tools.read_lcm_log(killed)]  # LcmLogError on a wrong sync word
    events, walked, size = len(ends), (ends[-1] if ends else 0), os.path.getsize(killed)
    print("log: %d events, %d bytes; last event ends at byte %d" % (events, size, walked))
    assert walked == size, "the log ends in the middle of an event (%d of %d bytes)" % (walked, size)


@pytest.fixture(scope="module")
def decoded(ctx, opt, killed):
    """wmr-logtool's summary of the log."""
    out = os.path.join(ctx.work, "summary.json")
    tool = os.path.join(opt("--source-dir"), "tools", "logtool", "wmr-logtool")
    r = subprocess.run([tool, killed, "--types", opt("--types"), "--json", out, "--quiet"], capture_output=True,
                       text=True)
    assert r.returncode == 0, "wmr-logtool cannot read the log (exit %d): %s" % (r.returncode, r.stderr.strip())
    with open(out) as f:
        s = json.load(f)
    counts = s.get("counts", s.get("messages", {}))
    state = counts.get("WMR_STATE", 0) if isinstance(counts, dict) else 0
    # configured 100 Hz on WMR_STATE; at least the time up to the last
    # flush, minus start-up (1 s slack for starting the program)
    expected_min = int(100 * max(0.0, opt("--run-s") - 2 * opt("--flush-s") - 1.0))
    undecodable = s.get("undecodable", 0)
    print("decoded: WMR_STATE %d messages (at least %d expected), undecodable %d" % (state, expected_min,
                                                                                       undecodable))
    return state, expected_min, undecodable


def test_all_decodable(decoded):
    _, _, undecodable = decoded
    assert undecodable == 0, "%d undecodable messages" % undecodable


def test_messages_up_to_last_flush(decoded):
    state, expected_min, _ = decoded
    assert state >= expected_min, "only %d WMR_STATE messages on disk, expected at least %d" % (state, expected_min)
