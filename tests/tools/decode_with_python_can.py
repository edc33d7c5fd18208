#!/usr/bin/python3
"""Decode a candump log with python-can (can.LogReader) and the DBC (canmatrix), independently of
the C++ code; optionally check that auv-can-decode printed the same messages and values.

Usage: decode_with_python_can.py LOG DBC [--check AUV_CAN_DECODE] [--quiet]

Without --check it prints one line per frame: time, ID, message name and physical signals.
With --check it also runs `AUV_CAN_DECODE LOG` and compares, frame by frame: the same number of
frames, the same message name, every printed signal value equal to canmatrix's within the
printed precision, and every frame the C++ side rejected for its length, ID or CRC also failing
this script's own check. Exit status 1 on any difference.
"""
import argparse
import re
import os
import subprocess
import sys

import can
import canmatrix.formats

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                "..", "..", "protocol", "gen"))
from frame_crc import frame_crc  # noqa: E402 (protocol/gen/frame_crc.py, the one copy)


def python_decode(msg, frames):
    """(name, {signal: value}, problem) for one python-can message."""
    frame = None if msg.is_extended_id else frames.get(msg.arbitration_id)
    if frame is None:
        return None, {}, "unknown_id"
    if msg.dlc != frame.size:
        return frame.name, {}, "wrong_length"
    data = bytes(msg.data)
    data_id = int(frame.attributes.get("DataId"))
    if frame_crc(data_id, data[1:]) != data[0]:
        return frame.name, {}, "bad_crc"
    values = {name: float(sig.phys_value) for name, sig in frame.decode(data).items()}
    return frame.name, values, None


TOKEN = re.compile(r"(\w+)=(-?[0-9.]+)")
BITS = re.compile(r"(\w+)=-?[0-9.]+ \(([\w,]+)\)")


def bit_tables(db):
    """{(frame id, signal): {bit: name}} for the mask signals (DBC CppBits: bit i is the value i
    of the enum named, whose names are the VAL_ of the signals of that CppType)."""
    enums = {}
    for f in db.frames:
        for sig in f.signals:
            if sig.values and sig.attributes.get("CppType"):
                enums[sig.attributes["CppType"]] = {int(k): v for k, v in sig.values.items()}
    return {(f.arbitration_id.id, sig.name): enums[sig.attributes["CppBits"]]
            for f in db.frames for sig in f.signals if sig.attributes.get("CppBits")}


def bits_text(names, size, value):
    """The names of the set bits of a mask value ("none" for 0), as auv-can-decode prints them."""
    raw = int(round(value))
    return ",".join(names[b] for b in sorted(names) if b < size and raw >> b & 1) or "none"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("dbc")
    ap.add_argument("--check", metavar="AUV_CAN_DECODE")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()

    db = canmatrix.formats.loadp_flat(args.dbc)
    frames = {f.arbitration_id.id: f for f in db.frames}
    bits = bit_tables(db)
    decoded = []
    for msg in can.LogReader(args.log):
        name, values, problem = python_decode(msg, frames)
        decoded.append((msg, name, values, problem))
        if not args.quiet:
            frame = frames.get(msg.arbitration_id)
            text = " ".join(
                f"{k}={v:g}" + (f" {frame.signal_by_name(k).unit}"
                                if frame.signal_by_name(k).unit else "")
                + (f" ({bits_text(bits[msg.arbitration_id, k], frame.signal_by_name(k).size, v)})"
                   if (msg.arbitration_id, k) in bits else "")
                for k, v in values.items()) if values else f"NOT DECODED ({problem})"
            print(f"{msg.timestamp:.6f} {msg.channel} {msg.arbitration_id:03X} {name or '?'} {text}")

    if not args.check:
        return 0
    out = subprocess.run([args.check, args.log], check=False, capture_output=True, text=True)
    lines = [l for l in out.stdout.splitlines() if l.startswith("(")]
    errors = []
    if len(lines) != len(decoded):
        errors.append(f"auv-can-decode printed {len(lines)} frames, python-can read {len(decoded)}")
    for i, (line, (msg, name, values, problem)) in enumerate(zip(lines, decoded)):
        where = f"frame {i + 1} ({msg.arbitration_id:03X})"
        if "REJECTED" in line:
            reason = line.split("REJECTED", 1)[1].split()[0]
            if reason in ("unknown_id", "wrong_length", "bad_crc") and problem != reason:
                errors.append(f"{where}: C++ rejects as {reason}, python finds {problem}")
            continue
        if problem is not None:
            errors.append(f"{where}: C++ accepts, python finds {problem}")
            continue
        cpp_name = line[52:].split()[0]
        if cpp_name != name:
            errors.append(f"{where}: C++ says {cpp_name}, DBC says {name}")
        cpp_values = dict(TOKEN.findall(line[52:]))
        cpp_bits = dict(BITS.findall(line[52:]))
        for (fid, sig), table in bits.items():
            if fid == msg.arbitration_id and sig in values:
                want = bits_text(table, frames[fid].signal_by_name(sig).size, values[sig])
                if cpp_bits.get(sig) != want:
                    errors.append(f"{where}: {sig}: C++ names {cpp_bits.get(sig)}, DBC {want}")
        for sig, value in values.items():
            if sig == "crc":  # checked above; auv-can-decode does not print it
                continue
            if sig not in cpp_values:
                errors.append(f"{where}: C++ prints no {sig}")
                continue
            text = cpp_values[sig]
            digits = len(text.split(".")[1]) if "." in text else 0
            if abs(float(text) - value) > 0.5 * 10 ** -digits + 1e-12:
                errors.append(f"{where}: {sig}: C++ {text}, python {value}")
    for e in errors[:50]:
        print("MISMATCH " + e)
    accepted = sum(1 for l in lines if "REJECTED" not in l)
    print(f"python-can read {len(decoded)} frames; auv-can-decode accepted {accepted}, rejected "
          f"{len(lines) - accepted}: {'agree' if not errors else str(len(errors)) + ' mismatches'}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
