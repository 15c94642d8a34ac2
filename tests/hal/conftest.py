"""Options of the CAN tests under pytest that run inside the vcan guest
(tests/vcan/cases/214_canopen_sdo_client.sh passes them; docs/can.md, "Tests").
The names are those the script test_canopen_third_party_master.py was run
with. tests/conftest.py has the common ones."""
import pytest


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


def node_ids(config):
    ids = [int(x) for x in config.getoption("--nodes").split(",")]
    if ids != [1, 2]:
        raise pytest.UsageError("--nodes %s: the reactions are assigned to nodes 1 and 2" % ids)
    return ids


def pytest_generate_tests(metafunc):
    """A test taking `n` runs once per drive of --nodes."""
    if "n" in metafunc.fixturenames:
        metafunc.parametrize("n", node_ids(metafunc.config), ids=lambda n: "node%d" % n)


@pytest.fixture(scope="session")
def opt(request):
    """The options by name: opt("--iface")."""
    return request.config.getoption
