#!/usr/bin/env python3
"""Percentiles of a cyclictest histogram, to set beside `cranectl bench`.

    cyclictest -m -p80 -i1000 -l 30000 -q -t1 -h 5000 --histfile=ct.hist
    scripts/cyclictest-percentiles.py ct.hist

cyclictest's histogram has one line per microsecond of latency ("<us> <count>") and
an overflow count; this prints p50, p99, p99.9 and max in the format of the bench.
"""
import sys


def main(path):
    counts = []
    overflows = 0
    max_us = None
    for line in open(path):
        if line.startswith("#"):
            if "Histogram Overflows" in line:
                overflows = int(line.split(":")[1].split()[0])
            if "Max Latencies" in line:
                max_us = int(line.split(":")[1].split()[0])
            continue
        parts = line.split()
        if len(parts) >= 2:
            counts.append((int(parts[0]), int(parts[1])))
    total = sum(c for _, c in counts) + overflows
    if total == 0:
        sys.exit("no samples in " + path)

    def pct(q):
        need = q * total
        acc = 0
        for us, c in counts:
            acc += c
            if acc >= need:
                return us
        return float("inf")

    print(
        f"cyclictest: n = {total}  p50 {pct(0.5)} us  p99 {pct(0.99)} us  "
        f"p99.9 {pct(0.999)} us  max {max_us} us  (overflows {overflows})"
    )


if __name__ == "__main__":
    main(sys.argv[1])
