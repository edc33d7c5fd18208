#!/usr/bin/python3
"""protocol/gen/generate_protocol.py refuses a DBC it cannot map, naming the problem.

Usage: check_generator_refuses.py GENERATOR DBC_FILE

Writes mutated copies of the DBC to a temporary directory and runs the generator on each with
--check against a scratch output: the unmodified DBC must generate, every mutation must exit 1
with the expected message on stderr. Exit status 1 when any case behaves otherwise.
"""
import os
import subprocess
import sys
import tempfile

CASES = [
    ("swapped CppField u/v",
     [('BA_ "CppField" SG_ 544 u "u_m_s";', 'BA_ "CppField" SG_ 544 u "v_m_s";'),
      ('BA_ "CppField" SG_ 544 v "v_m_s";', 'BA_ "CppField" SG_ 544 v "u_m_s";')],
     "DvlVelocity.u: field v_m_s does not carry signal u"),
    ("signal without CppType",
     [('BA_ "CppType" SG_ 544 w "double";\n', "")],
     "DvlVelocity.w: CppField and CppType are required"),
    ("DataId of another ID",
     [('BA_ "DataId" BO_ 544 2592;', 'BA_ "DataId" BO_ 544 2593;')],
     "DataId 2593 is not ProtocolVersion << 11 | ID"),
    ("heartbeat tables differ",
     [(' SG_ state : 12|4@1+ (1,0) [0|4] "" Topside\n SG_ uptime : 16|24@1+ (1,0) [0|16777215] "s" '
       'Topside\n SG_ health : 40|8@1+ (1,0) [0|3] "" Topside\n SG_ rx_error_count : 48|8@1+ (1,0) '
       '[0|255] "" Topside\n SG_ tx_error_count : 56|8@1+ (1,0) [0|255] "" Topside\n\nBO_ 1794',
       ' SG_ state : 12|4@1+ (1,0) [0|4] "" Topside\n SG_ uptime : 16|24@1+ (2,0) [0|16777215] "s" '
       'Topside\n SG_ health : 40|8@1+ (1,0) [0|3] "" Topside\n SG_ rx_error_count : 48|8@1+ (1,0) '
       '[0|255] "" Topside\n SG_ tx_error_count : 56|8@1+ (1,0) [0|255] "" Topside\n\nBO_ 1794')],
     "table kHeartbeat differs between the IDs that share it"),
    ("enum value names differ",
     [('VAL_ 33 command 1 "arm"', 'VAL_ 33 command 1 "arm_request"')],
     "VAL_ of CommandCode differ between signals"),
]


def run(generator, dbc, out):
    return subprocess.run([sys.executable, generator, dbc, out, "--check"], capture_output=True,
                          text=True)


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    generator, dbc_path = sys.argv[1], sys.argv[2]
    text = open(dbc_path, encoding="utf-8").read()
    fails = 0
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "protocol_messages.hpp")
        good = os.path.join(tmp, "good.dbc")
        with open(good, "w", encoding="utf-8") as f:
            f.write(text)
        r = run(generator, good, out)
        if r.returncode != 1 or "is stale" not in r.stdout:  # no output file yet: stale, not refused
            print(f"FAIL: the unmodified DBC: exit {r.returncode}, {r.stderr.strip()}")
            fails += 1
        for name, edits, message in CASES:
            mutated = text
            for old, new in edits:
                if old not in mutated:
                    print(f"FAIL: {name}: the DBC has no {old!r} to mutate")
                    fails += 1
                mutated = mutated.replace(old, new, 1)
            path = os.path.join(tmp, "mutated.dbc")
            with open(path, "w", encoding="utf-8") as f:
                f.write(mutated)
            r = run(generator, path, out)
            if r.returncode == 1 and message in r.stderr:
                print(f"ok: {name}: {r.stderr.strip().splitlines()[-1]}")
            else:
                print(f"FAIL: {name}: exit {r.returncode}, stderr {r.stderr.strip()!r}")
                fails += 1
    print("generator refusals: " + ("OK" if fails == 0 else f"{fails} failures"))
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
