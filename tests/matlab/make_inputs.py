#!/usr/bin/env python3
"""Writes engines/NAME.in.csv for every engines/NAME.fis: a 21 x 21 grid of the two input
ranges (201 points for one input), ends and vertices included, then 60 seeded uniform points
(seed 16, over the first eight engines in name order; an engine added later draws from its own
generator, seeded by "16:NAME", so that the earlier files keep their rows)."""
import glob
import os
import random
import re

here = os.path.dirname(os.path.abspath(__file__))
FIRST = {"bisector", "lom", "maxima", "points", "som", "sugeno", "tipper", "wtsum"}
shared = random.Random(16)
for fis in sorted(glob.glob(os.path.join(here, "engines", "*.fis"))):
    name = os.path.basename(fis)[: -len(".fis")]
    rng = shared if name in FIRST else random.Random("16:" + name)
    text = open(fis).read()
    ranges = []
    for section in re.split(r"\n\[", text):
        if section.startswith("Input"):
            m = re.search(r"Range=\[([-\d.e]+) ([-\d.e]+)\]", section)
            ranges.append((float(m.group(1)), float(m.group(2))))
    if len(ranges) == 1:
        lo, hi = ranges[0]
        rows = [[lo + (hi - lo) * i / 200] for i in range(201)]
    else:
        (a0, a1), (b0, b1) = ranges
        rows = [[a0 + (a1 - a0) * i / 20, b0 + (b1 - b0) * j / 20] for i in range(21) for j in range(21)]
    for _ in range(60):
        rows.append([rng.uniform(lo, hi) for lo, hi in ranges])
    with open(fis[: -len(".fis")] + ".in.csv", "w") as out:
        for r in rows:
            out.write(",".join(repr(x) for x in r) + "\n")
