#!/usr/bin/env python3
"""Compares the thruster setpoints of a run under attack with a clean run of the same scenario,
step by step (tests/vcan/cases/vcan_random_flood.sh). Both logs are candump -L text; a step's
setpoints are the ThrusterSetpoints0..2 frames (0x100..0x102) before its ControllerStatus (0x400,
which carries the step index and the vehicle mode).

  compare_setpoints.py CLEAN.log ATTACKED.log TOLERANCE_N
  compare_setpoints.py CLEAN.csv ATTACKED.csv TOLERANCE_N

A .csv is a run's can_steps.csv (`auv-sim can --out`): the setpoints and mode the simulator itself
received each step (fw_mode, sp0_n..sp7_n), matched by row, so frames a candump under load did
not record do not count as missing.

Steps are matched by ControllerStatus.step_index. The comparison runs up to the first step whose
mode (ControllerStatus.mode) differs from the clean run's; that step and both modes are printed
on a line "mode_divergence STEP CLEAN_MODE ATTACKED_MODE" (the caller checks that auv-fw names
the reason), or "mode_divergence none". Exits 1 when, before it, an armed setpoint of the attacked
run differs from the clean run's by more than TOLERANCE_N or is armed where the clean one was not,
or when no step could be compared."""
import sys

MODES = ["init", "disarmed", "armed_hold", "tracking", "failsafe"]


def steps(path):
    """{step_index: (mode, {group: (armed, [thrust_n x3])})}."""
    out, pending = {}, {}
    for line in open(path):
        parts = line.split()
        if len(parts) < 3 or "#" not in parts[2]:
            continue
        ident, data = parts[2].split("#", 1)
        if len(data) != 16:
            continue
        can_id, b = int(ident, 16), bytes.fromhex(data)
        if 0x100 <= can_id <= 0x102:
            thrust = [int.from_bytes(b[2 + 2 * k:4 + 2 * k], "little", signed=True) * 0.1
                      for k in range(3)]
            pending[can_id - 0x100] = (bool(b[1] & 0x10), thrust)
        elif can_id == 0x400 and pending:
            bits = int.from_bytes(b, "little")
            out[(bits >> 28) & 0xFFFFF] = ((bits >> 12) & 0xF, pending)
            pending = {}
    return out


def csv_steps(path):
    """The same structure from a can_steps.csv: one row per step, armed when fw_mode is
    armed_hold or tracking."""
    out = {}
    with open(path) as f:
        header = f.readline().strip().split(",")
        mode_col = header.index("fw_mode")
        sp_cols = [header.index(f"sp{i}_n") for i in range(8)]
        for k, line in enumerate(f):
            cells = line.strip().split(",")
            mode = int(cells[mode_col])
            sp = [float(cells[c]) for c in sp_cols]
            armed = mode in (2, 3)
            out[k] = (mode, {g: (armed, sp[3 * g:3 * g + 3]) for g in range(3)})
    return out


def load(path):
    return csv_steps(path) if path.endswith(".csv") else steps(path)


def name(mode):
    return MODES[mode] if mode < len(MODES) else str(mode)


def main():
    clean, attacked = load(sys.argv[1]), load(sys.argv[2])
    tol = float(sys.argv[3])
    common = sorted(k for k in attacked if k in clean)
    divergence = None
    for k in common:
        if attacked[k][0] != clean[k][0]:
            divergence = k
            break
    compared = [k for k in common if divergence is None or k < divergence]
    missing = sum(1 for k in clean if k not in attacked and (divergence is None or k < divergence))
    worst, where, bad = 0.0, -1, 0
    for k in compared:
        for g, (armed_a, thrust_a) in attacked[k][1].items():
            armed_c, thrust_c = clean[k][1].get(g, (False, [0.0, 0.0, 0.0]))
            if armed_a and not armed_c:
                bad += 1
                print(f"step {k} group {g}: armed under attack, disarmed in the clean run")
            if not armed_a:
                continue
            for a, c in zip(thrust_a, thrust_c):
                d = abs(a - c)
                if d > worst:
                    worst, where = d, k
                bad += 1 if d > tol else 0
    if divergence is None:
        print("mode_divergence none")
    else:
        print(f"mode_divergence {divergence} {name(clean[divergence][0])} "
              f"{name(attacked[divergence][0])}")
    print(f"compared {len(compared)} steps (clean {len(clean)}, attacked {len(attacked)}, "
          f"{missing} missing under attack); largest armed difference {worst:.1f} N at step "
          f"{where}; {bad} setpoint(s) beyond {tol} N")
    sys.exit(1 if bad or not compared else 0)


if __name__ == "__main__":
    main()
