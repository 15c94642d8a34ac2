"""The project's Python tools and tests share these readers and helpers (one
place for each fact, docs/architecture.md):

  plan files       read_plan / parse_plan: the layout of docs/plan-format.md,
                   with its magic, version, length and CRC-32 checked
  processes        start / wait / stop: a program with its output in a file,
                   stopped by a signal and then SIGKILL after a bound
  CAN              parse_candump: the `(ts) iface ID#DATA` lines of candump -L;
                   pack_can_frame / unpack_can_frame: struct can_frame of CAN_RAW
  LCM logs         read_lcm_log: the events of an LCM event log
  judgements       Findings: the lines of a judge of a log, each printed with
                   whether it holds (tests/hal's judges, under pytest)

Standard library only: it runs on the robot computer (installed beside
wmr-logtool's logtool.py in /usr/lib/wmr, docs/deploy.md) and in the vcan
guest.
"""
import collections
import os
import re
import signal
import struct
import subprocess
import zlib

# ---- plan files (docs/plan-format.md; firmware/include/wmr/plan.h is the definition) ----

PLAN_MAGIC = b"WMRPLAN\x1a"
PLAN_VERSION = 2
PLAN_FLAG_HAS_OPTIMAL = 0x1
PLAN_MIN_SAMPLES = 2
PLAN_MAX_SAMPLES = 2000000
# Header fields in file order with their struct codes: the only copy of the
# layout here (little-endian, no padding). plan.h's WMR_PLAN_HEADER_BYTES is
# 8 + 4 + 4 + 8 + 4 + 4 + 8 x 15 = 152; tests/python/test_wmr_tools.py checks
# these against plan.h and a plan written by wmr-plan.
PLAN_HEADER_FIELDS = (
    ("magic", "8s"), ("version", "I"), ("flags", "I"), ("model_hash", "Q"), ("sample_count", "I"),
    ("reserved", "I"), ("ds_m", "d"), ("length_m", "d"), ("duration_nominal_s", "d"), ("eta_paper", "d"),
    ("eta_exact", "d"), ("duration_optimal_s", "d"), ("tau_max_nm", "d"), ("tau_min_nm", "d"),
    ("start_x_m", "d"), ("start_y_m", "d"), ("start_theta_rad", "d"),
    ("goal_x_m", "d"), ("goal_y_m", "d"), ("goal_theta_rad", "d"), ("contact_decel_1_s", "d"),
)
# The 26 doubles of a sample, in file order (wheel 0, then wheel 1).
PLAN_SAMPLE_FIELDS = (
    "s_m", "x_m", "y_m", "theta_rad", "dx_ds", "dy_ds", "dtheta_ds_1_m", "d2x_ds2_1_m", "d2y_ds2_1_m",
    "d2theta_ds2_1_m2", "t_nominal_s", "sdot_nominal_m_s", "sddot_nominal_m_s2", "sdot_opt_m_s",
    "a_nm_s2_m_0", "a_nm_s2_m_1", "b_nm_s2_m2_0", "b_nm_s2_m2_1", "c_nm_s_m_0", "c_nm_s_m_1",
    "d_nm_0", "d_nm_1", "contact_rate_nominal", "contact_rate_optimal", "limit_nominal", "limit_optimal",
)
PLAN_HEADER = struct.Struct("<" + "".join(code for _, code in PLAN_HEADER_FIELDS))
PLAN_SAMPLE = struct.Struct("<%dd" % len(PLAN_SAMPLE_FIELDS))
PLAN_CRC = struct.Struct("<I")

PlanHeader = collections.namedtuple("PlanHeader", [name for name, _ in PLAN_HEADER_FIELDS])


class PlanError(ValueError):
    """A plan file that is not one of docs/plan-format.md; the message names
    the file and what is wrong."""


def plan_file_size(sample_count):
    """Bytes of a plan of sample_count samples (wmr_plan_file_size)."""
    return PLAN_HEADER.size + PLAN_SAMPLE.size * sample_count + PLAN_CRC.size


