"""tools/python/wmr_tools.py: the plan reader on a plan written by wmr-plan and
on damaged copies of it, the layout against firmware/include/wmr/plan.h, the
candump -L parser on a small log, CAN_RAW frames, the LCM log reader and the
process helpers.

  python3 -m pytest tests/python/test_wmr_tools.py --plan-tool PATH/wmr-plan
"""
import json
import math
import os
import re
import signal
import struct
import sys
import zlib

import pytest

import wmr_tools as wt

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def planned(ctx):
    """(path, the planner's JSON summary) of a plan of the paper's path with the time-optimal profile."""
    if not (ctx.plan_tool and os.access(ctx.plan_tool, os.X_OK)):
        pytest.fail("--plan-tool %r is not an executable (build wmr-plan)" % ctx.plan_tool)
    out = os.path.join(ctx.work, "plan.bin")
    summary = os.path.join(ctx.work, "plan.json")
    planner = wt.start([ctx.plan_tool, "--config", os.path.join(ctx.config_dir, "default.ini"), "--start", "0,0,0",
                        "--goal", "1.5,7,90", "--ramp", "0.5", "--duration", "3.6", "--out", out, "--json", summary],
                       os.path.join(ctx.work, "plan.out"))
    assert wt.wait(planner, 60) == 0, "wmr-plan failed: %s" % os.path.join(ctx.work, "plan.out")
    with open(summary) as f:
        return out, json.load(f)


def plan_h_define(name):
    with open(os.path.join(ROOT, "firmware/include/wmr/plan.h")) as f:
        m = re.search(r"#define %s +(\S+)" % name, f.read())
    assert m, "plan.h defines no %s" % name
    return m.group(1)


def test_layout_matches_plan_h():
    assert int(plan_h_define("WMR_PLAN_HEADER_DOUBLES").rstrip("u")) == \
        sum(1 for _, code in wt.PLAN_HEADER_FIELDS if code == "d")
    assert wt.PLAN_HEADER.size == 8 + 4 + 4 + 8 + 4 + 4 + 8 * 15 == 152
    assert int(plan_h_define("WMR_PLAN_SAMPLE_DOUBLES").rstrip("u")) == len(wt.PLAN_SAMPLE_FIELDS)
    assert wt.PLAN_SAMPLE.size == 208
    assert int(plan_h_define("WMR_PLAN_VERSION").rstrip("u")) == wt.PLAN_VERSION
    assert plan_h_define("WMR_PLAN_MAGIC") == '"WMRPLAN\\x1a"' and wt.PLAN_MAGIC == b"WMRPLAN\x1a"


def test_real_plan(planned):
    path, js = planned
    p = wt.read_plan(path)
    h = p.header
    assert os.path.getsize(path) == wt.plan_file_size(js["samples"])
    assert (h.version, h.sample_count, "0x%016x" % h.model_hash) == (2, js["samples"], js["model_hash"])
    assert p.has_optimal and js["has_optimal"]
    for field in ("ds_m", "duration_nominal_s", "eta_paper", "eta_exact", "duration_optimal_s", "tau_max_nm",
                  "tau_min_nm"):
        assert getattr(h, field) == pytest.approx(js[field], rel=1e-9), field
    assert h.length_m == pytest.approx(js["path_length_m"], rel=1e-9)
    start = (h.start_x_m, h.start_y_m, math.degrees(h.start_theta_rad))
    goal = (h.goal_x_m, h.goal_y_m, math.degrees(h.goal_theta_rad))
    assert start == pytest.approx(tuple(js["start"])) and goal == pytest.approx(tuple(js["goal"]))


def test_real_plan_samples(planned):
    p = wt.read_plan(planned[0])
    h = p.header
    s = p.column("s_m")
    assert len(s) == h.sample_count
    assert s[-1] == pytest.approx(h.length_m, rel=1e-9) and s[1] == pytest.approx(h.ds_m, rel=1e-9)
    assert p.column("t_nominal_s")[-1] == pytest.approx(h.duration_nominal_s, rel=1e-6)
    assert (p.column("x_m")[-1], p.column("y_m")[-1]) == pytest.approx((h.goal_x_m, h.goal_y_m), abs=1e-9)
    assert max(p.column("sdot_opt_m_s")) > 0.0


def damaged(path, at, data):
    """The plan's bytes with data written at offset at."""
    with open(path, "rb") as f:
        b = bytearray(f.read())
    b[at:at + len(data)] = data
    return bytes(b)


def with_crc(b):
    """b with its CRC-32 recomputed: the damage passes the CRC and meets the field check."""
    return b[:-4] + struct.pack("<I", zlib.crc32(b[:-4]))


