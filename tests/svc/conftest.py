"""Options of tests/svc's pytest files (tests/svc/CMakeLists.txt passes them;
tests/conftest.py has the common ones: --plan-tool, --config, --work)."""
import pytest


def pytest_addoption(parser):
    g = parser.getgroup("wmr-svc", "the service mode's command tests (tests/svc)")
    g.addoption("--cmd", default="", help="wmr-cmd")
    g.addoption("--types", default="", help="generated Python types (build/.../lcmtypes/python)")
    g.addoption("--make-plan", default="", help="tests/svc's make_plan (writes a valid plan file)")


@pytest.fixture(scope="session")
def opt(request):
    """The options by name: opt("--cmd")."""
    return request.config.getoption