class Plan:
    """A checked plan: header (PlanHeader), the raw bytes, and the samples."""

    def __init__(self, name, header, data):
        self.name = name
        self.header = header
        self.data = data

    @property
    def has_optimal(self):
        return bool(self.header.flags & PLAN_FLAG_HAS_OPTIMAL)

    def sample_bytes(self):
        """The samples' bytes (sample_count x 26 little-endian doubles)."""
        return memoryview(self.data)[PLAN_HEADER.size:PLAN_HEADER.size + PLAN_SAMPLE.size * self.header.sample_count]

    def column(self, field):
        """One sample field (a PLAN_SAMPLE_FIELDS name) over every sample, as a list."""
        k = PLAN_SAMPLE_FIELDS.index(field)
        return [s[k] for s in PLAN_SAMPLE.iter_unpack(self.sample_bytes())]


def _check_header(name, data):
    """Checks 1-6 of docs/plan-format.md's validation order; returns the header."""
    if len(data) < PLAN_HEADER.size:
        raise PlanError("%s: truncated at byte %d: the header needs %d bytes" % (name, len(data), PLAN_HEADER.size))
    h = PlanHeader._make(PLAN_HEADER.unpack_from(data))
    if h.magic != PLAN_MAGIC:
        raise PlanError("%s: bad magic %s: expected %s" % (name, h.magic.hex(), PLAN_MAGIC.hex()))
    if h.version != PLAN_VERSION:
        raise PlanError("%s: version %d not supported: expected %d" % (name, h.version, PLAN_VERSION))
    if h.flags & ~PLAN_FLAG_HAS_OPTIMAL or h.reserved:
        raise PlanError("%s: flags 0x%x, reserved %d: unknown bits" % (name, h.flags, h.reserved))
    if not PLAN_MIN_SAMPLES <= h.sample_count <= PLAN_MAX_SAMPLES:
        raise PlanError("%s: sample_count %d outside [%d, %d]"
                        % (name, h.sample_count, PLAN_MIN_SAMPLES, PLAN_MAX_SAMPLES))
    want = plan_file_size(h.sample_count)
    if len(data) < want:
        raise PlanError("%s: truncated at byte %d: expected %d bytes for sample_count %d"
                        % (name, len(data), want, h.sample_count))
    if len(data) > want:
        raise PlanError("%s: %d trailing bytes after the %d of sample_count %d"
                        % (name, len(data) - want, want, h.sample_count))
    return h


def parse_plan(data, name="<plan>"):
    """A Plan from the bytes of a plan file; PlanError (naming `name`) when the
    magic, version, flags, sample count, length or CRC-32 is wrong. The value
    rules of the format (finite numbers, ...) are the C parser's and are not
    checked here."""
    h = _check_header(name, data)
    end = len(data) - PLAN_CRC.size
    stored = PLAN_CRC.unpack_from(data, end)[0]
    computed = zlib.crc32(memoryview(data)[:end])
    if stored != computed:
        raise PlanError("%s: CRC mismatch: stored 0x%08x, computed 0x%08x" % (name, stored, computed))
    return Plan(name, h, bytes(data))


def read_plan(path):
    """parse_plan() of a file, the path as its name."""
    with open(path, "rb") as f:
        return parse_plan(f.read(), path)


# ---- processes ----

def start(argv, out_path=None, err_path=None, **popen_kw):
    """Starts argv with stdin from /dev/null, stdout into out_path (None:
    /dev/null) and stderr into err_path (None: with stdout). The files are the
    child's; the caller only keeps the Popen. OSError when it cannot start."""
    out = open(out_path, "w") if out_path else subprocess.DEVNULL
    try:
        err = open(err_path, "w") if err_path else subprocess.STDOUT
        try:
            return subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out, stderr=err, **popen_kw)
        finally:
            if err_path:
                err.close()
    finally:
        if out_path:
            out.close()


def wait(proc, timeout_s):
    """proc's exit status once it ended, or None when it is still running after timeout_s."""
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return None


def stop(proc, sig=signal.SIGTERM, wait_s=10.0):
    """Sends sig to a running proc, waits up to wait_s, then SIGKILL. Returns
    the exit status (-SIGKILL when it had to be killed); None for no proc."""
    if proc is None or proc.poll() is not None:
        return proc.returncode if proc else None
    proc.send_signal(sig)
    rc = wait(proc, wait_s)
    if rc is None:
        proc.kill()
        rc = proc.wait()
    return rc


