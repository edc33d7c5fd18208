"""The protocol's frame CRC in Python: the one copy the Python checks and tools share.

Byte 0 of every frame is the CRC-8 SAE J1850 (polynomial 0x1D, initial value 0xFF, final XOR
0xFF; check value 0x4B over b"123456789") over the message's DataId, low byte then high byte,
and bytes 1..7 (docs/protocol.md, "End-to-end protection"). The C++ codec has its own; the
checks compare the two.
"""


def crc8_j1850(data):
    """CRC-8 SAE J1850 of `data` (bytes)."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def frame_crc(data_id, rest):
    """Byte 0 of a frame of DataId `data_id` whose bytes 1..7 are `rest`."""
    return crc8_j1850(bytes([data_id & 0xFF, data_id >> 8]) + bytes(rest))
