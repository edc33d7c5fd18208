#!/usr/bin/env python3
"""Frames for the vcan attack cases (tests/vcan/cases/vcan_*_flood.sh), sent on a raw CAN socket.

  can_inject.py IFACE burst-hold-disarm [N] [K]   N valid hold Commands (CRC and counters right),
                                                   the K-th of them a disarm (default 40, 21)
  can_inject.py IFACE random IDS N [SEED]          N frames of 8 random bytes on the comma-separated
                                                   hex IDs, in random order (most fail the CRC)
Prints the frames sent as candump ID#DATA lines on stdout (random: only the count)."""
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


def main():
    iface, mode = sys.argv[1], sys.argv[2]
    sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    sock.bind((iface,))
    if mode == "burst-hold-disarm":
        n = int(sys.argv[3]) if len(sys.argv) > 3 else 40
        k = int(sys.argv[4]) if len(sys.argv) > 4 else 21
        for i in range(1, n + 1):
            data = command(2 if i == k else 5, 7 + i)  # 2 disarm, 5 hold; counters never repeat
            send(sock, 0x020, data)
            print("020#" + data.hex().upper())
    elif mode == "random":
        ids = [int(x, 16) for x in sys.argv[3].split(",")]
        n = int(sys.argv[4])
        rng = random.Random(int(sys.argv[5]) if len(sys.argv) > 5 else 1)
        for _ in range(n):
            send(sock, rng.choice(ids), rng.randbytes(8))
        print(n)
    else:
        sys.exit("can_inject.py: unknown mode " + mode)


if __name__ == "__main__":
    main()
