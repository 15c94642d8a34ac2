"""Options of the LCM tests under pytest (tests/lcm/CMakeLists.txt passes them;
tests/conftest.py has the common ones: --controller, --config, --work). The
names are those of the scripts these tests were, and lcm_logger_e2e.py still
takes them for the vcan guest's case 301 (docs/logging.md)."""
import os

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))


def pytest_addoption(parser):
    g = parser.getgroup("wmr-lcm", "the LCM tests (tests/lcm)")
    g.addoption("--source-dir", default=os.path.dirname(os.path.dirname(HERE)), help="the source tree (tools/)")
    g.addoption("--types", default="", help="generated Python types (build/.../lcmtypes/python)")
    g.addoption("--no-netns", action="store_true",
                help="stay in this namespace (only inside the vcan guest, where lo is the only network)")
    # lcm_logger_e2e: the loop, lcm-logger and the comparison
    g.addoption("--loop", default="", help="the control-loop program")
    g.addoption("--loop-args", default="", help="its arguments (shell words); --lcm URL, "
                "--duration and --summary-json are added")
    g.addoption("--duration", type=float, default=5.0, help="passed as --duration; 0: not passed "
                "(the loop ends by itself)")
    g.addoption("--artefacts", default="", help="keep the log, summaries and plots here")
    g.addoption("--summary-map", default="", help="KEY_IN_RUN=KEY_IN_LOG,... when the run's names differ "
                "(nested keys of the run's JSON joined with '.')")
    g.addoption("--tolerance", default="", help="KEY_IN_RUN=ABS,... for values the run prints rounded")
    g.addoption("--goal-key", default="", help="key of the run's JSON holding the goal pose [x, y, theta] "
                "(given to the log tool as --goal)")
    g.addoption("--logger-url", default="udpm://239.255.76.67:7667?ttl=0", help="lcm-logger's URL (the same "
                "group; e.g. with &recv_buf_size=N where the receiver may stall, as in an emulated guest)")
    g.addoption("--logger-prefix", default="", help="command words before lcm-logger (e.g. 'nice -n -15' "
                "where a free-running loop shares few CPUs with it)")
    g.addoption("--logger-wait", type=float, default=1.0,
                help="seconds between starting lcm-logger and the loop (longer under emulation)")
    g.addoption("--log-dir", default="", help="where lcm-logger writes while it records (e.g. a tmpfs: in the "
                "vcan guest a write to the 9p-shared file system can stall it long enough for LCM's receive "
                "queue to overflow); the log is moved to the artefacts afterwards")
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
