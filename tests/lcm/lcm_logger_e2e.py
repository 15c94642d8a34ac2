#!/usr/bin/env python3
"""End-to-end: a control loop publishes over LCM udpm (inside a private network
namespace), the REAL lcm-logger (/usr/bin/lcm-logger, Debian liblcm-bin)
records, then every message of the log is decoded with the generated Python
types (tools/logtool). Passes when
  - no message is undecodable and every wmr channel is there,
  - each channel's message count and rate match the configured rates
    (loop.log_rate_hz, loop.status_rate_hz) within 1 %,
  - the report computed from the log equals the one the run printed
    (--summary-json of the loop program: every key both have).

  lcm_logger_e2e.py --loop PROGRAM [--loop-args "..."] --source-dir DIR
                    --types DIR [--duration S] [--artefacts DIR]
"""

import argparse
import json
import math
import re
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from netns import NetNs  # noqa: E402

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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--loop", required=True, help="the control-loop program")
    ap.add_argument("--loop-args", default="", help="its arguments (shell words); --lcm URL, "
                    "--duration and --summary-json are added")
    ap.add_argument("--config", help="INI the loop runs with (for the configured rates)")
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--types", required=True, help="generated Python types (build/.../lcmtypes/python)")
    ap.add_argument("--duration", type=float, default=5.0, help="passed as --duration; 0: not passed "
                    "(the loop ends by itself)")
    ap.add_argument("--artefacts", help="keep the log, summaries and plots here")
    ap.add_argument("--summary-map", default="", help="KEY_IN_RUN=KEY_IN_LOG,... when the run's names differ "
                    "(nested keys of the run's JSON joined with '.')")
    ap.add_argument("--tolerance", default="", help="KEY_IN_RUN=ABS,... for values the run prints rounded")
    ap.add_argument("--goal-key", default="", help="key of the run's JSON holding the goal pose [x, y, theta] "
                    "(given to the log tool as --goal)")
    ap.add_argument("--logger-url", default=URL, help="lcm-logger's URL (the same group; e.g. with "
                    "&recv_buf_size=N where the receiver may stall, as in an emulated guest)")
    ap.add_argument("--logger-prefix", default="", help="command words before lcm-logger (e.g. 'nice -n -15' "
                    "where a free-running loop shares few CPUs with it)")
    ap.add_argument("--logger-wait", type=float, default=1.0,
                    help="seconds between starting lcm-logger and the loop (longer under emulation)")
    ap.add_argument("--log-dir", help="where lcm-logger writes while it records (e.g. a tmpfs: in the vcan "
                    "guest a write to the 9p-shared file system can stall it long enough for LCM's receive "
                    "queue to overflow); the log is moved to the artefacts afterwards")
    ap.add_argument("--no-netns", action="store_true",
                    help="stay in this namespace (only inside the vcan guest, where lo is the only network)")
    a = ap.parse_args()

    work = a.artefacts or tempfile.mkdtemp(prefix="wmr_lcm_e2e_")
    os.makedirs(work, exist_ok=True)
    log = os.path.join(work, "run.lcmlog")
    rec_log = os.path.join(a.log_dir, "wmr-e2e-%d.lcmlog" % os.getpid()) if a.log_dir else log
    run_json = os.path.join(work, "run-summary.json")
    log_json = os.path.join(work, "log-summary.json")
    for p in (log, run_json, log_json):
        if os.path.exists(p):
            os.remove(p)
    rates = ini_rates(a.config)
    failures = []

    with NetNs("lcm", enabled=not a.no_netns) as ns:
        logger = subprocess.Popen(ns.cmd(shlex.split(a.logger_prefix) + ["/usr/bin/lcm-logger", "--lcm-url=" + a.logger_url, "-f", rec_log]),
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        time.sleep(a.logger_wait)  # subscribed before the first message
        if logger.poll() is not None:
            print(logger.stdout.read())
            sys.exit("FAIL: lcm-logger exited at start")
        argv = [a.loop] + shlex.split(a.loop_args)
        if a.config:
            argv += ["--config", a.config]
        argv += ["--lcm", URL, "--summary-json", run_json]
        if a.duration > 0:
            argv += ["--duration", "%g" % a.duration]
        print("run:", " ".join(shlex.quote(x) for x in argv))
        t0 = time.monotonic()
        run = subprocess.run(ns.cmd(argv), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                             timeout=(a.duration if a.duration > 0 else 60) * 4 + 60)
        print(run.stdout, end="")
        print("run took %.2f s, exit %d" % (time.monotonic() - t0, run.returncode))
        time.sleep(0.5)  # the last datagrams
        logger.send_signal(signal.SIGINT)
        try:
            out, _ = logger.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            logger.kill()
            out, _ = logger.communicate()
        with open(os.path.join(work, "lcm-logger.out"), "w") as f:
            f.write(out)
        if rec_log != log and os.path.exists(rec_log):
            shutil.move(rec_log, log)
        lines = out.strip().splitlines()
        for line in lines:
            if not line.startswith("Summary:"):
                print("lcm-logger:", line)
        if lines and lines[-1] != "Logger exiting":
            print("lcm-logger:", lines[-1])
    r = flatten(load_json_lenient(run_json)) if os.path.exists(run_json) else {}
    if not r:
        failures.append("the loop program wrote no summary (exit %d)" % run.returncode)
    elif run.returncode != 0:
        print("note: the loop program exited with %d (its run state: %s %s); the log is checked all the same"
              % (run.returncode, r.get("run_state"), r.get("fault")))

    tool = os.path.join(a.source_dir, "tools", "logtool", "wmr-logtool")
    plots = os.path.join(work, "plots")
    goal = []
    if a.goal_key and isinstance(r.get(a.goal_key), list):
        goal = ["--goal", ",".join("%.17g" % v for v in r[a.goal_key])]
    lt = subprocess.run([tool, log, "--types", a.types, "--json", log_json, "--plots", plots] + goal,
                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(lt.stdout, end="")
    if not os.path.exists(log_json):
        sys.exit("FAIL: wmr-logtool wrote no summary (exit %d)" % lt.returncode)
    s = json.load(open(log_json))
    if s.get("reader") != "lcm.EventLog":
        failures.append("log read with %s, not LCM's lcm.EventLog (run tools/bootstrap: PyPI lcm in .venv)"
                        % s.get("reader"))
    if s["undecodable"] != 0:
        failures.append("%d undecodable messages" % s["undecodable"])
    first, last = int(s["first_cycle"]), int(s["cycles"])
    if "cycles" in r and int(r["cycles"]) != last:
        failures.append("the run made %s cycles, the log's last is cycle %d" % (r["cycles"], last))
    divs = {ch: max(1, round(rates["rate_hz"] / (rates["log_rate_hz"] if ch in FAST else rates["status_rate_hz"])))
            for ch in FAST + SLOW}
    print("channel         got  expected  rate_hz  configured")
    for ch in FAST + SLOW:
        want_rate = rates["log_rate_hz"] if ch in FAST else rates["status_rate_hz"]
        got = s["messages"].get(ch, 0)
        exp = expected_count(first, last, divs[ch])
        rate = s["rate_hz"].get(ch, 0.0)
        print("%-14s %5d  %8d  %7.3f  %10.3f" % (ch, got, exp, rate, want_rate))
        if abs(got - exp) > 0.01 * exp:
            failures.append("%s: %d messages, expected %d (within 1 %%)" % (ch, got, exp))
        if got < 11:
            failures.append("%s: only %d messages: the run is too short to check its rate" % (ch, got))
        elif abs(rate - want_rate) > 0.01 * want_rate:
            failures.append("%s: %.3f Hz, configured %.3f Hz (within 1 %%)" % (ch, rate, want_rate))

    mapping = dict(kv.split("=", 1) for kv in a.summary_map.split(",") if kv)
    tol = {k: float(v) for k, v in (kv.split("=", 1) for kv in a.tolerance.split(",") if kv)}
    compared = 0
    for k_run, v in sorted(r.items()):
        k_log = mapping.get(k_run, k_run)
        if k_log not in s:
            continue
        compared += 1
        print("  %-28s run %-24s log %s" % (k_run, json.dumps(v), json.dumps(s[k_log])))
        if not close(v, s[k_log], tol.get(k_run, 1e-7)):
            failures.append("report differs: run %s = %r, log %s = %r" % (k_run, v, k_log, s[k_log]))
    print("report: %d fields compared between the run's summary and the log's" % compared)
    if compared < 5:
        failures.append("only %d fields of the run's summary found in the log's report" % compared)
    for f in failures:
        print("FAIL:", f)
    print("PASS" if not failures else "%d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
