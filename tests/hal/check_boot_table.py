"""docs/can.md's boot table against a candump log, byte for byte: the functions
tests/hal/test_boot_table.py (pytest) calls.

The SDO requests to node 1 (id 0x601) in the log must be, in order, the
frames of the "frame (node 1)" column of the boot table (docs/can.md,
"Boot"); with fixed the rows of the fixed-mapping table (section "Drive
description") replace theirs, with extra the example extra writes (36a..)
follow step 35. A request sent again after the SDO timeout (the same frame
twice in a row) counts once, and is reported. Every request must be answered
by node 1 (0x581, same index and sub-index, not an abort): the replies, in
order, answer the requests in order (not necessarily before the next request
in the log: vcan hands each sender's frames to the receivers through that
CPU's backlog, so candump may list two processes' frames out of their causal
order). Every SDO frame of node 1 must decode with the DBC.
consumer_ms=N: the log's configuration has master_heartbeat_timeout_ms = N
instead of the default the table shows (the vcan cases relax it in the emulated
guest): row 30's value bytes become 0x007F0000 | N. rpdo_ms=N: likewise
rpdo_timeout_ms = N (row 34's value, 0x1400:05).
"""
import re

LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3})#([0-9A-Fa-f]*)$")
FRAME = re.compile(r"`(60[0-9A-F]#[0-9A-F]{16})`")
BOOT_HEADER = "| # | object | value | why | frame (node 1) |"
FIXED_HEADER = "| # | instead of | read | must be | frame (node 1) |"
EXTRA_HEADER = "| # | object | frame (node 1) |"
# the configuration keys a log may have instead of the table's defaults:
# (request head: command, index, sub), value size, value bits besides the key's
RELAXED = {"master_heartbeat_timeout_ms": ("23161001", 4, 0x007F0000),
           "rpdo_timeout_ms": ("2B001405", 2, 0)}


def sections(doc):
    """heading -> its lines, for the level-3 headings of the doc."""
    out, name = {}, None
    for line in doc.splitlines():
        if line.startswith("### "):
            name = line[4:].strip()
            out[name] = []
        elif name is not None:
            out[name].append(line)
    return out


def rows(lines, header_start):
    """The rows (cells) of the first table whose header starts with header_start."""
    found, out = False, []
    for line in lines:
        if not found:
            found = line.startswith(header_start)
            continue
        if not line.startswith("|"):
            if out:
                break
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if set(cells[0]) <= set("-"):
            continue
        out.append(cells)
    if not found:
        raise ValueError(f"no table with header {header_start!r}")
    return out


def frame_of(cells):
    m = FRAME.search(cells[-1])
    return m.group(1) if m else None


def tables(doc):
    """The boot table's (step, frame), the fixed-mapping rows {step: frame} and the extra writes' frames."""
    sec = sections(doc)
    boot = [k for k in sec if k.startswith("Boot")]
    desc = [k for k in sec if k.startswith("Drive description")]
    if not boot or not desc:
        raise ValueError("sections 'Boot' and 'Drive description' not found")
    main = [(c[0], frame_of(c)) for c in rows(sec[boot[0]], BOOT_HEADER)]
    repl = {c[0]: frame_of(c) for c in rows(sec[desc[0]], FIXED_HEADER)}
    ext = [frame_of(c) for c in rows(sec[desc[0]], EXTRA_HEADER)]
    return main, repl, ext


def expected(doc, fixed, extra):
    """[(step, frame)]: node 1's requests in order, as the doc's tables say."""
    main, repl, ext = tables(doc)
    out = []
    for step, frame in main:
        if fixed and step in repl:
            frame = repl[step]
        if frame is not None:
            out.append((step, frame))
        if extra and step == "35":
            out.extend((f"36{chr(ord('a') + i)}", f) for i, f in enumerate(ext))
    if len(out) < 30:
        raise ValueError(f"only {len(out)} frames in the tables of the doc")
    return out


def relax(want, key, ms):
    """The rows whose request is that of the configuration key carry ms instead of the
    documented default; returns the notes 'row N: old -> new (key = ms)'."""
    head, size, base = RELAXED[key]
    notes = []
    for i, (step, frame) in enumerate(want):
        if frame[4:12] == head:
            new = frame[:12] + (base | ms).to_bytes(size, "little").hex().upper().ljust(8, "0")
            notes.append(f"row {step}: {frame} -> {new} ({key} = {ms})")
            want[i] = (step, new)
    return notes


class Log:
    """Node 1's SDO frames of a candump log: requests (text, decoded) with retries counted once,
    the replies' (index, sub) bytes in order, and the frames that fail (not decoded, aborts)."""

    def __init__(self, db, path):
        self.requests, self.bad, self.retries, self.replies = [], [], 0, []
        last_reply = b""
        with open(path, encoding="ascii") as f:
            for lineno, raw in enumerate(f, 1):
                m = LINE.match(raw.strip())
                if not m or int(m.group(3), 16) not in (0x601, 0x581):
                    continue
                can_id, data = int(m.group(3), 16), bytes.fromhex(m.group(4))
                text = f"{can_id:03X}#{m.group(4).upper()}"
                try:
                    dec = db.decode_message(can_id, data)
                except Exception as exc:  # cantools raises several kinds
                    self.bad.append(f"{path}:{lineno}: {text} does not decode with the DBC: {exc}")
                    continue
                if can_id == 0x601:
                    if self.requests and self.requests[-1][0] == text:
                        self.retries += 1  # sent again after the SDO timeout
                        continue
                    self.requests.append((text, dec))
                else:
                    if data[0] == 0x80:
                        self.bad.append(f"{path}:{lineno}: {text} is an abort ({dec})")
                    if not self.replies or last_reply != data:  # a retry's second reply counts once
                        self.replies.append(data[1:4])
                    last_reply = data

    def frames(self):
        return [t for t, _ in self.requests]

    def unanswered(self):
        """None when the replies answer the requests in order, else what differs."""
        asked = [bytes.fromhex(g[4:])[1:4] for g in self.frames()]
        if self.replies == asked:
            return None
        first = next((i for i, (a, r) in enumerate(zip(asked, self.replies)) if a != r),
                     min(len(asked), len(self.replies)))
        return (f"node 1's replies do not answer its requests from request {first + 1} on "
                f"({len(self.replies)} replies, {len(asked)} requests)")


def difference(want, got, i):
    """None when request i (0-based) is the documented one, else the sentence that says how not."""
    w = want[i] if i < len(want) else ("-", "(nothing)")
    g = got[i] if i < len(got) else "(nothing)"
    return None if w[1] == g else f"request {i + 1}: docs row {w[0]} says {w[1]}, the log has {g}"


def differences(want, got):
    return [d for d in (difference(want, got, i) for i in range(max(len(want), len(got)))) if d]
