"""End-to-end (pytest): a control loop publishes over LCM udpm (inside a
private network namespace), the REAL lcm-logger (/usr/bin/lcm-logger, Debian
liblcm-bin) records, then every message of the log is decoded with the
generated Python types (tools/logtool). Checks:
  - no message is undecodable and every wmr channel is there,
  - each channel's message count and rate match the configured rates
    (loop.log_rate_hz, loop.status_rate_hz) within 1 %,
  - the report computed from the log equals the one the run printed
    (--summary-json of the loop program: every key both have).

  python3 -m pytest -s tests/lcm/test_lcm_logger_e2e.py --loop PROGRAM [--loop-args "..."] [--config INI]
                    --source-dir DIR --types DIR [--duration S] [--artefacts DIR] [...]
(the options: tests/lcm/conftest.py). The vcan guest runs it through
lcm_logger_e2e.py with the same options.
"""
import json
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import time

import pytest

from netns import NetNs

URL = "udpm://239.255.76.67:7667?ttl=0"
FAST = ("WMR_STATE", "WMR_REFERENCE", "WMR_TORQUES", "WMR_SCALER")
SLOW = ("WMR_DRIVES", "WMR_STATS")


def expected_count(first, last, div):
    """Messages the logger publishes for the records of cycles first..last
    (none dropped): one for the first record of each bucket of div cycles, plus
    the last record at close when it was not the first of its bucket."""
    n = last // div - first // div + 1
    last_is_first_of_bucket = (last == first) or (last % div == 0)
    return n + (0 if last_is_first_of_bucket else 1)


def load_json_lenient(path):
    """JSON as C's printf writes it: a bare inf / nan (not JSON) is read as
    Infinity / NaN rather than failing the whole comparison."""
    text = open(path).read()
    text = re.sub(r'(?<=[:\[,\s])(-?)inf(?=[\s,\]}])', lambda m: m.group(1) + "Infinity", text)
    text = re.sub(r'(?<=[:\[,\s])-?nan(?=[\s,\]}])', "NaN", text)
    return json.loads(text)


def flatten(d, prefix=""):
    """{"a": {"b": 1}} -> {"a.b": 1}"""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, prefix + k + "."))
        else:
            out[prefix + k] = v
    return out


def ini_rates(path):
    """loop.rate_hz, log_rate_hz, status_rate_hz of an INI (defaults of config/default.ini)."""
    rates = {"rate_hz": 1000.0, "log_rate_hz": 100.0, "status_rate_hz": 10.0}
    if path:
        section = None
        for line in open(path):
            line = line.split(";")[0].split("#")[0].strip()
            if line.startswith("["):
                section = line.strip("[]").strip()
            elif "=" in line and section == "loop":
                k, v = (x.strip() for x in line.split("=", 1))
                if k in rates:
                    rates[k] = float(v)
    return rates


def close(a, b, abs_tol=1e-7):
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or isinstance(b, str):
        return a == b
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        # the run prints %.9g: 1e-8 relative; abs 1e-7 for values computed
        # from such printed inputs (an error against a printed goal)
        return math.isclose(float(a), float(b), rel_tol=1e-8, abs_tol=abs_tol)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(close(x, y, abs_tol) for x, y in zip(a, b))
    return a == b


def stop_logger(logger, work):
    """SIGINT to lcm-logger (it closes the log); its output, also kept in work/lcm-logger.out."""
    logger.send_signal(signal.SIGINT)
    try:
        out, _ = logger.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        logger.kill()
        out, _ = logger.communicate()
    with open(os.path.join(work, "lcm-logger.out"), "w") as f:
        f.write(out)
    lines = out.strip().splitlines()
    for line in lines:
        if not line.startswith("Summary:"):
            print("lcm-logger:", line)
    if lines and lines[-1] != "Logger exiting":
        print("lcm-logger:", lines[-1])


