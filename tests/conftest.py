"""Options and fixtures of the Python tests under pytest (tests/CMakeLists.txt,
wmr_add_pytest, passes the options). Every random test takes its seed from
WMR_TEST_SEED (default 20031208), printed in the session's header, as
tests/common/wmr_test_seed.h does for the C++ tests."""
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools", "python"))  # wmr_tools

SEED = int(os.environ.get("WMR_TEST_SEED", "20031208"), 0)


class Ctx:
    """The tools and directories a test runs with."""

    def __init__(self, config):
        self.seed = SEED
        self.sil = config.getoption("--sil")
        self.plan_tool = config.getoption("--plan-tool")
        self.config_dir = config.getoption("--config-dir")
        self.work = config.getoption("--work")
        self.plan_dir = config.getoption("--plan-dir") or self.work
        self.controller = config.getoption("--controller")
        self.config = config.getoption("--config")


def pytest_addoption(parser):
    g = parser.getgroup("wmr", "the wmr build under test")
    g.addoption("--sil", default="", help="wmr-sil")
    g.addoption("--plan-tool", default="", help="wmr-plan (empty: the test says what it does without)")
    g.addoption("--config-dir", default=os.path.join(ROOT, "config"), help="config/ (default: the source tree's)")
    g.addoption("--work", default="", help="scratch directory (default: pytest's tmp_path_factory)")
    g.addoption("--plan-dir", default="", help="where plans are kept and reused (default: --work)")
    g.addoption("--controller", default="", help="wmr-controller")
    g.addoption("--config", default="", help="the INI file the programs under test run with (empty: their default)")


def pytest_report_header(config):
    return "random seed: %d (set WMR_TEST_SEED to repeat)" % SEED


@pytest.fixture(scope="session")
def ctx(request, tmp_path_factory):
    c = Ctx(request.config)
    if not c.work:
        c.work = str(tmp_path_factory.mktemp("work"))
        c.plan_dir = c.plan_dir or c.work
    os.makedirs(c.work, exist_ok=True)
    os.makedirs(c.plan_dir, exist_ok=True)
    return c
