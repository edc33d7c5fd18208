#!/usr/bin/python3
"""Golden frames for every message of protocol/auv.dbc, computed from the DBC alone.

Usage: make_golden_frames.py DBC_FILE OUTPUT_INC [--check]

Independent of the C++ code and of protocol/gen/generate_protocol.py: for every message this script
picks physical values per signal (the raw minimum, the raw maximum and a pseudo-random raw value
that differs between the signals of a message, so two swapped signals change the bytes), packs
them with the DBC's layout (Intel bit positions, two's complement), checks that canmatrix decodes
the frame back to the same physical values, wraps the bytes in a python-can Message, and sets
byte 0 to the CRC-8 SAE J1850 over the DBC's DataId and bytes 1..7. It writes them as C++
(OUTPUT_INC, included by tests/protocol/golden_frames_test.cpp): the typed message to encode, with
fields named by the DBC's CppField attributes, the expected 8 bytes, and the typed message the
bytes must decode to. A modulo field is given one wrap period above its wire value and an angle
one turn below, so the wraps are exercised too; an array element no signal of the ID carries is
given a nonzero value that must not travel (it decodes as 0).

The output is checked in: a change of the wire format shows in its diff. --check exits 1 when
OUTPUT_INC differs from what the DBC gives (ctest protocol_golden_frames_current).
"""
import difflib
import math
import os
import re
import sys
from decimal import ROUND_HALF_UP

import can
import canmatrix.formats

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                "..", "..", "protocol", "gen"))
from frame_crc import frame_crc  # noqa: E402 (protocol/gen/frame_crc.py, the one copy)

INT_TYPES = ("uint8_t", "uint16_t", "uint32_t", "uint64_t")


def attr(obj, name, defines):
    value = obj.attributes.get(name)
    if value is None and name in defines:
        value = defines[name].defaultValue
    return value.strip('"') if isinstance(value, str) else value


def raw_limits(sig):
    lo = int(((sig.min - sig.offset) / sig.factor).to_integral_value(rounding=ROUND_HALF_UP))
    hi = int(((sig.max - sig.offset) / sig.factor).to_integral_value(rounding=ROUND_HALF_UP))
    return lo, hi


def physical(sig, raw):
    """What the C++ decoder computes: raw * factor + offset in IEEE double."""
    return float(raw) * float(sig.factor) + float(sig.offset)


def pick_raws(frame, which):
    raws = {}
    for i, sig in enumerate(frame.signals[2:]):
        lo, hi = raw_limits(sig)
        names = sorted(int(k) for k in (sig.values or {}))
        if which == 0:
            raw = lo
        elif which == 1:
            raw = hi
        else:
            span = hi - lo + 1
            raw = lo + (frame.arbitration_id.id * 7919 + i * 104729 + 12345) % span
            while span > len(frame.signals) and raw in raws.values():
                raw = lo + (raw - lo + 1) % span
        if names and raw not in names:
            raw = names[(raw - lo) % len(names)]
        raws[sig.name] = raw
    return raws


def pack(frame, raws, counter):
    bits = (counter & 0xF) << 8
    for sig in frame.signals[2:]:
        if not sig.is_little_endian:
            raise ValueError(f"{frame.name}.{sig.name}: Motorola byte order")
        bits |= (raws[sig.name] & ((1 << sig.size) - 1)) << sig.start_bit
    data = bytearray(bits.to_bytes(8, "little"))
    data_id = int(frame.attributes["DataId"])
    data[0] = frame_crc(data_id, data[1:])
    return bytes(data)


def cpp_number(x, cpp_type):
    if cpp_type == "bool":
        return "true" if x else "false"
    if cpp_type == "double":
        r = repr(float(x))
        return r if ("." in r or "e" in r or "inf" in r) else r + ".0"
    if cpp_type in INT_TYPES:
        return f"std::{cpp_type}{{{int(x)}U}}" if x >= 0 else str(int(x))
    return f"static_cast<{cpp_type}>({int(x)})"


def message_lambda(struct, assignments):
    body = " ".join(f"m.{target} = {value};" for target, value in assignments)
    return f"[] {{ {struct} m{{}}; {body} return m; }}()"


