#!/usr/bin/env python3
"""Writes the seed corpus of the `igtl` fuzz target (tests/fuzz/corpus/igtl/).

Independent of the C++ codec: packs OpenIGTLink messages from the protocol
documents (openigtlink/OpenIGTLink Documents/Protocol/header.md, transform.md,
trackingdata.md, status.md): a 58-byte big-endian header with the ECMA-182
CRC-64 of the body, header version 1 bodies, and version 2 bodies (extended
header, content, metadata header, metadata). Each file is one input of the
fuzzer: one message, or a few concatenated as a TCP stream carries them.

    usage: tests/fuzz/igtl_corpus.py [output directory]
"""
import math
import os
import struct
import sys

_POLY = 0x42F0E1EBA9EA3693
_MASK = (1 << 64) - 1


def crc64(data: bytes) -> int:
    """CRC-64/ECMA-182: initial 0, no reflection, no final xor."""
    crc = 0
    for byte in data:
        crc ^= byte << 56
        for _ in range(8):
            crc = ((crc << 1) ^ _POLY) & _MASK if crc & (1 << 63) else (crc << 1) & _MASK
    return crc


def padded(text: str, size: int) -> bytes:
    raw = text.encode("ascii")
    assert len(raw) <= size, text
    return raw + b"\0" * (size - len(raw))


def message(kind: str, device: str, content: bytes, version: int = 1, stamp: float = 0.0,
            metadata=(), message_id: int = 0) -> bytes:
    if version == 1:
        assert not metadata
        body = content
    else:
        keys = b"".join(k.encode() + v.encode() for k, v in metadata)
        index = struct.pack(">H", len(metadata)) + b"".join(
            struct.pack(">HHI", len(k), 3, len(v)) for k, v in metadata)  # 3: US-ASCII
        body = struct.pack(">HHII", 12, len(index), len(keys), message_id) + content + index + keys
    seconds = int(stamp)
    fraction = int((stamp - seconds) * 2**32)
    header = struct.pack(">H12s20sQQQ", version, padded(kind, 12), padded(device, 20),
                         (seconds << 32) | fraction, len(body), crc64(body))
    assert len(header) == 58
    return header + body


def matrix(angle: float, axis: int, t) -> bytes:
    """Upper 3x4 of a rotation about a coordinate axis, column-major float32."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = [[1.0 if row == col else 0.0 for col in range(3)] for row in range(3)]
    r[i][i], r[i][j], r[j][i], r[j][j] = c, -s, s, c
    cols = [r[0][k] for k in range(3)], [r[1][k] for k in range(3)], [r[2][k] for k in range(3)]
    values = [cols[row][col] for col in range(3) for row in range(3)] + list(t)
    return struct.pack(">12f", *values)


def transform(angle=0.3, axis=2, t=(10.0, -20.5, 1250.0)) -> bytes:
    return matrix(angle, axis, t)


def tdata_element(name: str, kind: int, m: bytes) -> bytes:
    return padded(name, 20) + struct.pack(">BB", kind, 0) + m  # 70 bytes


def status(code: int, name: str, text: str) -> bytes:
    return struct.pack(">Hq", code, 0) + padded(name, 20) + text.encode() + b"\0"


def main() -> None:
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "corpus", "igtl")
    os.makedirs(out, exist_ok=True)
    stamp = 1718000000.25
    two_tools = (tdata_element("DeviceToTracker", 2, transform(0.5, 0, (1, 2, 3))) +
                 tdata_element("ReferenceToTracker", 2, transform(-1.2, 1, (-40, 5, 900))))
    seeds = {
        "transform_v1.bin": message("TRANSFORM", "DeviceToTracker", transform(), stamp=stamp),
        "transform_v2_metadata.bin": message(
            "TRANSFORM", "DeviceMarkerToTracke", transform(2.0, 1), version=2, stamp=stamp,
            metadata=[("TransformStatus", "OK"), ("IGTL_DEVICE_NAME", "DeviceMarkerToTracker"),
                      ("TransformValid", "1")], message_id=7),
        "tdata_v1.bin": message("TDATA", "Tracker", two_tools),
        "tdata_v2_status.bin": message(
            "TDATA", "Tracker", two_tools, version=2, stamp=stamp,
            metadata=[("DeviceToTrackerStatus", "OUT_OF_VIEW"), ("ReferenceToTrackerStatus", "OK")]),
        "status_v1.bin": message("STATUS", "Server", status(1, "", "ready")),
        "status_v2.bin": message("STATUS", "Server", status(13, "Busy", "config"), version=2,
                                 metadata=[("Reason", "x")]),
        "stt_tdata_empty_body.bin": message("STT_TDATA", "", b""),
        # A TCP stream: a skipped type, an oversized TDATA (21 elements, 1470
        # bytes > the fuzzer's max_parsed_body_bytes 1024), then poses.
        "stream_mixed.bin": (
            message("STATUS", "Server", status(1, "", "")) +
            message("TDATA", "Tracker", tdata_element("Tool", 2, transform()) * 21) +
            message("TRANSFORM", "ReferenceToTracker", transform(1.0, 0), stamp=stamp) +
            message("TDATA", "Tracker", two_tools, version=2, metadata=[("X", "")])),
    }
    for name, data in seeds.items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)


if __name__ == "__main__":
    main()
