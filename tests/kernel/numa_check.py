"""The reports of tests/kernel/numa.sh: R2 (--numa auto, two nodes,
--test-check-nodes) and R1 (--numa off).  Prints "ok: ..." or what is
wrong."""
import json
import sys

r2, r1 = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
n2, n1 = r2["numa"], r1["numa"]
bad = []
if n2["nodes"] != 2:
    bad.append("auto: %d nodes" % n2["nodes"])
if n1["nodes"] != 1:
    bad.append("off: %d nodes" % n1["nodes"])
if not n2["pages_checked"] > 0:
    bad.append("no pages checked")
if n2["pages_misplaced"] != 0:
    bad.append("%d of %d pages off their node" % (n2["pages_misplaced"], n2["pages_checked"]))
per = n2["per_node"]
if [p["node"] for p in per] != [0, 1]:
    bad.append("nodes %s" % [p["node"] for p in per])
for p in per:
    if not (p["bytes_read"] > 0 and p["workers"] == 1 and p["bricks_local"] > 0 and p["rows_local"] > 0):
        bad.append("node %d: %s" % (p["node"], p))
if sum(p["bytes_read"] for p in per) != r2["bytes_read"]:
    bad.append("per-node bytes do not add up to %d" % r2["bytes_read"])
if r2["bricks_read"] != r1["bricks_read"]:
    bad.append("bricks read %d, one node %d" % (r2["bricks_read"], r1["bricks_read"]))
if bad:
    print("; ".join(bad))
else:
    print("ok: %d pages checked, none off their node; %s" % (n2["pages_checked"], ", ".join(
        "node %d %.1f MB, bricks %d local / %d stolen, rows %d / %d" % (
            p["node"], p["bytes_read"] / 1e6, p["bricks_local"], p["bricks_remote"],
            p["rows_local"], p["rows_remote"]) for p in per)))
