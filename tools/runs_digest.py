#!/usr/bin/env python3
"""A digest of a sweep's runs.jsonl that ignores how the sweep ran: the records sorted by
(map, planner, seed), without their timing field (plan_ms) and without fields only newer
versions write, each serialised canonically. Two sweeps with the same digest found the same
runs bit for bit (floats are written with round-trip precision), whatever the backend, rank
count or batch order. Prints the record count, the digest, and one digest per cell."""
import hashlib
import json
import sys

# the fields every version of runs.jsonl has written; `path` and `history` are compared whole
FIELDS = ("map", "planner", "seed", "success", "cost", "path", "path_truncated", "iterations",
          "iters", "nodes", "rewires", "edge_checks", "distance_queries",
          "first_solution_iteration", "history")


def main(path, seeds=None):
    cells = {}
    with open(path) as f:
        for line in f:
            run = json.loads(line)
            missing = [k for k in FIELDS if k not in run]
            if missing:
                sys.exit(f"{path}: a record lacks {', '.join(missing)}")
            key = (run["map"], run["planner"], run["seed"])
            if seeds and not seeds[0] <= run["seed"] < seeds[1]:
                continue
            text = json.dumps([run[k] for k in FIELDS], separators=(",", ":"))
            cells.setdefault(key[:2], []).append((key[2], text))
    whole = hashlib.sha256()
    count = 0
    for cell in sorted(cells):
        digest = hashlib.sha256()
        for _, text in sorted(cells[cell]):
            digest.update(text.encode() + b"\n")
            whole.update(text.encode() + b"\n")
            count += 1
        print(f"{cell[0]:15s} {cell[1]:10s} {len(cells[cell]):7d} {digest.hexdigest()[:16]}")
    print(f"all {count} runs: {whole.hexdigest()}")


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit("usage: runs_digest.py RUNS.jsonl [FIRST:END] (only seeds FIRST <= seed < END)")
    seeds = tuple(int(v) for v in sys.argv[2].split(":")) if len(sys.argv) == 3 else None
    main(sys.argv[1], seeds)
