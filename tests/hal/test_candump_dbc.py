"""A candump -l log decodes with tools/wmr.dbc through cantools
(tests/hal/decode_candump_log.py reads it): every data frame is a message of the
DBC with the DBC's length and decodes (error frames are counted, ids of
--allow-unknown-ids too); with --require-all every message of the DBC, with
--require those named, occur at least once, one test per message. CTest runs
it on the fake bus's log (tests/hal/CMakeLists.txt), vcan cases 202, 215 and
216 on candump's; and the decoder rejects the bad logs of tests/hal/data.

    python -m pytest -s test_candump_dbc.py --candump-log LOG [--require-all | --require NMT,SYNC,..]

(options: tests/hal/conftest.py; without --candump-log the log's tests are
skipped). -s prints the frames per message and the counts.
"""
import os

import pytest

import decode_candump_log as dcl

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
# the default where pytest runs on tests/ and has not registered tests/hal/conftest.py's options
DBC = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "tools", "wmr.dbc")


def option(config, name, default=None):
    v = config.getoption(name, default)
    return default if v is None else v


def dbc(config):
    if dcl.cantools is None:  # a log given must be judged; the host's python3 alone skips
        (pytest.fail if option(config, "--candump-log") else pytest.skip)(
            "cantools is not installed: run with the project's .venv/bin/python (tools/bootstrap)")
    return dcl.cantools.database.load_file(option(config, "--dbc", DBC))


def pytest_generate_tests(metafunc):
    """test_message_occurs: one per message required (none without --require-all / --require)."""
    if "message" in metafunc.fixturenames:
        c = metafunc.config
        if option(c, "--require-all") and option(c, "--candump-log"):
            names = [m.name for m in dbc(c).messages]
        else:
            names = [x for x in option(c, "--require", "").split(",") if x]
        metafunc.parametrize("message", names, ids=names)


@pytest.fixture(scope="session")
def decoded(request):
    """--candump-log decoded; the frames per message and the counts printed."""
    path = option(request.config, "--candump-log")
    if not path:
        pytest.skip("no --candump-log: run on the fake bus's log by CTest, on candump's by vcan cases 202, 215, 216")
    allowed = {int(x, 16) for x in option(request.config, "--allow-unknown-ids", "").split(",") if x}
    d = dcl.Decoded(dbc(request.config), path, allowed)
    print("\n".join(d.report()))
    return d


def test_every_frame_in_the_dbc(decoded):
    assert decoded.total > 0, "the log has no frame"
    assert not decoded.bad, f"{len(decoded.bad)} frame(s) the DBC does not know:\n" + "\n".join(decoded.bad[:20])


def test_message_occurs(decoded, message):
    assert decoded.seen.get(message, 0) > 0, f"no {message} frame in the log"


@pytest.mark.parametrize("bad, why", [("unknown_id", "id 0x123 is not in the DBC"),
                                      ("wrong_length", "TPDO1_1 (0x181) has 5 bytes, the DBC says 6")])
def test_decoder_rejects(request, bad, why):
    """The decoder does reject what the DBC does not know: the bad line named, with why."""
    d = dcl.Decoded(dbc(request.config), os.path.join(DATA, bad + ".log"))
    print("\n".join(d.report() + d.bad))
    assert any(why in b for b in d.bad), f"{bad}.log: the decoder did not report '{why}': {d.bad}"
