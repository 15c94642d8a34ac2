"""The drives' reaction to a dead or hung controller, or to a cut bus, judged
from a candump -L log alone, under pytest (vcan cases
211_can_controller_killed and 212_can_bus_cut run it after each run; docs/can.md,
"Master heartbeat"):

    python -m pytest -s test_controller_loss_log.py --candump-log LOG --consumer-ms MS
                     --nodes 1,2 [--resumed] [--rest-below-counts-s COUNTS_S]

(the options: tests/hal/conftest.py; without --candump-log every test is
skipped). What is judged and the bounds: tests/hal/can_controller_loss.py,
whose judge_log() this calls (tools/fault-campaign calls the same through
judge_frames()). The judgement is made once per session, printing its lines
(-s); each test asserts one part of it with the failing lines as message.
"""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import can_controller_loss as loss  # noqa: E402
from wmr_tools import parse_candump  # noqa: E402  (tests/conftest.py puts tools/python on the path)


@pytest.fixture(scope="session")
def judged(opt):
    if not opt("--candump-log"):
        pytest.skip("no --candump-log: judged in the vcan guest (tests/vcan/cases/211_can_controller_killed.sh, "
                    "212_can_bus_cut.sh)")
    nodes = [int(x) for x in opt("--nodes").split(",")]
    print("\njudging %s: consumer %d ms, nodes %s%s%s" % (
        opt("--candump-log"), opt("--consumer-ms"), nodes, ", resumed" if opt("--resumed") else "",
        ", at rest below %d counts/s" % opt("--rest-below-counts-s") if opt("--rest-below-counts-s") is not None
        else ""))
    return loss.judge_log(parse_candump(opt("--candump-log")), opt("--consumer-ms"), nodes, opt("--resumed"),
                          opt("--rest-below-counts-s"))


def test_log(judged):
    """The probe's frames and the controller's heartbeat are in the log; the controller was silent during the probe."""
    fails = judged["log"].failures()
    assert not fails, "\n".join(fails)


def test_drive_stops(judged, node):
    """Leaves Operation enabled, EMCY 0x8130 not before the consumer time, torque no longer drives, within the bound."""
    if not judged["log"].holds() and not judged["drive"]:
        pytest.skip("the log could not be judged (test_log)")
    fails = judged["drive"][node].failures()
    assert not fails, "\n".join(fails)


def test_plant_at_rest(judged, opt, node):
    """|velocity actual| below --rest-below-counts-s within the bound after the reaction."""
    if opt("--rest-below-counts-s") is None:
        pytest.skip("no --rest-below-counts-s")
    assert node in judged["rest"], "drive %d: not judged at rest, it did not react (test_drive_stops)" % node
    fails = judged["rest"][node].failures()
    assert not fails, "\n".join(fails)


def test_resumed_does_not_drive(judged, opt):
    """The stopped controller, continued, sends neither controlword 0x0F nor a torque."""
    if not opt("--resumed"):
        pytest.skip("no --resumed")
    assert "resumed" in judged, "resumed: not judged (test_log)"
    fails = judged["resumed"].failures()
    assert not fails, "\n".join(fails)
