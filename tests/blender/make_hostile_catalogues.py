"""Writes catalogues that stress the add-on's reader into a folder, for catalogue_check.py:
    python3 make_hostile_catalogues.py OUT_DIR SEED_FILE...
Hand-made edge cases of docs/format.md (warning caps, BOM, lone CR, numbers at a double's
edges, names at their limits, code wrap-around), then seeded random byte mutations of the
seed files (the same every run), so that bulge and the add-on meet inputs neither was
written against."""

import os
import random
import sys

out, seeds = sys.argv[1], sys.argv[2:]
os.makedirs(out, exist_ok=True)
cases = {}
body = b"angle: 0\n0 0 0\n1 1 0\n"
cases["warning_caps"] = b"".join(b'bulge: "Same" code: 7\n' + body for _ in range(150))
cases["bom_error"] = b"\xef\xbb\xbfbulge: \"A\" code: x\n" + body
cases["lone_cr"] = b'bulge: "A" code: 1\rangle: 0\r0 0 0\r1 nan 0\rbulge: "B" code: 2\r' + body
numbers = [b"5e-324", b"1e-400", b"1e400", b"2e-324", b"0x1p-3", b"+0.5", b".5", b"5.",
           b"-0", b"1E-3", b"nan(abc)", b"-inf", b"Infinity", b"1_0", b"00.5", b"1e",
           b"0.5.5", b"0,5", b"-", b".", b"-.5e+2", b"9" * 400, b"0." + b"0" * 400 + b"1"]
cases["numbers"] = b"".join(b'bulge: "N%d" code: %d\nangle: 0\n0 %s 0\n1 1 0\n' % (i, i, n)
                            for i, n in enumerate(numbers))
cases["p_values"] = b"".join(b'bulge: "P%d" code: %d\nangle: 0\n%s 0 0\n1 1 0\n' % (i, i, n)
                             for i, n in enumerate(numbers))
cases["names"] = (b'bulge: "' + b"n" * 300 + b'" code: 1\n' + body
                  + b'bulge: "' + b"n" * 255 + b'" code: 2\n' + body
                  + b'bulge: "a\tb" code: 3\n' + body + b'bulge: "a\x7fb" code: 4\n' + body
                  + b'bulge: "a\xc8b" code: 5\n' + body + b'bulge: "" code: 6\n' + body
                  + b'bulge: "open code: 7\n' + body + b'bulge: "A"code: 8\n' + body
                  + b'bulge: "  spaced  " code: 9\n' + body
                  + b'bulge: ' + b"\xff" * 100000 + b' code: 10\n' + body)
cases["codes"] = (b'bulge: "A" code: 2147483647\n' + body + b'bulge: "B" code: 2147483647\n'
                  + body + b'bulge: "C" code: 0\n' + body + b'bulge: "D" code: 0\n' + body
                  + b'bulge: "E" code: 99999999999999999999\n' + body
                  + b'bulge: "F" code: -99999999999999999999\n' + body
                  + b'bulge: "G" code: 007\n' + body + b'bulge: "H" code: -0\n' + body)
cases["keywords"] = (b'Bulge: "A" code: 1\n' + body + b'bulge: "B" CODE: 2\n' + body
                     + b'bulge: "C" code: 3\nangle:5\n0 0 0\n1 1 0\n'
                     + b'bulge: "D" code: 4\nangle: 0 0 0 0 1 1 0 foo: 1\n'
                     + b'bulge: "E" code: 5\nangle: 0\n0 0 0\n1 1 0\nangle: 360\n0 0 0\n1 1 0\n'
                     + b'bulge: "F" code: 6\nangle: 10\n0 0 0 1 1\n')
for name, data in cases.items():
    with open(os.path.join(out, name + ".bulge_types"), "wb") as f:
        f.write(data)

rng = random.Random(13)
alphabet = b' \t\r\n"-+.:0123456789eEnaifxbulgecodngl\x00\xff\xef\xbb\xbf'
for seed in seeds:
    with open(seed, "rb") as f:
        original = f.read()
    if not original:
        continue
    for k in range(8):
        data = bytearray(original)
        for _ in range(rng.randint(1, 6)):
            at = rng.randrange(len(data) + 1)
            action = rng.random()
            if action < 0.4 and at < len(data):
                data[at] = rng.choice(alphabet)
            elif action < 0.7:
                data[at:at] = bytes([rng.choice(alphabet)])
            elif at < len(data):
                del data[at:at + rng.randint(1, 8)]
        with open(os.path.join(out, "%s_mutant_%02d.bulge_types"
                               % (os.path.basename(seed).split(".")[0], k)), "wb") as f:
            f.write(bytes(data))
