"""wmr-cmd (tools/cmd) end to end over LCM udpm inside a private network
namespace (tests/lcm/netns.py), against responder.py: a stand-in service
that implements the canonical encoding and HMAC-SHA256 itself (Python's
struct, hmac, hashlib; docs/service.md), so the C library and the responder
check each other. Cases: accepted (every command, and RUN_PLAN's CRC);
rejected with the responder's reason (exit 1, reason printed); no answer
(exit 3 after the timeout); a forged MAC (another key, and a captured
command with its pose changed) and a replay detected by the responder;
status. No randomness here beyond the keys (getrandom)."""
import json
import os
import subprocess
import sys
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "lcm"))
from netns import NetNs  # noqa: E402

URL = "udpm://239.255.76.67:7667?ttl=0"
RESPONDER = os.path.join(HERE, "responder.py")


@pytest.fixture(scope="module")
def env(opt, tmp_path_factory):
    for o in ("--cmd", "--types", "--make-plan"):
        if not opt(o):
            pytest.skip("%s not given (tests/svc/CMakeLists.txt passes it)" % o)
    work = tmp_path_factory.mktemp("svc")
    with NetNs("svc") as ns:
        e = Env(ns, str(work), opt("--cmd"), opt("--types"))
        assert e.cmd("keygen", e.key).returncode == 0
        assert e.cmd("keygen", e.other_key).returncode == 0
        subprocess.run([opt("--make-plan"), e.plan], check=True)
        yield e
        e.stop_responder()


class Env:
    def __init__(self, ns, work, cmd_exe, types):
        self.ns, self.work, self.cmd_exe, self.types = ns, work, cmd_exe, types
        self.key = os.path.join(work, "command.key")
        self.other_key = os.path.join(work, "other.key")
        self.plan = os.path.join(work, "paper.plan")
        self.log = os.path.join(work, "responder.jsonl")
        self.proc = None

    def cmd(self, *args, key=None, timeout_s=None):
        argv = [self.cmd_exe, "--lcm-url", URL]
        if key:
            argv += ["--key", key]
        if timeout_s:
            argv += ["--timeout", str(timeout_s)]
        r = subprocess.run(self.ns.cmd(argv + list(args)), capture_output=True, text=True, timeout=30)
        print("$ wmr-cmd %s -> %d\n%s%s" % (" ".join(args), r.returncode, r.stdout, r.stderr))
        return r

    def start_responder(self, *extra):
        self.stop_responder()
        argv = [sys.executable, RESPONDER, "serve", "--types", self.types, "--key", self.key, "--log", self.log,
                "--lcm-url", URL] + list(extra)
        self.proc = subprocess.Popen(self.ns.cmd(argv), stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout.readline().strip() == "ready"

    def stop_responder(self):
        if self.proc is not None:
            self.proc.terminate()
            self.proc.wait(timeout=10)
            self.proc = None

    def publish(self, hex_bytes, *extra):
        argv = [sys.executable, RESPONDER, "publish", "--types", self.types, "--lcm-url", URL, "--hex", hex_bytes]
        subprocess.run(self.ns.cmd(argv + list(extra)), check=True, timeout=30)

    def verdicts(self):
        """The responder's log, one dict per command it received."""
        if not os.path.exists(self.log):
            return []
        with open(self.log) as f:
            return [json.loads(line) for line in f]

    def wait_verdicts(self, n, timeout_s=3.0):
        end = time.monotonic() + timeout_s
        while len(self.verdicts()) < n and time.monotonic() < end:
            time.sleep(0.02)
        return self.verdicts()


def test_every_command_is_accepted_with_the_right_key(env):
    env.start_responder()
    for args in (["goal", "1.5,7,90"], ["pose", "-0.25,0.5,-45"], ["run", env.plan], ["pause"], ["resume"],
                 ["stop"], ["estop"], ["reset"]):
        r = env.cmd(*args, key=env.key)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith("accepted: "), r.stdout
    v = env.verdicts()
    assert [x["kind"] for x in v] == [1, 8, 2, 3, 4, 5, 6, 7]
    assert all(x["accepted"] for x in v), v
    seqs = [x["seq"] for x in v]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs), "seq strictly increasing"
    assert abs(seqs[-1] / 1e6 - time.time()) < 60, "seq is CLOCK_REALTIME in us"
    run = v[2]
    assert run["plan_path"] == os.path.realpath(env.plan)
    with open(env.plan, "rb") as f:
        data = f.read()
    assert run["plan_crc"] == int.from_bytes(data[-4:], "little"), "the plan's stored CRC-32"


def test_goal_pose_is_sent_in_metres_and_radians(env):
    env.start_responder()
    n = len(env.verdicts())
    assert env.cmd("goal", "1.5,7,90", key=env.key).returncode == 0
    sys.path.insert(0, env.types)
    import wmr
    msg = wmr.command_t.decode(bytes.fromhex(env.verdicts()[n]["lcm_hex"]))
    assert list(msg.pose) == pytest.approx([1.5, 7.0, 1.5707963267948966], abs=1e-12)
    assert msg.plan_path == "" and msg.plan_crc == 0


