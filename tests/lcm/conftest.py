"""Options of the LCM tests under pytest (tests/lcm/CMakeLists.txt passes them;
tests/conftest.py has the common ones: --controller, --config, --work). The
names are those of the scripts these tests were."""
import os

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))


def pytest_addoption(parser):
    g = parser.getgroup("wmr-lcm", "the LCM tests (tests/lcm)")
    g.addoption("--source-dir", default=os.path.dirname(os.path.dirname(HERE)), help="the source tree (tools/)")
    g.addoption("--types", default="", help="generated Python types (build/.../lcmtypes/python)")
    g.addoption("--no-netns", action="store_true",
                help="stay in this namespace (only inside the vcan guest, where lo is the only network)")
    # controller_sigkill
    g.addoption("--run-s", type=float, default=2.0, help="seconds the controller runs before SIGKILL")
    g.addoption("--flush-s", type=float, default=0.1, help="the file:// log's flush interval")
    # lcm_spy_xvfb
    g.addoption("--publisher", default="", help="the program publishing while lcm-spy runs")
    g.addoption("--publisher-args", default="", help="its arguments (shell words); --lcm URL is added")
    g.addoption("--jar", default="", help="the project's LCM types jar")
    g.addoption("--png", default="", help="the screenshot (the artefact)")
    g.addoption("--seconds", type=float, default=8.0, help="how long lcm-spy runs before the screenshot")


@pytest.fixture(scope="session")
def opt(request):
    """The options by name: opt("--types")."""
    return request.config.getoption
