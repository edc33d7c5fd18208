#!/usr/bin/python3
"""Check protocol/auv.dbc for what the C++ generator does not need, and the running codec against it.

Usage: check_dbc.py DBC_FILE PROTOCOL_DUMP_EXECUTABLE

The C++ tables are generated from the DBC (protocol/gen/generate_protocol.py; ctest
protocol_generated_is_current keeps them current), so message and signal layouts agree by
construction and are not compared here. This script checks, with canmatrix (python3-canmatrix):
  1. documentation: the DBC has a comment on every message and on every signal, and every
     enumerated signal (one with VAL_ names) names each raw value of its [min, max], no more
     and no less, so a CAN tool shows a name for every value the codec accepts;
  2. the sample frames auv-protocol-dump encodes from typed messages decode, through canmatrix,
     to the physical values the C++ codec decoded, the DBC's layout packs those values back to
     the same bytes, and byte 0 is the CRC-8 SAE J1850 (computed here independently) over the
     DBC's DataId and bytes 1..7.
Exit status 0 when everything agrees, 1 with one line per disagreement otherwise.
"""
import json
import math
import os
import subprocess
import sys
from decimal import ROUND_HALF_UP, Decimal

import canmatrix.formats

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                "..", "..", "protocol", "gen"))
from frame_crc import crc8_j1850, frame_crc  # noqa: E402 (protocol/gen/frame_crc.py, the one copy)


def pack_from_dbc(frame, values):
    """Pack physical values with the DBC's layout (Intel byte order), independently of both the
    C++ codec and canmatrix's encoder (which mis-packs negative values in 0.9.5)."""
    bits = 0
    for sig in frame.signals:
        scaled = (Decimal(repr(values[sig.name])) - sig.offset) / sig.factor
        raw = int(scaled.to_integral_value(rounding=ROUND_HALF_UP))
        mask = (1 << sig.size) - 1
        if not sig.is_little_endian:
            raise ValueError(f"{frame.name}.{sig.name}: Motorola byte order")
        bits |= (raw & mask) << sig.start_bit
    return bits.to_bytes(frame.size, "little")


def close(a, b):
    return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=1e-12)


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    dbc_path, dump_exe = sys.argv[1], sys.argv[2]
    cpp = json.loads(subprocess.run([dump_exe], check=True, capture_output=True, text=True).stdout)
    db = canmatrix.formats.loadp_flat(dbc_path)
    errors = []

    def err(msg):
        errors.append(msg)

    if crc8_j1850(b"123456789") != 0x4B:
        err("self-test: CRC-8 SAE J1850 check value wrong")

    dbc_frames = {f.arbitration_id.id: f for f in db.frames}
    n_signals = 0
    for can_id, f in sorted(dbc_frames.items()):
        where = f"0x{can_id:03X} {f.name}"
        if not (f.comment or "").strip():
            err(f"{where}: no comment (CM_ BO_)")
        for s in f.signals:
            n_signals += 1
            if not (s.comment or "").strip():
                err(f"{where}.{s.name}: no comment (CM_ SG_)")
            if s.values:
                named = sorted(int(k) for k in s.values)
                lo = int(round((s.min - s.offset) / s.factor))
                hi = int(round((s.max - s.offset) / s.factor))
                if named != list(range(lo, hi + 1)):
                    err(f"{where}.{s.name}: VAL_ names {named} do not cover the range [{lo}|{hi}]")

    for sample in cpp["samples"]:
        f = dbc_frames.get(sample["id"])
        where = f"sample {sample['message']} {sample['data']}"
        if f is None:
            err(f"{where}: no DBC message has ID 0x{sample['id']:03X}")
            continue
        data = bytes.fromhex(sample["data"])
        decoded = f.decode(data)
        for name, expected in sample["values"].items():
            if name not in decoded:
                err(f"{where}: canmatrix decodes no signal {name}")
                continue
            got = decoded[name].phys_value
            if not close(got, expected):
                err(f"{where}: {name}: canmatrix {got}, C++ {expected}")
        reencoded = pack_from_dbc(f, sample["values"])
        if reencoded != data:
            err(f"{where}: the DBC layout packs the same values as {reencoded.hex().upper()}")
        data_id = int(f.attributes.get("DataId", -1))
        crc = frame_crc(data_id, data[1:8])
        if crc != data[0]:
            err(f"{where}: CRC over DataId {data_id} is 0x{crc:02X}, frame has 0x{data[0]:02X}")

    for e in errors:
        print("MISMATCH " + e)
    print(f"checked {len(dbc_frames)} messages, {n_signals} signals, {len(cpp['samples'])} sample "
          f"frames: {'OK' if not errors else str(len(errors)) + ' mismatches'}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