def golden(db):
    fd, sd = db.frame_defines, db.signal_defines
    array_len = {}
    for f in db.frames:
        for s in f.signals[2:]:
            m = re.fullmatch(r"(\w+)\[(\d+)\]", attr(s, "CppField", sd))
            if m:
                key = (attr(f, "CppStruct", fd), m.group(1))
                array_len[key] = max(array_len.get(key, 0), int(m.group(2)) + 1)
    rows = []
    for f in sorted(db.frames, key=lambda f: f.arbitration_id.id):
        struct = attr(f, "CppStruct", fd)
        inst_field = attr(f, "CppInstanceField", fd)
        instance = int(attr(f, "CppInstance", fd) or 0)
        for which in range(3):
            counter = (f.arbitration_id.id + 5 * which) % 16
            raws = pick_raws(f, which)
            data = pack(f, raws, counter)
            msg = can.Message(arbitration_id=f.arbitration_id.id, data=data, is_extended_id=False)
            assert msg.dlc == 8
            decoded = f.decode(bytes(msg.data))
            for sig in f.signals[2:]:
                if not math.isclose(float(decoded[sig.name].phys_value), physical(sig, raws[sig.name]),
                                    rel_tol=1e-12, abs_tol=1e-12):
                    raise ValueError(f"{f.name}.{sig.name}: canmatrix decodes the packed frame "
                                     f"to {decoded[sig.name].phys_value}")
            enc, dec = [], []
            if inst_field:
                enc.append((inst_field, str(instance)))
                dec.append((inst_field, str(instance)))
            sums = {}
            covered = set()
            for sig in f.signals[2:]:
                s = sig
                field, cpp_type = attr(sig, "CppField", sd), attr(sig, "CppType", sd)
                wrap = attr(sig, "CppWrap", sd) or "saturate"
                raw = raws[sig.name]
                covered.add(field)
                if cpp_type in INT_TYPES and wrap == "modulo":
                    step = int(s.factor)
                    sums.setdefault(field, [cpp_type, 0, 0])
                    sums[field][1] += raw * step
                    sums[field][2] = max(sums[field][2], step << s.size)
                    continue
                value = physical(sig, raw)
                if cpp_type == "bool":
                    enc_v = dec_v = cpp_number(raw != 0, "bool")
                elif cpp_type == "double":
                    dec_v = cpp_number(value, "double")
                    enc_v = cpp_number(value - 2 * math.pi if wrap == "angle" else value, "double")
                else:
                    enc_v = dec_v = cpp_number(int(value), cpp_type)
                enc.append((field, enc_v))
                dec.append((field, dec_v))
            for field, (cpp_type, total, period) in sums.items():
                enc.append((field, cpp_number(total + period, cpp_type)))
                dec.append((field, cpp_number(total, cpp_type)))
            for (s_name, a_name), n in array_len.items():
                if s_name != struct:
                    continue
                for k in range(n):
                    if f"{a_name}[{k}]" not in covered:
                        enc.append((f"{a_name}[{k}]", "123.5"))
            data_hex = ", ".join(f"0x{b:02X}" for b in data)
            rows.append(
                f"  // {f.name} {'min' if which == 0 else 'max' if which == 1 else 'mixed'}: "
                f"{f.arbitration_id.id:03X}#{data.hex().upper()}\n"
                f"  check_golden(\"{f.name}\", 0x{f.arbitration_id.id:03X}, {counter},\n"
                f"               {message_lambda(struct, enc)},\n"
                f"               {{{data_hex}}},\n"
                f"               {message_lambda(struct, dec)});\n")
    return ("// GENERATED by tests/protocol/make_golden_frames.py from protocol/auv.dbc (canmatrix, python-can),\n"
            "// independently of the C++ code generator. Do not edit; regenerate after a deliberate\n"
            "// wire-format change. Included by tests/protocol/golden_frames_test.cpp.\n"
            "// clang-format off\n" + "".join(rows) + "// clang-format on\n")


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    if len(args) != 2:
        print(__doc__)
        return 2
    dbc_path, out_path = args
    text = golden(canmatrix.formats.loadp_flat(dbc_path))
    if "--check" in argv[1:]:
        current = open(out_path, encoding="utf-8").read() if os.path.exists(out_path) else ""
        if current != text:
            sys.stdout.writelines(difflib.unified_diff(
                current.splitlines(True), text.splitlines(True), out_path, "from the DBC"))
            print(f"{out_path} is stale: run tests/protocol/make_golden_frames.py {dbc_path} {out_path}")
            return 1
        print(f"{out_path} is current")
        return 0
    with open(out_path, "w", encoding="utf-8") as f:
        f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
