#!/usr/bin/python3
"""Check that docs/auv.dbc and the C++ codec agree, message by message and signal by signal.

Usage: check_dbc.py DBC_FILE PROTOCOL_DUMP_EXECUTABLE

The C++ side (auv-protocol-dump) prints its constexpr tables and sample frames encoded from typed
messages. This script loads the DBC with canmatrix (python3-canmatrix) and checks:
  1. the same messages (name, ID, DLC, sender, cycle time, E2E data ID), protocol version;
  2. the same signals in each (start bit, length, byte order, sign, factor, offset, min, max, unit,
     value names);
  3. every sample frame decodes, through canmatrix, to the physical values the C++ codec decoded,
     the DBC's layout packs those values back to the same bytes, and byte 0 is the CRC-8 SAE J1850
     (computed here independently) over the DBC's DataId and bytes 1..7.
Exit status 0 when everything agrees, 1 with one line per disagreement otherwise.
"""
import json
import math
import subprocess
import sys
from decimal import ROUND_HALF_UP, Decimal

import canmatrix.formats


def crc8_j1850(data):
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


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

    version = db.attributes.get("ProtocolVersion")
    if version is None or int(version) != cpp["protocol_version"]:
        err(f"ProtocolVersion: DBC {version}, C++ {cpp['protocol_version']}")

    dbc_frames = {f.arbitration_id.id: f for f in db.frames}
    cpp_msgs = {m["id"]: m for m in cpp["messages"]}
    for missing in sorted(set(cpp_msgs) - set(dbc_frames)):
        err(f"0x{missing:03X} {cpp_msgs[missing]['name']}: in C++, missing from DBC")
    for extra in sorted(set(dbc_frames) - set(cpp_msgs)):
        err(f"0x{extra:03X} {dbc_frames[extra].name}: in DBC, missing from C++")

    n_signals = 0
    for can_id in sorted(set(cpp_msgs) & set(dbc_frames)):
        m, f = cpp_msgs[can_id], dbc_frames[can_id]
        where = f"0x{can_id:03X} {m['name']}"
        if f.arbitration_id.extended:
            err(f"{where}: DBC frame is extended, protocol uses 11-bit IDs")
        checks = [
            ("name", f.name, m["name"]),
            ("dlc", f.size, m["dlc"]),
            ("sender", ",".join(f.transmitters), m["sender"]),
            ("GenMsgCycleTime", int(f.attributes.get("GenMsgCycleTime", 0)), m["cycle_time_ms"]),
            ("DataId", int(f.attributes.get("DataId", -1)), m["data_id"]),
        ]
        for field, dbc_value, cpp_value in checks:
            if dbc_value != cpp_value:
                err(f"{where}: {field}: DBC {dbc_value!r}, C++ {cpp_value!r}")
        cpp_signals = {s["name"]: s for s in cpp["header_signals"] + m["signals"]}
        dbc_signals = {s.name: s for s in f.signals}
        for name in sorted(set(cpp_signals) - set(dbc_signals)):
            err(f"{where}: signal {name} in C++, missing from DBC")
        for name in sorted(set(dbc_signals) - set(cpp_signals)):
            err(f"{where}: signal {name} in DBC, missing from C++")
        for name in sorted(set(cpp_signals) & set(dbc_signals)):
            c, d = cpp_signals[name], dbc_signals[name]
            n_signals += 1
            pairs = [
                ("start_bit", d.start_bit, c["start_bit"], False),
                ("length", d.size, c["length"], False),
                ("byte_order", "little_endian" if d.is_little_endian else "big_endian",
                 c["byte_order"], False),
                ("is_signed", bool(d.is_signed), c["is_signed"], False),
                ("factor", d.factor, c["factor"], True),
                ("offset", d.offset, c["offset"], True),
                ("min", d.min, c["min"], True),
                ("max", d.max, c["max"], True),
                ("unit", d.unit or "", c["unit"], False),
            ]
            dbc_values = {int(k): str(v) for k, v in (d.values or {}).items()}
            cpp_values = {int(k): v for k, v in c.get("values", {}).items()}
            pairs.append(("value names", dbc_values, cpp_values, False))
            for field, dbc_value, cpp_value, numeric in pairs:
                same = close(dbc_value, cpp_value) if numeric else dbc_value == cpp_value
                if not same:
                    err(f"{where}.{name}: {field}: DBC {dbc_value}, C++ {cpp_value}")

    for sample in cpp["samples"]:
        f = dbc_frames.get(sample["id"])
        where = f"sample {sample['message']} {sample['data']}"
        if f is None:
            continue  # already reported above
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
        crc = crc8_j1850(bytes([data_id & 0xFF, data_id >> 8]) + data[1:8])
        if crc != data[0]:
            err(f"{where}: CRC over DataId {data_id} is 0x{crc:02X}, frame has 0x{data[0]:02X}")

    for e in errors:
        print("MISMATCH " + e)
    print(f"checked {len(cpp_msgs)} messages, {n_signals} signals, {len(cpp['samples'])} sample "
          f"frames: {'OK' if not errors else str(len(errors)) + ' mismatches'}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
