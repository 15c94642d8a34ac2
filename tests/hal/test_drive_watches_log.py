"""The drives' own watches on the controller (the RPDO deadline, the SYNC
watch), judged from a candump -L log of the drives' bus, under pytest (vcan
case 217_can_drive_watches runs it after each run; docs/can.md, "Master
heartbeat"):

    python -m pytest -s test_drive_watches_log.py --candump-log LOG --watch rpdo|sync
                     --window-ms MS --nodes 1,2

(the options: tests/hal/conftest.py; without --candump-log, --watch or
--window-ms every test is skipped). What is judged and the bounds:
tests/hal/can_drive_watches.py, whose judges this calls; one test per drive,
its line (measured delay beside the bound) printed (-s) and the message of
its assert.
"""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import can_drive_watches as watches  # noqa: E402
from wmr_tools import parse_candump  # noqa: E402  (tests/conftest.py puts tools/python on the path)


@pytest.fixture(scope="session")
def frames(opt):
    missing = [o for o in ("--candump-log", "--watch", "--window-ms") if not opt(o)]
    if missing:
        pytest.skip("no %s: judged in the vcan guest (tests/vcan/cases/217_can_drive_watches.sh)" % ", ".join(missing))
    return parse_candump(opt("--candump-log"))


def test_watch_fires_in_its_window(frames, opt, node):
    """EMCY 0x8250 (rpdo) / 0x8100 (sync) not before the window after the last frame, within the bound."""
    ok, what = watches.JUDGES[opt("--watch")](frames, opt("--window-ms"), node)
    line = "drive %d: %s %s" % (node, "ok" if ok else "FAIL", what)
    print("\n" + line)
    assert ok, line
