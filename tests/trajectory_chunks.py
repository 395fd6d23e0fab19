#!/usr/bin/env python3
"""Walks a trajectory.crumble by docs/trajectory-format.md alone (an
independent reader of the layout) checking both CRC-32s of every chunk, and
prints the bytes per particle of its keyframes and delta frames:
python3 trajectory_chunks.py FILE [KEYFRAME_INTERVAL]"""
import struct
import sys
import zlib

b = open(sys.argv[1], "rb").read()
assert b[:8] == b"CRMBTRJ\n", "no signature"
interval = int(sys.argv[2]) if len(sys.argv) > 2 else 16  # the header's keyframe_interval
pos, key, delta, last_tag, last_frame, boundaries = 8, [], [], None, None, 0
while pos + 32 <= len(b):
    tag, ordinal, stored, raw, payload_crc, header_crc = struct.unpack_from("<4sIQQII", b, pos)
    assert zlib.crc32(b[pos:pos + 28]) == header_crc, f"chunk header at byte {pos}"
    assert zlib.crc32(b[pos + 32:pos + 32 + stored]) == payload_crc, f"payload at byte {pos}"
    if tag == b"FRAM":
        n = struct.unpack_from("<Q", b, pos + 32 + 16)[0]
        if n:
            (key if ordinal % interval == 0 else delta).append((32 + stored) / n)
    if tag == b"BNDY":
        assert last_tag == b"FRAM" and ordinal == last_frame, f"BNDY at byte {pos} follows no frame"
        walls, nodes, triangles = struct.unpack_from("<QQQ", b, pos + 32)
        assert raw == 8 * (12 * walls + 3 * nodes) + 12 * triangles, f"BNDY size at byte {pos}"
        boundaries += 1
    if tag == b"INDX":
        break
    if tag == b"FRAM":
        last_frame = ordinal
    last_tag = tag
    pos += 32 + stored
mean = lambda v: sum(v) / len(v) if v else float("nan")
print(f"keyframes {len(key)}: {mean(key):.2f} B/particle; delta frames {len(delta)}: {mean(delta):.2f} B/particle; "
      f"boundary chunks {boundaries}")