def test_rejected_with_the_responders_reason(env):
    env.start_responder("--reject", "estop=refused in state IDLE: nothing to stop")
    r = env.cmd("estop", key=env.key)
    assert r.returncode == 1
    assert "rejected: estop seq" in r.stdout and "refused in state IDLE: nothing to stop" in r.stdout, r.stdout


def test_no_answer_times_out_with_exit_3(env):
    for mode in ("silent", "wrong-seq"):
        env.start_responder("--mode", mode)
        t0 = time.monotonic()
        r = env.cmd("stop", key=env.key, timeout_s=0.5)
        took = time.monotonic() - t0
        assert r.returncode == 3, (mode, r.stderr)
        assert "no answer" in r.stderr and "WMR_ACK" in r.stderr, r.stderr
        assert 0.5 <= took < 2.0, "%s: waited %.2f s for a 0.5 s timeout" % (mode, took)
    env.stop_responder()
    r = env.cmd("stop", key=env.key)  # nobody listening, the default timeout of 1 s
    assert r.returncode == 3


def test_another_key_is_detected_as_forged(env):
    env.start_responder()
    n = len(env.verdicts())
    r = env.cmd("goal", "1,2,30", key=env.other_key)
    assert r.returncode == 1 and "mac mismatch" in r.stdout, r.stdout
    assert env.verdicts()[n]["reason"] == "mac mismatch"


def test_changed_field_and_replay_are_detected(env):
    env.start_responder()
    n = len(env.verdicts())
    assert env.cmd("goal", "1,2,30", key=env.key).returncode == 0
    captured = env.verdicts()[n]["lcm_hex"]
    env.publish(captured, "--pose", "5,5,0")  # the signed command with another goal
    env.publish(captured)                      # the same command again
    v = env.wait_verdicts(n + 3)[n:]
    assert [x["accepted"] for x in v] == [True, False, False], v
    assert v[1]["reason"] == "mac mismatch"
    assert v[2]["reason"].startswith("replay"), v[2]


def test_run_of_a_corrupted_plan_is_refused_before_sending(env):
    env.start_responder()
    n = len(env.verdicts())
    bad = os.path.join(env.work, "corrupted.plan")
    with open(env.plan, "rb") as f:
        data = bytearray(f.read())
    data[200] ^= 1  # a sample's byte: the stored CRC-32 no longer matches
    with open(bad, "wb") as f:
        f.write(data)
    r = env.cmd("run", bad, key=env.key)
    assert r.returncode == 2
    assert "corrupted.plan" in r.stderr and "crc32" in r.stderr, r.stderr
    time.sleep(0.2)
    assert len(env.verdicts()) == n, "nothing sent"


def test_bad_arguments_and_keys_exit_2_naming_them(env):
    cases = [
        (["goal", "1,2"], "goal: '1,2'"),
        (["goal", "1,2,x"], "goal: '1,2,x'"),
        (["pose", "nan,0,0"], "pose: 'nan,0,0'"),
        (["frob"], "unknown command 'frob'"),
        (["stop", "now"], "stop: expected no operand"),
        (["status", "--x"], "status: '--x'"),
        (["run"], "run: expected one operand"),
        (["run", os.path.join(env.work, "none.plan")], "none.plan"),
        (["run", env.key], "command.key"),
        (["--timeout", "0", "stop"], "--timeout: '0'"),
        (["--bogus", "stop"], "unknown option '--bogus'"),
        (["--key"], "--key: expected a value"),
        (["keygen", env.key], "never overwritten"),
    ]
    for args, needle in cases:
        r = env.cmd(*args, key=env.key)
        assert r.returncode == 2, args
        assert needle in r.stderr, (args, r.stderr)
    os.chmod(env.other_key, 0o640)
    r = env.cmd("stop", key=env.other_key)
    assert r.returncode == 2 and "mode 0640" in r.stderr and env.other_key in r.stderr, r.stderr
    os.chmod(env.other_key, 0o600)
    r = env.cmd("stop", key=os.path.join(env.work, "none.key"))
    assert r.returncode == 2 and "none.key" in r.stderr, r.stderr


def test_status_prints_the_service_message(env):
    env.start_responder()
    assert env.cmd("goal", "1,2,30", key=env.other_key).returncode == 1  # counted as rejected_mac
    r = env.cmd("status", timeout_s=2)
    assert r.returncode == 0, r.stderr
    line = r.stdout.strip()
    assert line.count("\n") == 0 and "state IDLE" in line and "rejected mac 1" in line, line
    assert "last goal seq" in line and "'mac mismatch'" in line, line
    p = subprocess.Popen(env.ns.cmd([env.cmd_exe, "--lcm-url", URL, "status", "--watch"]), stdout=subprocess.PIPE,
                         text=True)
    time.sleep(0.6)
    p.terminate()
    out, _ = p.communicate(timeout=10)
    assert p.returncode == 0
    assert len(out.splitlines()) >= 3, out
    env.stop_responder()
    r = env.cmd("status", timeout_s=0.3)
    assert r.returncode == 3 and "WMR_SERVICE" in r.stderr
