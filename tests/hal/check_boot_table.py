#!/usr/bin/env python3
"""Check docs/can.md's boot table against a candump log, byte for byte.

The SDO requests to node 1 (id 0x601) in the log must be, in order, the
frames of the "frame (node 1)" column of the boot table (docs/can.md,
"Boot"); with --fixed the rows of the fixed-mapping table (section "Drive
description") replace theirs, with --extra the example extra writes (36a..)
follow step 35. A request sent again after the SDO timeout (the same frame
twice in a row) counts once, and is reported. Every request must be answered
by node 1 (0x581, same index and sub-index, not an abort): the replies, in
order, answer the requests in order (not necessarily before the next request
in the log: vcan hands each sender's frames to the receivers through that
CPU's backlog, so candump may list two processes' frames out of their causal
order). Every SDO frame of node 1 must decode with the DBC.
--consumer-ms=N: the log's configuration has master_heartbeat_timeout_ms = N
instead of the default the table shows (the vcan cases relax it in the emulated
guest): row 30's value bytes become 0x007F0000 | N, and that is printed.
--rpdo-ms=N: likewise rpdo_timeout_ms = N (row 34's value, 0x1400:05).
Usage: check_boot_table.py DBC DOC LOG [--fixed] [--extra] [--consumer-ms=N] [--rpdo-ms=N]
Exit status 0 when the log matches, 1 otherwise (the differences are printed).
"""
import re
import sys

import cantools

LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3})#([0-9A-Fa-f]*)$")
FRAME = re.compile(r"`(60[0-9A-F]#[0-9A-F]{16})`")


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
        raise SystemExit(f"check_boot_table: no table with header {header_start!r}")
    return out


def frame_of(cells):
    m = FRAME.search(cells[-1])
    return m.group(1) if m else None


def expected(doc, fixed, extra):
    sec = sections(doc)
    boot = [k for k in sec if k.startswith("Boot")]
    desc = [k for k in sec if k.startswith("Drive description")]
    if not boot or not desc:
        raise SystemExit("check_boot_table: sections 'Boot' and 'Drive description' not found")
    main = [(c[0], frame_of(c)) for c in rows(sec[boot[0]], "| # | object | value | why | frame (node 1) |")]
    repl = {c[0]: frame_of(c) for c in rows(sec[desc[0]], "| # | instead of | read | must be | frame (node 1) |")}
    ext = [frame_of(c) for c in rows(sec[desc[0]], "| # | object | frame (node 1) |")]
    out = []
    for step, frame in main:
        if fixed and step in repl:
            frame = repl[step]
        if frame is not None:
            out.append((step, frame))
        if extra and step == "35":
            out.extend((f"36{chr(ord('a') + i)}", f) for i, f in enumerate(ext))
    if len(out) < 30:
        raise SystemExit(f"check_boot_table: only {len(out)} frames in the tables of {doc[:0]}docs")
    return out


def substitute(want, head, size, value, key):
    """The rows whose request starts with head (command, index, sub) carry
    value (size bytes) instead of the documented default; printed."""
    for i, (step, frame) in enumerate(want):
        if frame[4:12] == head:
            new = frame[:12] + value.to_bytes(size, "little").hex().upper().ljust(8, "0")
            print(f"row {step}: {frame} -> {new} ({key} = {value & 0xFFFF})")
            want[i] = (step, new)


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    if len(args) != 3:
        print(__doc__)
        return 2
    db = cantools.database.load_file(args[0])
    with open(args[1], encoding="utf-8") as f:
        want = expected(f.read(), "--fixed" in argv, "--extra" in argv)
    relaxed = {"--consumer-ms=": ("23161001", 4, 0x007F0000, "master_heartbeat_timeout_ms"),
               "--rpdo-ms=": ("2B001405", 2, 0, "rpdo_timeout_ms")}
    for a in argv[1:]:
        for opt, (head, size, base, key) in relaxed.items():
            if a.startswith(opt):
                substitute(want, head, size, base | int(a.split("=", 1)[1]), key)
    got, bad, retries, replies, last_reply = [], [], 0, [], b""
    with open(args[2], encoding="ascii") as f:
        for lineno, raw in enumerate(f, 1):
            m = LINE.match(raw.strip())
            if not m or int(m.group(3), 16) not in (0x601, 0x581):
                continue
            can_id, data = int(m.group(3), 16), bytes.fromhex(m.group(4))
            text = f"{can_id:03X}#{m.group(4).upper()}"
            try:
                dec = db.decode_message(can_id, data)
            except Exception as exc:  # cantools raises several kinds
                bad.append(f"{args[2]}:{lineno}: {text} does not decode with {args[0]}: {exc}")
                continue
            if can_id == 0x601:
                if got and got[-1] == text:
                    retries += 1  # sent again after the SDO timeout
                    continue
                got.append(text)
                print(f"{len(got):3d} {text}  {dec}")
            else:
                if data[0] == 0x80:
                    bad.append(f"{args[2]}:{lineno}: {text} is an abort ({dec})")
                if not replies or last_reply != data:  # a retry's second reply counts once
                    replies.append(data[1:4])
                last_reply = data
    asked = [bytes.fromhex(g[4:])[1:4] for g in got]
    if replies != asked:
        first = next((i for i, (a, r) in enumerate(zip(asked, replies)) if a != r), min(len(asked), len(replies)))
        bad.append(f"node 1's replies do not answer its requests from request {first + 1} on "
                   f"({len(replies)} replies, {len(asked)} requests)")
    for i in range(max(len(want), len(got))):
        w = want[i] if i < len(want) else ("-", "(nothing)")
        g = got[i] if i < len(got) else "(nothing)"
        if w[1] != g:
            bad.append(f"request {i + 1}: docs row {w[0]} says {w[1]}, the log has {g}")
    print(f"requests {len(got)}, documented {len(want)}, replies {len(replies)}, retries {retries}, "
          f"differences {len(bad)}")
    for b in bad[:20]:
        print(b)
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
