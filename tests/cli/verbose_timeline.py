#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# -v lists the steps of a run in the order they ran (device, read, kernel build, filter,
# write) and their sum is the wall time.
# Usage: verbose_timeline.py FHDENOISE INPUT
import re
import subprocess
import sys
import tempfile

exe, src = sys.argv[1:3]
out = tempfile.mkdtemp() + "/o.exr"
err = subprocess.run([exe, src, "-o", out, "-v"], capture_output=True, text=True, check=True).stderr
rows = re.findall(r"^fhdenoise:   (\S[^\n]*?) +([0-9.]+) ms$", err, re.M)
names = [n for n, _ in rows]
print(rows)
kinds = [next(k for k in ("device", "read", "kernel build", "filter", "write") if k in n)
         for n in names]
assert kinds == ["device", "read", "kernel build", "filter", "write"], names
total = re.search(r"^fhdenoise:   total +([0-9.]+) ms \(wall ([0-9.]+) ms\)$", err, re.M)
assert total, err
s = sum(float(ms) for _, ms in rows)
assert abs(s - float(total.group(1))) < 0.5, (s, total.group(1))
assert float(total.group(2)) - s < 5.0, (s, total.group(2))
print(f"ok: {len(rows)} steps, {s:.1f} ms of {total.group(2)} ms wall")