# ---- CAN: candump -L logs and CAN_RAW frames ----

# SocketCAN's flag of a 29-bit identifier (linux/can.h CAN_EFF_FLAG)
CAN_EFF_FLAG = 0x80000000
# `(1700000000.123456) vcan0 181#2700...`: 3 hex digits a standard id, 8 an extended one
CANDUMP_LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#([0-9A-Fa-f]*)$")
CanFrame = collections.namedtuple("CanFrame", "t_s can_id data")
CAN_RAW_FRAME = struct.Struct("=IB3x8s")  # struct can_frame: id, dlc, pad, data


def parse_candump_line(line):
    """A CanFrame of one candump -L line (extended ids carry CAN_EFF_FLAG), or
    None for any other line (remote, CAN FD and error frames among them)."""
    m = CANDUMP_LINE.match(line.strip())
    if not m:
        return None
    can_id = int(m.group(3), 16) | (CAN_EFF_FLAG if len(m.group(3)) == 8 else 0)
    return CanFrame(float(m.group(1)), can_id, bytes.fromhex(m.group(4)))


def parse_candump(path):
    """The data frames of a candump -L log as CanFrame(t_s, can_id, data), in
    time order. candump's socket may queue two senders' frames out of their
    timestamp order (two CPUs): the timestamps are the order, equal ones keep
    the log's."""
    with open(path) as f:
        frames = [fr for fr in map(parse_candump_line, f) if fr is not None]
    frames.sort(key=lambda fr: fr.t_s)
    return frames


def pack_can_frame(can_id, data):
    """The bytes of a CAN_RAW write of can_id (with CAN_EFF_FLAG for 29 bits) and up to 8 data bytes."""
    return CAN_RAW_FRAME.pack(can_id, len(data), bytes(data).ljust(8, b"\0"))


def unpack_can_frame(raw):
    """(can_id, data) of a CAN_RAW read (CAN_RAW_FRAME.size bytes)."""
    can_id, dlc, data = CAN_RAW_FRAME.unpack(raw)
    return can_id, data[:dlc]


# ---- LCM event logs ----

LCM_SYNC = 0xEDA1DA01
LCM_EVENT_HEADER = struct.Struct(">IqqII")  # sync, event number, utime, channel length, data length
LcmEvent = collections.namedtuple("LcmEvent", "offset end eventnum utime channel data")


class LcmLogError(ValueError):
    """An LCM log that is not one; the message names the file and the byte."""


def read_lcm_log(path):
    """The events of an LCM event log (big-endian headers), each with its byte
    offset and end. Stops before a truncated last event (a writer killed
    mid-write): the last event's end is then short of the file's size.
    LcmLogError on a wrong sync word."""
    with open(path, "rb") as f:
        buf = f.read()
    off = 0
    while off + LCM_EVENT_HEADER.size <= len(buf):
        sync, num, utime, clen, dlen = LCM_EVENT_HEADER.unpack_from(buf, off)
        if sync != LCM_SYNC:
            raise LcmLogError("%s: no event sync word at byte %d" % (path, off))
        start_ch = off + LCM_EVENT_HEADER.size
        end = start_ch + clen + dlen
        if end > len(buf):
            return
        channel = buf[start_ch:start_ch + clen].decode("utf-8", "replace")
        yield LcmEvent(off, end, num, utime, channel, buf[start_ch + clen:end])
        off = end


# ---- judgements of logs (tests/hal/can_*.py; their pytest files assert the parts) ----

class Findings(list):
    """The lines of one part of a judgement, in order, as (holds, line); each line is printed when added
    (the log of a vcan case under pytest -s, fault-campaign's judge.txt), a failing one with FAIL in it."""

    def add(self, holds, line):
        print(line)
        self.append((bool(holds), line))
        return bool(holds)

    def holds(self):
        return all(h for h, _ in self)

    def failures(self):
        return [line for h, line in self if not h]
