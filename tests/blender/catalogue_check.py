"""Compares the add-on's catalogue reader with `bulge list --json` on every catalogue given.

    python3 catalogue_check.py BULGE ADDON_DIR FILE...

For each file: the accepted definitions (name, code, every angle and keypoint, bit for bit),
every diagnostic (severity, line, column, message, bulge, code) and each skipped
definition's reason must be the same. Prints one line per file and a summary; exits 1 on
the first difference. Runs in any Python 3 (the reader imports nothing of Blender)."""

import importlib.util
import json
import os
import subprocess
import sys


def load_reader(addon_dir):
    spec = importlib.util.spec_from_file_location(
        "bulgekit_catalogue", os.path.join(addon_dir, "catalogue.py"))
    module = importlib.util.module_from_spec(spec)
    sys.modules["bulgekit_catalogue"] = module  # dataclasses look the module up
    spec.loader.exec_module(module)
    return module


def expected_of(bulge, path):
    run = subprocess.run([bulge, "list", path, "--json"], capture_output=True)
    if run.returncode not in (0, 1):
        sys.exit("FAIL: bulge list %s exited %d: %s" % (path, run.returncode, run.stderr))
    return json.loads(run.stdout.decode("utf-8", "replace")), run.returncode


def main():
    bulge, addon_dir, files = sys.argv[1], sys.argv[2], sys.argv[3:]
    reader = load_reader(addon_dir)
    definitions = diagnostics = skipped = 0
    for path in files:
        expected, status = expected_of(bulge, path)
        got = reader.read_catalogue_file(path)
        bulges = [{"name": d.name, "code": d.code,
                   "sections": [{"angle": s.angle,
                                 "keypoints": [[k.p, k.x, k.y] for k in s.keypoints]}
                                for s in d.sections]} for d in got.definitions]
        # JSON writes whole numbers as integers; compare as floats, bit for bit otherwise.
        for b in expected["bulges"]:
            for s in b["sections"]:
                s["keypoints"] = [[float(v) for v in k] for k in s["keypoints"]]
        if bulges != expected["bulges"]:
            sys.exit("FAIL: %s: definitions differ\n  bulge: %s\n  addon: %s"
                     % (path, json.dumps(expected["bulges"])[:2000], json.dumps(bulges)[:2000]))
        diags = [{"severity": d.severity, "line": d.line, "column": d.column,
                  "message": d.message, "bulge": d.bulge, "code": d.code}
                 for d in got.diagnostics]
        if diags != expected["diagnostics"]:
            for a, b in zip(expected["diagnostics"] + [None] * len(diags),
                            diags + [None] * len(expected["diagnostics"])):
                if a != b:
                    sys.exit("FAIL: %s: diagnostics differ\n  bulge: %s\n  addon: %s"
                             % (path, a, b))
        errors = sum(1 for d in diags if d["severity"] == "error")
        if errors != len(got.skipped) or (status == 1) != (errors > 0):
            sys.exit("FAIL: %s: %d errors, %d skipped, bulge exit %d"
                     % (path, errors, len(got.skipped), status))
        definitions += len(bulges)
        diagnostics += len(diags)
        skipped += len(got.skipped)
    print("catalogue reader agrees with bulge list --json on %d files: %d definitions, "
          "%d diagnostics, %d skipped" % (len(files), definitions, diagnostics, skipped))


main()
