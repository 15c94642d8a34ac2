"""Options of the CAN tests under pytest (docs/can.md, "Tests"): those that run
inside the vcan guest (python canopen against the drives, case 214, with the
names the script test_canopen_third_party_master.py was run with; the judges
of the candump logs of cases 211/212 (test_controller_loss_log.py), 213
(test_signal_stop_log.py), 217 (test_drive_watches_log.py), 202, 215 and 216),
and the candump log judges CTest runs on the fake bus's logs
(tests/hal/CMakeLists.txt). An absent log option (--iface, --candump-log,
--signal-run, --boot-log, --localnode-log) skips the tests of that log (a host
run of pytest over tests/). tests/conftest.py has the common ones."""
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def pytest_addoption(parser):
    g = parser.getgroup("wmr-can", "python canopen against wmr-sim-drives (tests/hal, vcan case 214)")
    g.addoption("--iface", default="", help="the CAN interface the drives are on (empty: the bus tests are "
                "skipped; they run in the vcan guest, case 214)")
    g.addoption("--nodes", default="1,2", help="the drives' node ids, comma-separated (case 214: 1 and 2, "
                "its heartbeat-loss reactions are assigned to them; the log judges: any)")
    g.addoption("--rated-torque-mnm", type=int, default=10000, help="the drives' 0x6076 [mN m]")
    g.addoption("--consumer-ms", type=int, default=500, help="the drives' heartbeat consumer time of the "
                "master [ms] (0x1016:01)")
    g.addoption("--slack-ms", type=int, default=250,
                help="bound on the drive's reaction after the consumer time [ms] (the guest's emulation)")
    g.addoption("--state-timeout-s", type=float, default=5.0,
                help="BaseNode402 state change timeouts [s] (canopen's default 0.8 s; the guest is slow)")
    j = parser.getgroup("wmr-can-log", "the judges of candump -L logs (tests/hal/test_*_log.py, vcan cases "
                        "211, 212, 213, 217)")
    j.addoption("--candump-log", default="", help="the candump -L log judged (empty: the log tests are "
                "skipped): test_controller_loss_log.py with --consumer-ms, test_drive_watches_log.py with "
                "--watch and --window-ms, test_candump_dbc.py (every frame in the DBC)")
    j.addoption("--resumed", action="store_true", help="controller loss: the stopped controller was "
                "continued (SIGCONT) after the probe; it must not drive again")
    j.addoption("--rest-below-counts-s", type=int, default=None, help="controller loss: the plant must come "
                "to rest, |velocity actual| below this [counts/s] (absent: not judged)")
    j.addoption("--watch", default="", choices=("", "rpdo", "sync"), help="drive watches: which frames were "
                "cut, the RPDO1s (EMCY 0x8250) or the SYNC (EMCY 0x8100)")
    j.addoption("--window-ms", type=int, default=None, help="drive watches: the watch's window [ms] "
                "(0x1400:05 or the SYNC watch)")
    j.addoption("--signal-run", action="append", default=[], metavar="LOG,SIGNAL,LCM_LOG,SUMMARY_JSON",
                help="signal stop: one run of case 213 (repeat the option per run)")
    j.addoption("--types-dir", default="", help="signal stop: the generated Python LCM types (<build>/lcmtypes/python)")

    g = parser.getgroup("wmr-candump", "candump -l logs judged (tests/hal/test_*.py beside this file)")
    g.addoption("--dbc", default=os.path.join(ROOT, "tools", "wmr.dbc"), help="the DBC (default: tools/wmr.dbc)")
    g.addoption("--require-all", action="store_true", help="every message of the DBC occurs in --candump-log")
    g.addoption("--require", default="", help="messages of the DBC that occur in --candump-log (NAME,..)")
    g.addoption("--allow-unknown-ids", default="", help="ids (hex, ID,..) counted, not decoded, in --candump-log")
    g.addoption("--can-doc", default=os.path.join(ROOT, "docs", "can.md"),
                help="the page whose boot table node 1's requests must be (default: docs/can.md)")
    g.addoption("--boot-log", default="", help="a log whose node 1 SDO requests are the boot table "
                "(test_boot_table.py; empty: skipped)")
    g.addoption("--other-log", default="", help="a log of the fixed mapping that the default table must "
                "reject (test_boot_table.py::test_other_log_differs; empty: skipped)")
    g.addoption("--fixed", action="store_true", help="the fixed-mapping rows replace the boot table's")
    g.addoption("--extra", action="store_true", help="the example extra writes (36a..) follow step 35")
    g.addoption("--master-heartbeat-timeout-ms", type=int, default=None, help="the log's configuration key "
                "instead of the table's default (row 30, 0x1016:01; not --consumer-ms, whose default is 214's)")
    g.addoption("--rpdo-timeout-ms", type=int, default=None,
                help="the log's configuration key instead of the table's default (row 34, 0x1400:05)")
    g.addoption("--localnode-log", default="", help="case 215's log of the LocalNode drives "
                "(test_canopen_localnode_drives.py; empty: skipped)")
    g.addoption("--torque-permille", default="", help="the torque per mille commanded to the drives of --nodes (R,L)")
    g.addoption("--mode", type=int, default=10, help="the drives' 0x6060 the boot script writes (10: CST)")


def node_ids(config):
    ids = [int(x) for x in config.getoption("--nodes", "1,2").split(",")]
    if ids != [1, 2]:
        raise pytest.UsageError("--nodes %s: the reactions are assigned to nodes 1 and 2" % ids)
    return ids


def pytest_generate_tests(metafunc):
    """A test taking `n` runs once per drive of --nodes (case 214: 1 and 2), one taking `node` once per
    drive of --nodes (any ids: the log judges), one taking `run` once per --signal-run."""
    if "n" in metafunc.fixturenames:
        metafunc.parametrize("n", node_ids(metafunc.config), ids=lambda n: "node%d" % n)
    if "node" in metafunc.fixturenames:
        ids = [int(x) for x in metafunc.config.getoption("--nodes").split(",")]
        metafunc.parametrize("node", ids, ids=lambda n: "node%d" % n)
    if "run" in metafunc.fixturenames:
        runs = [tuple(r.split(",")) for r in metafunc.config.getoption("--signal-run")]
        for r in runs:
            if len(r) != 4:
                raise pytest.UsageError("--signal-run %s: LOG,SIGNAL,LCM_LOG,SUMMARY_JSON" % ",".join(r))
        # no run: one item that says so (skipped), not an empty parameter set
        metafunc.parametrize("run", runs or [None], ids=lambda r: "SIG%s" % r[1] if r else "no-run")


@pytest.fixture(scope="session")
def opt(request):
    """The options by name: opt("--iface"). None for an option this conftest did not
    register: pytest run on tests/ parses the command line before it reads this file."""
    return lambda name, default=None: request.config.getoption(name, default)
