#!/usr/bin/env python3
"""The fixed per-joint PID at the QFI controller's mean gains: the baseline that separates what
QFI's fusion adds from the gain levels it settles at.

    qfi simulate --plant manipulator --situation nominal \
        --controller qfi:kb/manipulator/arm-fc.json@kb/manipulator/arm-qfi.json --out qfc-nominal.csv
    scripts/arm-mean-gains.py qfc-nominal.csv kb/manipulator/arm-qfc-mean-gains.json

Reads the run's per-sample fused gains kp<i>, kd<i>, ki<i> and writes their time means as a
`qfi-arm-gains` file (`pid:FILE` for the manipulator). Only the nominal (design) run is used.
"""
import csv
import json
import sys


def main(src, dst):
    with open(src) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    head, data = rows[0], [[float(x) for x in r] for r in rows[1:]]
    joints, i = [], 1
    while f"kp{i}" in head:
        joints.append({g: sum(r[head.index(f"{g}{i}")] for r in data) / len(data) for g in ("kp", "kd", "ki")})
        i += 1
    if not joints:
        sys.exit(f"{src}: no kp1, kd1, ki1 … columns (run qfi simulate --plant manipulator --out)")
    doc = {
        "format": "qfi-arm-gains",
        "version": 1,
        "joints": joints,
        "provenance": {
            "method": "time means of the QFI controller's fused gains over one nominal run (scripts/arm-mean-gains.py)",
            "source": src,
            "samples": len(data),
        },
    }
    tmp = dst + ".tmp"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    import os

    os.replace(tmp, dst)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: arm-mean-gains.py RUN.csv OUT.json")
    main(sys.argv[1], sys.argv[2])