def record(opt, config, log, run_json):
    """The loop runs while lcm-logger records into log (through --log-dir when
    given); returns the loop's exit status."""
    work = os.path.dirname(log)
    rec_log = os.path.join(opt("--log-dir"), "wmr-e2e-%d.lcmlog" % os.getpid()) if opt("--log-dir") else log
    duration = opt("--duration")
    with NetNs("lcm", enabled=not opt("--no-netns")) as ns:
        logger = subprocess.Popen(ns.cmd(shlex.split(opt("--logger-prefix")) +
                                         ["/usr/bin/lcm-logger", "--lcm-url=" + opt("--logger-url"), "-f", rec_log]),
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        time.sleep(opt("--logger-wait"))  # subscribed before the first message
        if logger.poll() is not None:
            print(logger.stdout.read())
            pytest.fail("lcm-logger exited at start (exit %d)" % logger.returncode)
        argv = [opt("--loop")] + shlex.split(opt("--loop-args"))
        if config:
            argv += ["--config", config]
        argv += ["--lcm", URL, "--summary-json", run_json]
        if duration > 0:
            argv += ["--duration", "%g" % duration]
        print("run:", " ".join(shlex.quote(x) for x in argv))
        t0 = time.monotonic()
        run = subprocess.run(ns.cmd(argv), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                             timeout=(duration if duration > 0 else 60) * 4 + 60)
        print(run.stdout, end="")
        print("run took %.2f s, exit %d" % (time.monotonic() - t0, run.returncode))
        time.sleep(0.5)  # the last datagrams
        stop_logger(logger, work)
        if rec_log != log and os.path.exists(rec_log):
            shutil.move(rec_log, log)
    return run.returncode


def print_channels(channels):
    print("channel         got  expected  rate_hz  configured")
    for ch, (got, exp, rate, want_rate) in channels.items():
        print("%-14s %5d  %8d  %7.3f  %10.3f" % (ch, got, exp, rate, want_rate))


@pytest.fixture(scope="module")
def e2e(ctx, opt):
    """The recorded run: {"run": the run's summary (flat), "rc": its exit status,
    "log": the log's report, "channels": {ch: (messages, expected, rate_hz, configured_hz)}}."""
    assert opt("--loop") and opt("--types"), "needs --loop and --types"
    work = opt("--artefacts") or ctx.work
    os.makedirs(work, exist_ok=True)
    log = os.path.join(work, "run.lcmlog")
    run_json = os.path.join(work, "run-summary.json")
    log_json = os.path.join(work, "log-summary.json")
    for p in (log, run_json, log_json):
        if os.path.exists(p):
            os.remove(p)
    rc = record(opt, ctx.config, log, run_json)
    r = flatten(load_json_lenient(run_json)) if os.path.exists(run_json) else {}
    if r and rc != 0:
        print("note: the loop program exited with %d (its run state: %s %s); the log is checked all the same"
              % (rc, r.get("run_state"), r.get("fault")))

    tool = os.path.join(opt("--source-dir"), "tools", "logtool", "wmr-logtool")
    goal = []
    if opt("--goal-key") and isinstance(r.get(opt("--goal-key")), list):
        goal = ["--goal", ",".join("%.17g" % v for v in r[opt("--goal-key")])]
    lt = subprocess.run([tool, log, "--types", opt("--types"), "--json", log_json,
                         "--plots", os.path.join(work, "plots")] + goal,
                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(lt.stdout, end="")
    assert os.path.exists(log_json), "wmr-logtool wrote no summary (exit %d)" % lt.returncode
    with open(log_json) as f:
        s = json.load(f)

    rates = ini_rates(ctx.config)
    first, last = int(s["first_cycle"]), int(s["cycles"])
    channels = {}
    for ch in FAST + SLOW:
        want_rate = rates["log_rate_hz"] if ch in FAST else rates["status_rate_hz"]
        div = max(1, round(rates["rate_hz"] / want_rate))
        channels[ch] = (s["messages"].get(ch, 0), expected_count(first, last, div), s["rate_hz"].get(ch, 0.0),
                        want_rate)
    print_channels(channels)
    return {"run": r, "rc": rc, "log": s, "channels": channels}


def test_run_summary(e2e):
    assert e2e["run"], "the loop program wrote no summary (exit %d)" % e2e["rc"]


def test_reader(e2e):
    reader = e2e["log"].get("reader")
    assert reader == "lcm.EventLog", \
        "log read with %s, not LCM's lcm.EventLog (run tools/bootstrap: PyPI lcm in .venv)" % reader


def test_all_decodable(e2e):
    assert e2e["log"]["undecodable"] == 0, "%d undecodable messages" % e2e["log"]["undecodable"]


def test_cycles(e2e):
    """The log's last cycle is the run's last."""
    if "cycles" not in e2e["run"]:
        pytest.skip("the run's summary has no cycles")
    cycles, last = int(e2e["run"]["cycles"]), int(e2e["log"]["cycles"])
    assert cycles == last, "the run made %d cycles, the log's last is cycle %d" % (cycles, last)


@pytest.mark.parametrize("ch", FAST + SLOW)
def test_count(e2e, ch):
    """As many messages as the logger publishes for the log's cycles, within 1 %."""
    got, exp, _, _ = e2e["channels"][ch]
    assert abs(got - exp) <= 0.01 * exp, "%s: %d messages, expected %d (within 1 %%)" % (ch, got, exp)


@pytest.mark.parametrize("ch", FAST + SLOW)
def test_rate(e2e, ch):
    """The configured rate within 1 %, on at least 11 messages."""
    got, _, rate, want_rate = e2e["channels"][ch]
    assert got >= 11, "%s: only %d messages: the run is too short to check its rate" % (ch, got)
    assert abs(rate - want_rate) <= 0.01 * want_rate, \
        "%s: %.3f Hz, configured %.3f Hz (within 1 %%)" % (ch, rate, want_rate)


def test_report(e2e, opt):
    """Every field of the run's summary that the log's report has (under its
    name in --summary-map) is equal, within --tolerance where the run rounds;
    at least 5 of them."""
    r, s = e2e["run"], e2e["log"]
    mapping = dict(kv.split("=", 1) for kv in opt("--summary-map").split(",") if kv)
    tol = {k: float(v) for k, v in (kv.split("=", 1) for kv in opt("--tolerance").split(",") if kv)}
    compared = 0
    differ = []
    for k_run, v in sorted(r.items()):
        k_log = mapping.get(k_run, k_run)
        if k_log not in s:
            continue
        compared += 1
        print("  %-28s run %-24s log %s" % (k_run, json.dumps(v), json.dumps(s[k_log])))
        if not close(v, s[k_log], tol.get(k_run, 1e-7)):
            differ.append("run %s = %r, log %s = %r" % (k_run, v, k_log, s[k_log]))
    print("report: %d fields compared between the run's summary and the log's" % compared)
    assert compared >= 5, "only %d fields of the run's summary found in the log's report" % compared
    assert not differ, "report differs: " + "; ".join(differ)
