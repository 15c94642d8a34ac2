"""A catchable signal stops the drives, judged from each run's candump -L log
and the controller's own LCM log, under pytest (vcan case
213_can_signal_stop runs it once for its four runs; docs/control.md,
"Signals and exit status"):

    python -m pytest -s test_signal_stop_log.py --types-dir BUILD/lcmtypes/python --nodes 1,2
                     --signal-run LOG,SIGNAL,LCM_LOG,SUMMARY_JSON [--signal-run ...]

(the options: tests/hal/conftest.py; without --signal-run every test is
skipped). What is judged: tests/hal/can_signal_stop.py, whose judges this
calls. Each run is judged once, its lines printed (-s) under "== SIG<name>";
the tests, per run (the markers, the LCM log) and per run and drive, assert
the parts with the failing lines as message.
"""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import can_signal_stop as stop  # noqa: E402
from wmr_tools import Findings, parse_candump  # noqa: E402  (tests/conftest.py puts tools/python on the path)


@pytest.fixture(scope="session")
def judged(opt):
    """judged(run): the judgement of one --signal-run, made once: {"markers": Findings, "times": (t_m0, t_sig)
    or None, "drive": {n: Findings}, "lcm": Findings}."""
    cache = {}
    nodes = [int(x) for x in opt("--nodes").split(",")]

    def of(run):
        if run is None:
            pytest.skip("no --signal-run: judged in the vcan guest (tests/vcan/cases/213_can_signal_stop.sh)")
        if run not in cache:
            log, sig, lcm_log, summary = run
            print("\n== SIG%s" % sig)
            frames = parse_candump(log)
            res = {"markers": Findings(), "drive": {}, "lcm": Findings()}
            res["times"] = stop.markers(frames, sig, res["markers"])
            if res["times"]:
                for n in nodes:
                    res["drive"][n] = Findings()
                    stop.between_markers(frames, res["times"][0], res["times"][1], n, res["drive"][n])
                    stop.judge_drive(frames, res["times"][1], n, res["drive"][n])
            if opt("--types-dir"):
                stop.lcm_log_end(lcm_log, opt("--types-dir"), res["lcm"])
            if summary and os.path.exists(summary):
                print(stop.summary_line(summary))
            cache[run] = res
        return cache[run]
    return of


def test_markers(judged, run):
    """One marker frame before kill() and one after it in the log."""
    fails = judged(run)["markers"].failures()
    assert not fails, "\n".join(fails)


def test_drive_stopped(judged, run, node):
    """Driven before; at most one RPDO1 with torque after the marker, then quick stop, disable voltage."""
    res = judged(run)
    if not res["times"]:
        pytest.skip("SIG%s: no markers (test_markers)" % run[1])
    fails = res["drive"][node].failures()
    assert not fails, "\n".join(fails)


def test_lcm_log_ends_with_stop_cycle(judged, run, opt):
    """The controller's own LCM log's last WMR_STATE and WMR_TORQUES are the stop cycle."""
    if not opt("--types-dir"):
        pytest.skip("no --types-dir")
    fails = judged(run)["lcm"].failures()
    assert not fails, "\n".join(fails)
