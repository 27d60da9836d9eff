#!/usr/bin/env python3
"""Absolute trajectory error of a canary-slam trajectory against a simulated
mission's ground truth: both 't x y theta' per line, in the same frame (the
simulator's map frame starts at the first odometry pose, as SLAM's does), so
no alignment. Poses are paired by timestamp (to the microsecond).

Usage: bench/ate.py TRUTH.txt TRAJECTORY.txt
Prints: poses, RMSE, mean and max position error in metres.
"""
import math
import sys


def read(path):
    poses = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            fields = line.split()
            if not fields:
                continue
            if len(fields) < 4:
                sys.exit(f"{path}:{n}: expected 't x y theta'")
            t, x, y = (float(v) for v in fields[:3])
            poses[round(t * 1e6)] = (x, y)
    return poses


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    truth, ours = read(sys.argv[1]), read(sys.argv[2])
    errors = [math.hypot(x - truth[t][0], y - truth[t][1])
              for t, (x, y) in ours.items() if t in truth]
    if not errors:
        sys.exit("no poses with the same timestamps")
    rmse = math.sqrt(sum(e * e for e in errors) / len(errors))
    print(f"poses {len(errors)} of {len(ours)}  rmse {rmse:.3f} m  "
          f"mean {sum(errors) / len(errors):.3f} m  max {max(errors):.3f} m")


if __name__ == "__main__":
    main()
