"""Options of the CAN tests under pytest (docs/can.md, "Tests"): those that run
inside the vcan guest (tests/vcan/cases/214_canopen_sdo_client.sh, 215, 202, 216
pass them) and the candump log judges CTest runs on the fake bus's logs
(tests/hal/CMakeLists.txt). The names of 214's are those the script
test_canopen_third_party_master.py was run with. An absent log option skips
the tests of that log. tests/conftest.py has the common ones."""
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def pytest_addoption(parser):
    g = parser.getgroup("wmr-can", "python canopen against wmr-sim-drives (tests/hal, vcan case 214)")
    g.addoption("--iface", default="", help="the CAN interface the drives are on (empty: the bus tests are "
                "skipped; they run in the vcan guest, case 214)")
    g.addoption("--nodes", default="1,2", help="the drives' node ids (the heartbeat-loss reactions are "
                "assigned to 1 and 2)")
    g.addoption("--rated-torque-mnm", type=int, default=10000, help="the drives' 0x6076 [mN m]")
    g.addoption("--consumer-ms", type=int, default=500, help="the drives' heartbeat consumer time of the "
                "master [ms] (0x1016:01)")
    g.addoption("--slack-ms", type=int, default=250,
                help="bound on the drive's reaction after the consumer time [ms] (the guest's emulation)")
    g.addoption("--state-timeout-s", type=float, default=5.0,
                help="BaseNode402 state change timeouts [s] (canopen's default 0.8 s; the guest is slow)")

    g = parser.getgroup("wmr-candump", "candump -l logs judged (tests/hal/test_*.py beside this file)")
    g.addoption("--dbc", default=os.path.join(ROOT, "tools", "wmr.dbc"), help="the DBC (default: tools/wmr.dbc)")
    g.addoption("--candump-log", default="", help="a log every frame of which must be in the DBC "
                "(test_candump_dbc.py; empty: skipped)")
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
    """A test taking `n` runs once per drive of --nodes."""
    if "n" in metafunc.fixturenames:
        metafunc.parametrize("n", node_ids(metafunc.config), ids=lambda n: "node%d" % n)


@pytest.fixture(scope="session")
def opt(request):
    """The options by name: opt("--iface"). None for an option this conftest did not
    register: pytest run on tests/ parses the command line before it reads this file."""
    return lambda name, default=None: request.config.getoption(name, default)
