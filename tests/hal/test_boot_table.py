"""docs/can.md's boot table is what the master sends node 1, byte for byte
(tests/hal/check_boot_table.py says how a log is read and compared): one test
per documented request, then no request more, every request answered, every SDO
frame of node 1 decoded without abort. CTest runs it on the fake bus's logs
(tests/hal/CMakeLists.txt), vcan cases 202 and 216 on candump's.

    python -m pytest -s test_boot_table.py --boot-log LOG [--fixed] [--extra]
        [--master-heartbeat-timeout-ms N] [--rpdo-timeout-ms N]
    python -m pytest -s test_boot_table.py::test_other_log_differs --other-log FIXED_LOG

(options: tests/hal/conftest.py; without --boot-log / --other-log those tests
are skipped). -s prints node 1's requests decoded and the counts.
"""
import functools
import os

import pytest

import check_boot_table as cbt

try:
    import cantools
except ImportError:  # the host's python3 without the .venv (tools/bootstrap)
    cantools = None


# the defaults where pytest runs on tests/ and has not registered tests/hal/conftest.py's options
DOC = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "docs", "can.md")
DBC = os.path.join(os.path.dirname(DOC), os.pardir, "tools", "wmr.dbc")


def option(config, name, default=None):
    v = config.getoption(name, default)
    return default if v is None else v


@functools.lru_cache(maxsize=None)
def _doc(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


def documented(config):
    """(want, notes): node 1's requests the doc's tables say for these options."""
    want = cbt.expected(_doc(option(config, "--can-doc", DOC)), option(config, "--fixed"),
                        option(config, "--extra"))
    notes = []
    for key, opt in (("master_heartbeat_timeout_ms", "--master-heartbeat-timeout-ms"),
                     ("rpdo_timeout_ms", "--rpdo-timeout-ms")):
        if option(config, opt) is not None:
            notes += cbt.relax(want, key, option(config, opt))
    return want, notes


def pytest_generate_tests(metafunc):
    """test_request: one per documented request, named by its row."""
    if "i" in metafunc.fixturenames:
        want, _ = documented(metafunc.config)
        metafunc.parametrize("i", range(len(want)), ids=["row" + step for step, _ in want])


def load(request, name):
    path = option(request.config, name)
    if not path:
        pytest.skip(f"no {name}: run on the fake bus's logs by CTest, on candump's by vcan cases 202, 216")
    if cantools is None:
        pytest.fail("cantools is not installed: run with the project's .venv/bin/python (tools/bootstrap)")
    return cbt.Log(cantools.database.load_file(option(request.config, "--dbc", DBC)), path)


@pytest.fixture(scope="session")
def want(request):
    w, notes = documented(request.config)
    for n in notes:
        print(n)
    return w


@pytest.fixture(scope="session")
def boot(request, want):
    """--boot-log read; its requests, decoded, and the counts printed."""
    log = load(request, "--boot-log")
    for k, (text, dec) in enumerate(log.requests, 1):
        print(f"{k:3d} {text}  {dec}")
    print(f"requests {len(log.requests)}, documented {len(want)}, replies {len(log.replies)}, "
          f"retries {log.retries}, differences {len(cbt.differences(want, log.frames()))}")
    return log


def test_request(boot, want, i):
    d = cbt.difference(want, boot.frames(), i)
    assert d is None, d


def test_no_request_beyond_the_table(boot, want):
    more = [cbt.difference(want, boot.frames(), i) for i in range(len(want), len(boot.requests))]
    assert not more, "\n".join(more[:20])


def test_every_request_answered(boot):
    d = boot.unanswered()
    assert d is None, d


def test_sdo_frames_decode_without_abort(boot):
    assert not boot.bad, "\n".join(boot.bad[:20])


def test_relaxed_consumer_time_is_row_30(request):
    """The relaxation the cases ask for changes row 30's value bytes and nothing else."""
    doc = _doc(option(request.config, "--can-doc", DOC))
    want = cbt.expected(doc, False, False)
    relaxed = list(want)
    notes = cbt.relax(relaxed, "master_heartbeat_timeout_ms", 2000)
    changed = [(w, r) for w, r in zip(want, relaxed) if w != r]
    assert [w[0] for w, _ in changed] == ["30"], notes
    assert changed[0][1][1] == "601#23161001D0077F00", notes  # 0x007F0000 | 2000, little-endian


def test_other_log_differs(request, want):
    """A log of the fixed mapping is not the default table: the checker finds the
    difference, first at a row the fixed-mapping table (docs/can.md, "Drive description") replaces."""
    other = load(request, "--other-log")
    got = other.frames()
    diffs = cbt.differences(want, got)
    for d in diffs[:20]:
        print(d)
    assert diffs, f"the checker finds no difference between the table and {option(request.config, '--other-log')}"
    _, repl, _ = cbt.tables(_doc(option(request.config, "--can-doc", DOC)))
    first = next(i for i in range(max(len(want), len(got))) if cbt.difference(want, got, i))
    step = want[first][0] if first < len(want) else "-"
    assert step in repl, f"the first difference, {diffs[0]}, is not at a fixed-mapping row ({sorted(repl)})"
