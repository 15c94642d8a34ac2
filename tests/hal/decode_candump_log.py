#!/usr/bin/env python3
"""Decode a candump -l log with tools/wmr.dbc through cantools.

Every data frame must be a message of the DBC with the DBC's length and must
decode; error frames (id with CAN_ERR_FLAG) are counted, not decoded. With
--require-all every message of the DBC must occur at least once.
Usage: decode_candump_log.py DBC LOG [--require-all] [--allow-unknown-ids ID,..]
Exit status 0 when every frame is known, 1 otherwise (the first bad lines are printed).
"""
import re
import sys

import cantools

LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#([0-9A-Fa-f]*)$")


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    require_all = "--require-all" in argv
    allowed = set()
    for a in argv[1:]:
        if a.startswith("--allow-unknown-ids="):
            allowed = {int(x, 16) for x in a.split("=", 1)[1].split(",") if x}
    if len(args) != 2:
        print(__doc__)
        return 2
    db = cantools.database.load_file(args[0])
    seen = {}
    bad = []
    errors = 0
    foreign = 0
    total = 0
    with open(args[1], encoding="ascii") as f:
        for lineno, raw in enumerate(f, 1):
            raw = raw.strip()
            if not raw:
                continue
            total += 1
            m = LINE.match(raw)
            if not m:
                bad.append(f"{args[1]}:{lineno}: not a candump -l line: {raw!r}")
                continue
            can_id = int(m.group(3), 16)
            data = bytes.fromhex(m.group(4))
            if len(m.group(3)) == 8:
                if can_id & 0x20000000:
                    errors += 1
                    continue
                bad.append(f"{args[1]}:{lineno}: extended id 0x{can_id:08X} is not on this bus")
                continue
            if can_id in allowed:
                foreign += 1
                continue
            try:
                msg = db.get_message_by_frame_id(can_id)
            except KeyError:
                bad.append(f"{args[1]}:{lineno}: id 0x{can_id:03X} is not in {args[0]}: {raw}")
                continue
            if len(data) != msg.length:
                bad.append(f"{args[1]}:{lineno}: {msg.name} (0x{can_id:03X}) has {len(data)} bytes, the DBC says {msg.length}")
                continue
            try:
                db.decode_message(can_id, data)
            except Exception as exc:  # cantools raises several kinds
                bad.append(f"{args[1]}:{lineno}: {msg.name} does not decode: {exc}")
                continue
            seen[msg.name] = seen.get(msg.name, 0) + 1
    missing = sorted(m.name for m in db.messages if m.name not in seen)
    for name in sorted(seen):
        print(f"{name:14s} {seen[name]}")
    print(f"frames {total}, decoded {sum(seen.values())}, error frames {errors}, allowed foreign {foreign}, unknown {len(bad)}")
    for b in bad[:20]:
        print(b)
    if require_all and missing:
        print("DBC messages that never occurred: " + ", ".join(missing))
        return 1
    return 0 if not bad and total > 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