def test_flipped_byte_is_a_crc_mismatch(planned):
    path = planned[0]
    with open(path, "rb") as f:
        good = f.read()
    b = bytearray(good)
    b[wt.PLAN_HEADER.size + 100] ^= 0x01
    stored = struct.unpack("<I", good[-4:])[0]
    computed = zlib.crc32(bytes(b[:-4]))
    with pytest.raises(wt.PlanError, match=r"^damaged\.bin: CRC mismatch: stored 0x%08x, computed 0x%08x$"
                       % (stored, computed)):
        wt.parse_plan(bytes(b), "damaged.bin")


def test_wrong_version(planned):
    b = with_crc(damaged(planned[0], 8, struct.pack("<I", 1)))
    with pytest.raises(wt.PlanError, match=r"^v1\.bin: version 1 not supported: expected 2$"):
        wt.parse_plan(b, "v1.bin")


def test_bad_magic(planned):
    with pytest.raises(wt.PlanError, match=r"bad magic 574d52504c414e00"):
        wt.parse_plan(damaged(planned[0], 7, b"\0"), "m.bin")


@pytest.mark.parametrize("keep", [0, 100, 152, 1000, -1])
def test_truncated(planned, keep, tmp_path):
    with open(planned[0], "rb") as f:
        b = f.read()
    short = tmp_path / "short.bin"
    short.write_bytes(b[:keep] if keep >= 0 else b[:-1])
    n = len(short.read_bytes())
    with pytest.raises(wt.PlanError, match=r"^%s: truncated at byte %d: " % (re.escape(str(short)), n)):
        wt.read_plan(str(short))


def test_trailing_bytes(planned):
    with open(planned[0], "rb") as f:
        b = f.read()
    with pytest.raises(wt.PlanError, match=r"^p: 3 trailing bytes"):
        wt.parse_plan(b + b"abc", "p")


CANDUMP = """\
(1700000000.002000) vcan0 080#
(1700000000.001000) vcan0 181#270000000000
(1700000000.002000) vcan0 201#0F00E803
(1700000000.003000) vcan0 1ABCDEF0#CAFE
(1700000000.004000) vcan0 123#R
(1700000000.005000) vcan0 123##1DEAD
not a frame
"""


def test_candump(tmp_path):
    log = tmp_path / "candump.log"
    log.write_text(CANDUMP)
    frames = wt.parse_candump(str(log))
    assert frames == [(1700000000.001, 0x181, bytes.fromhex("270000000000")), (1700000000.002, 0x080, b""),
                      (1700000000.002, 0x201, bytes.fromhex("0F00E803")),
                      (1700000000.003, 0x1ABCDEF0 | wt.CAN_EFF_FLAG, b"\xca\xfe")]
    assert frames[0].can_id == 0x181 and frames[0].t_s == 1700000000.001


def test_can_raw_frame():
    raw = wt.pack_can_frame(0x6F0, b"\x0f\x01")
    assert len(raw) == 16 and raw[4] == 2
    assert wt.unpack_can_frame(raw) == (0x6F0, b"\x0f\x01")


def lcm_event(num, channel, data):
    ch = channel.encode()
    return wt.LCM_EVENT_HEADER.pack(wt.LCM_SYNC, num, 1000 + num, len(ch), len(data)) + ch + data


def test_lcm_log(tmp_path):
    log = tmp_path / "x.lcmlog"
    whole = lcm_event(0, "WMR_STATE", b"abc") + lcm_event(1, "WMR_STATS", b"")
    log.write_bytes(whole + lcm_event(2, "WMR_STATE", b"12345")[:-2])  # a writer killed mid-event
    ev = list(wt.read_lcm_log(str(log)))
    assert [(e.channel, e.utime, e.data) for e in ev] == [("WMR_STATE", 1000, b"abc"), ("WMR_STATS", 1001, b"")]
    assert ev[-1].end == len(whole)
    log.write_bytes(whole + b"\0" * 40)
    with pytest.raises(wt.LcmLogError, match=r"x\.lcmlog: no event sync word at byte %d" % len(whole)):
        list(wt.read_lcm_log(str(log)))


def test_processes(tmp_path):
    out = tmp_path / "out.txt"
    p = wt.start([sys.executable, "-c", "import sys; print('to out'); print('to err', file=sys.stderr)"], str(out))
    assert wt.wait(p, 30) == 0
    assert out.read_text() == "to out\nto err\n"
    ignore = "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); print('up', flush=True); time.sleep(60)"
    p = wt.start([sys.executable, "-c", ignore], str(out), str(tmp_path / "err.txt"))
    for _ in range(300):  # SIGTERM ignored from here on
        if out.read_text() == "up\n":
            break
        assert wt.wait(p, 0.1) is None
    assert wt.stop(p, signal.SIGTERM, 0.5) == -signal.SIGKILL
    assert wt.stop(p) == -signal.SIGKILL and wt.stop(None) is None
    p = wt.start([sys.executable, "-c", "import time; time.sleep(60)"])
    assert wt.stop(p, signal.SIGTERM, 30) == -signal.SIGTERM
