#!/usr/bin/env python3
"""Frames for the vcan attack cases (tests/vcan/cases/vcan_*_flood.sh), sent on a raw CAN socket.

  can_inject.py IFACE ARMED burst-hold-disarm [N] [K]   N valid hold Commands (CRC and counters
                                                          right), the K-th a disarm (40, 21)
  can_inject.py IFACE ARMED random IDS N RATE [SEED]     N frames of 8 random bytes on the comma-
                                                          separated hex IDs, in random order (most
                                                          fail the CRC), RATE frames/s at most
Both first wait until ARMED armed ThrusterSetpoints0 frames (0x100, armed bit 12) were on the bus
(the vehicle is tracking), reading the bus themselves, so a slow guest or a buffered log cannot
make them late. "ready" on stderr once the socket is bound (Python starts slowly in an emulated
guest: start the run after it). Prints the frames sent as candump ID#DATA lines (random: only the
count)."""
import random
import socket
import struct
import sys
import time


def crc8(can_id, rest):
    data_id = (1 << 11) | can_id
    crc = 0xFF
    for b in bytes([data_id & 0xFF, data_id >> 8]) + rest:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def command(code, counter):
    # bits 8..11 counter, 12..15 command; everything else 0 (controller, trajectory, auth, freshness)
    rest = bytes([(counter & 0x0F) | ((code & 0x0F) << 4), 0, 0, 0, 0, 0, 0])
    return bytes([crc8(0x020, rest)]) + rest


def send(sock, can_id, data):
    frame = struct.pack("=IB3x8s", can_id, len(data), data)
    while True:
        try:
            sock.send(frame)
            return
        except OSError:  # ENOBUFS: the interface's queue is full
            time.sleep(0.0005)


def wait_armed(sock, count, timeout_s=300.0):
    seen, end = 0, time.monotonic() + timeout_s
    sock.settimeout(1.0)
    while seen < count and time.monotonic() < end:
        try:
            frame = sock.recv(16)
        except socket.timeout:
            continue
        can_id, _, data = struct.unpack("=IB3x8s", frame)
        if can_id == 0x100 and data[1] & 0x10:
            seen += 1
    sock.settimeout(None)
    if seen < count:
        sys.exit(f"can_inject.py: only {seen} armed setpoint frames in {timeout_s} s")


def main():
    iface, armed, mode = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    args = sys.argv[4:]
    sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    sock.bind((iface,))
    print("ready", file=sys.stderr, flush=True)  # the caller starts the run after this line
    wait_armed(sock, armed)
    if mode == "burst-hold-disarm":
        n = int(args[0]) if len(args) > 0 else 40
        k = int(args[1]) if len(args) > 1 else 21
        for i in range(1, n + 1):
            data = command(2 if i == k else 5, 7 + i)  # 2 disarm, 5 hold; counters never repeat
            send(sock, 0x020, data)
            print("020#" + data.hex().upper())
    elif mode == "random":
        ids = [int(x, 16) for x in args[0].split(",")]
        n, rate = int(args[1]), float(args[2])
        rng = random.Random(int(args[3]) if len(args) > 3 else 1)
        start = time.monotonic()
        for i in range(n):
            ahead = i / rate - (time.monotonic() - start)
            if ahead > 0.001:
                time.sleep(ahead)
            send(sock, rng.choice(ids), rng.randbytes(8))
        print(n)
    else:
        sys.exit("can_inject.py: unknown mode " + mode)


if __name__ == "__main__":
    main()
