#!/usr/bin/env python3
"""The bench scripts' one helper for JSON fields and statistics (sourced
through bench/common.sh; the standard library only).

  benchlib.py jget FILE PATH...     values at dotted paths (stages.read.busy_fraction,
                                    configurations.0.mbps_median), space-separated;
                                    booleans as true/false
  benchlib.py jeval FILE EXPR       a Python expression over the document `d`
  benchlib.py stats [FILE|-] [FMT]  "median min max" of the numbers, one per line
                                    (default format %.6f; "nan nan nan" if none)
  benchlib.py median [FMT]          the median of the numbers on stdin (%.3f)
"""
import json
import sys


def numbers(path):
    f = sys.stdin if path in (None, "-") else open(path)
    return sorted(float(line) for line in f if line.strip())


def median_of(v):
    n = len(v)
    return float("nan") if n == 0 else (v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2)


def value_at(d, path):
    for k in path.split("."):
        d = d[int(k)] if isinstance(d, list) else d[k]
    return str(d).lower() if isinstance(d, bool) else str(d)


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    cmd, args = argv[1], argv[2:]
    if cmd == "jget" and len(args) >= 2:
        d = json.load(open(args[0]))
        print(" ".join(value_at(d, p) for p in args[1:]))
    elif cmd == "jeval" and len(args) == 2:
        d = json.load(open(args[0]))
        print(eval(args[1], {"d": d}))
    elif cmd == "stats" and len(args) <= 2:
        v = numbers(args[0] if args else None)
        fmt = args[1] if len(args) > 1 else "%.6f"
        if not v:
            print("nan nan nan")
        else:
            print(" ".join(fmt % x for x in (median_of(v), v[0], v[-1])))
    elif cmd == "median" and len(args) <= 1:
        v = numbers(None)
        print("nan" if not v else (args[0] if args else "%.3f") % median_of(v))
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
