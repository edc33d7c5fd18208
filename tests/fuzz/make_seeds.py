#!/usr/bin/env python3
"""Writes the checked-in seed corpora and dictionaries of tests/fuzz/ (run from anywhere; it is
idempotent and only rewrites tests/fuzz/corpus/ and tests/fuzz/dict/). Sources: the protocol's
own frames (fuzz_firmware_rx's operation format, see fuzz_firmware_rx.cpp), lines of
docs/logs/*.log, firmware/config/*.toml and sim_host/scenarios/*.toml."""
import pathlib
import re
import shutil
import struct

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CORPUS = HERE / "corpus"
DICT = HERE / "dict"

# fuzz_firmware_rx opcodes
HEALTHY, TYPED, RAW, CRC_VALID, STEP, STEP_DELTA, STEP_ABS, REPEAT = range(8)
MSG_COMMAND = 3  # index of Command in proto::kMessages (after Sync, TimeSync, SyncAuth)
ARM, DISARM, SELECT, START, HOLD = range(5)  # command raw value - 1 (its range starts at 1)


def u16(v):
    return struct.pack("<H", v & 0xFFFF)


def u32(v):
    return struct.pack("<I", v & 0xFFFFFFFF)


def command(code, controller=0, trajectory=0):
    return bytes([TYPED, MSG_COMMAND, 0]) + u32(code) + u32(controller) + u32(trajectory)


def repeat(n):
    return bytes([REPEAT, n])


def firmware_rx_seeds():
    seeds = {}
    for cfg in range(4):
        seeds[f"healthy_cfg{cfg}"] = bytes([cfg]) + repeat(40)
        seeds[f"mission_cfg{cfg}"] = (bytes([cfg]) + repeat(10) + command(ARM) + repeat(5) +
                                      command(START) + repeat(60) + command(HOLD) + repeat(10) +
                                      command(DISARM) + repeat(5))
        # armed, then the sensors stop: failsafe, then heartbeat loss
        seeds[f"sensor_loss_cfg{cfg}"] = (bytes([cfg]) + repeat(10) + command(ARM) + repeat(5) +
                                          bytes([STEP]) * 30)
    seeds["select_controllers"] = (bytes([1]) + repeat(3) + b"".join(
        command(SELECT, c) + repeat(2) for c in range(4)) + command(ARM) + command(START) +
                                   repeat(20))
    seeds["time_jumps"] = (bytes([0]) + repeat(10) + command(ARM) + repeat(3) +
                           bytes([STEP_ABS]) + u32(0xFFFFFFFF) + repeat(5) +
                           bytes([STEP_DELTA]) + u16(-30000) + repeat(5) +
                           bytes([STEP_ABS]) + u32(1000) + repeat(5))
    # a new time base far ahead (three Syncs one period apart) with the model estimator
    seeds["reanchor_far_model"] = (bytes([3]) + repeat(10) + command(ARM) + repeat(3) + b"".join(
        bytes([STEP_ABS]) + u32(0xF0000000 + 50 * k) + bytes([HEALTHY]) for k in range(6)) +
                                   repeat(5))
    # every message once, in range, fresh sample time, between healthy steps
    typed = b"".join(bytes([TYPED, i, 1]) + u32(0x9E3779B9 * (i + 1)) * 8 + repeat(1)
                     for i in range(31))
    seeds["every_message"] = bytes([1]) + repeat(5) + command(ARM) + typed
    crc = b"".join(bytes([CRC_VALID, i, 0]) + bytes(range(i, i + 7)) + bytes([STEP])
                   for i in range(31))
    seeds["crc_valid_payloads"] = bytes([0]) + repeat(5) + crc
    raw = b"".join(bytes([RAW]) + u16(i * 0x41) + bytes([8 | (0x10 if i % 5 == 0 else 0)]) +
                   u16(i) + bytes(8) + bytes([STEP]) for i in range(32))
    seeds["raw_frames"] = bytes([2]) + repeat(5) + raw
    return seeds


# fuzz_rx_invariants opcodes and message indices (proto::kMessages order)
(RX_HEALTHY, RX_STEP, RX_SYNC_DELTA, RX_SYNC_ABS, RX_TYPED, RX_PAYLOAD, RX_COMMAND, RX_HANDSHAKE,
 RX_TRACK, RX_SENSOR, RX_FLOOD) = range(11)
M_SYNC, M_COMMAND, M_AHRS, M_MOTION, M_DEPTH, M_DVL, M_POSITION = 0, 3, 8, 9, 10, 11, 12


def rx_invariants_seeds():
    """Armed tracking in each configuration, then one attack of docs/protocol.md "Threat model and limits" each: command floods
    (holds with a disarm, random Commands), Sync jumps inside and beyond the lost-Sync tolerance,
    sensor steps inside the envelope, random CRC-valid floods on the firmware's IDs."""
    seeds = {}
    steady = (bytes([RX_HEALTHY, RX_STEP])) * 2
    for cfg in range(4):
        track = bytes([cfg, RX_TRACK, 2])
        seeds[f"track_cfg{cfg}"] = track + steady
        seeds[f"hold_flood_cfg{cfg}"] = (track + (bytes([RX_COMMAND, 4]) + bytes(8)) * 20 +
                                         bytes([RX_COMMAND, 1]) + bytes(8) +
                                         (bytes([RX_COMMAND, 4]) + bytes(8)) * 19 +
                                         bytes([RX_HEALTHY, RX_STEP]) + steady)
        seeds[f"sync_ahead_cfg{cfg}"] = (track + bytes([RX_HEALTHY, RX_SYNC_DELTA]) + u16(500) +
                                         bytes([RX_HEALTHY, RX_SYNC_DELTA]) + u16(100) + steady +
                                         bytes([RX_SYNC_ABS]) + u32(0x7FFFFFFF) + steady)
        seeds[f"flood_cfg{cfg}"] = (track + b"".join(
            bytes([RX_FLOOD, 64, m]) + bytes(range(m, m + 7)) * 64 + bytes([RX_HEALTHY, RX_STEP])
            for m in (M_SYNC, M_COMMAND, M_AHRS, M_DEPTH, M_DVL)) + steady)
        seeds[f"sensor_steps_cfg{cfg}"] = (track + b"".join(
            bytes([RX_SENSOR, k]) + u16(0) + u32(0x00030000 * (k + 1)) + bytes([RX_HEALTHY,
                                                                                  RX_STEP])
            for k in range(5)) + steady)
    seeds["reanchor_challenge"] = (bytes([0]) + bytes([RX_HEALTHY, RX_STEP]) + bytes([RX_COMMAND, 0]) + bytes(8) +
                                   bytes([RX_HEALTHY, RX_STEP]) + b"".join(
                                       bytes([RX_HEALTHY, RX_SYNC_ABS]) + u32(900 + 50 * k)
                                       for k in range(3)) + bytes([RX_COMMAND, 5]) + bytes(8) +
                                   steady)
    return seeds


def codec_seeds():
    """One frame per message with a valid CRC flag, all-zero payload but the counter; and the
    frames of docs/logs/sample.log as they are (valid CRCs and counters)."""
    seeds = {}
    ids = [0x010, 0x011, 0x020, 0x100, 0x101, 0x102, 0x200, 0x201, 0x210, 0x220, 0x230] + \
          list(range(0x300, 0x308)) + list(range(0x400, 0x405)) + list(range(0x700, 0x707))
    seeds["every_id_crc_fixed"] = b"".join(u16(i | 0x4000) + bytes([8, 0, i & 0x0F]) + bytes(6)
                                          for i in ids)
    frames = b""
    for line in (ROOT / "docs" / "logs" / "sample.log").read_text().splitlines()[:120]:
        ident, payload = line.split()[2].split("#")
        frames += u16(int(ident, 16)) + bytes([len(payload) // 2]) + \
            bytes.fromhex(payload).ljust(8, b"\0")
    seeds["sample_log_frames"] = frames
    return seeds


def candump_seeds():
    seeds = {}
    for log in sorted((ROOT / "docs" / "logs").glob("*.log")):
        lines = log.read_text().splitlines()
        seeds[log.stem + "_head"] = "\n".join(lines[:24]) + "\n"
    seeds["forms"] = "\n".join([
        "(1436509052.249713) vcan0 123#DEADBEEF",
        "(1436509052.249800) vcan0 12345678#0011",
        "(1436509052.249900) vcan0 123#R",
        "(1436509052.249950) vcan0 123#R4",
        "(1436509052.250000) vcan0 20000004#0004000000000000",
        "(1436509052.250100) can1 7FF#",
        "(1436509052.250200) vcan0 010#A0.00.00.00.00.00.00.00",
        "",
        "(0.000001) vcan0 000#00",
    ]) + "\n"
    return seeds


def toml_dict(paths):
    words = set()
    for p in paths:
        for line in p.read_text().splitlines():
            line = line.split("#", 1)[0].strip()
            m = re.match(r"^\[+([A-Za-z0-9_.]+)\]+", line)
            if m:
                words.add("[" + m.group(1) + "]")
                words.update(m.group(1).split("."))
            m = re.match(r"^([A-Za-z0-9_]+)\s*=\s*(.*)$", line)
            if m:
                words.add(m.group(1))
                for s in re.findall(r'"([^"]*)"', m.group(2)):
                    words.add('"' + s + '"')
    words.update(["=", "true", "false", "[", "]", "{", "}", ",", "1e300", "-1e300", "nan",
                  "inf", "-inf", "0.0", "1e-300", '"""', "'''"])
    return sorted(words)


def write_dict(name, words):
    DICT.mkdir(exist_ok=True)
    with open(DICT / name, "w") as f:
        f.write("# libFuzzer dictionary written by tests/fuzz/make_seeds.py\n")
        for w in words:
            esc = "".join(c if c.isprintable() and c not in '\\"' else f"\\x{ord(c):02X}"
                          for c in w)
            f.write(f'"{esc}"\n')


def write(corpus, seeds):
    d = CORPUS / corpus
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    for name, data in seeds.items():
        (d / name).write_bytes(data if isinstance(data, bytes) else data.encode())


def main():
    write("fuzz_firmware_rx", firmware_rx_seeds())
    write("fuzz_rx_invariants", rx_invariants_seeds())
    write("fuzz_codec", codec_seeds())
    write("fuzz_candump", candump_seeds())
    fw = sorted((ROOT / "firmware" / "config").glob("*.toml"))
    write("fuzz_fw_config", {p.stem: p.read_bytes() for p in fw})
    sc = sorted((ROOT / "sim_host" / "scenarios").glob("*.toml"))
    write("fuzz_scenario", {p.stem: p.read_bytes() for p in sc})
    write_dict("toml_fw_config.dict", toml_dict(fw))
    write_dict("toml_scenario.dict", toml_dict(sc))
    write_dict("candump.dict", ["(", ")", ".", " ", " vcan0 ", "#", "#R", "##", "R", "20000000",
                                "1FFFFFFF", "7FF", "000000000", "\n"])


if __name__ == "__main__":
    main()
