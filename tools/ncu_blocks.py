#!/usr/bin/env python3
"""Where a kernel's instructions and stalls go, by basic block, from Nsight Compute's SASS page.

    python3 tools/ncu_blocks.py ncu_KERNEL_sass.csv [--top 25] [--voxels N]

The input is the per-instruction CSV the sources stages of tools/device_stages.sh export
(`ncu --page source --print-source sass --csv`). A basic block is a run of instructions with the
same execution count that no branch target splits; each is printed with its share of the warp
instructions executed and of the stall samples, its leading stall reasons and its first and last
instructions, so that the SASS can be matched to the loop it came from. --voxels divides the
total by a work count (warp instructions a voxel, say).
"""
import argparse
import csv
import re
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--voxels", type=float, default=0)
    a = ap.parse_args()
    rows = list(csv.reader(open(a.csv, newline="")))
    if len(rows) < 3:
        sys.exit(f"ncu_blocks: error: {a.csv}: no instructions (a kernel-name line, a header, rows)")
    hdr, data = rows[1], rows[2:]
    col = {h: k for k, h in enumerate(hdr)}
    for need in ("Address", "Source", "Instructions Executed", "Warp Stall Sampling (All Samples)"):
        if need not in col:
            sys.exit(f"ncu_blocks: error: {a.csv}: no column '{need}'")
    stalls = [h for h in hdr if h.startswith("stall_") and "Not Issued" not in h]

    def num(r, h):
        v = r[col[h]].replace(",", "")
        return float(v) if v else 0.0

    # branch targets start blocks: SASS names them by address, as in "BRA 0x7f..."
    addr = [int(r[col["Address"]], 16) for r in data]
    base = addr[0]
    targets = set()
    for r in data:
        for m in re.finditer(r"0x([0-9a-f]+)", r[col["Source"]].split(";")[0]):
            t = int(m.group(1), 16)
            if t >= base:
                targets.add(t)
            elif t + base in set(addr):  # relative form, `BRA `(.L_x_12)` offsets
                targets.add(t + base)
    blocks, cur = [], None
    for k, r in enumerate(data):
        n = num(r, "Instructions Executed")
        if cur is None or n != cur["n"] or addr[k] in targets:
            cur = {"first": k, "n": n, "instr": 0.0, "samples": 0.0, "len": 0,
                   "stalls": dict.fromkeys(stalls, 0.0)}
            blocks.append(cur)
        cur["last"] = k
        cur["len"] += 1
        cur["instr"] += n
        cur["samples"] += num(r, "Warp Stall Sampling (All Samples)")
        for s in stalls:
            cur["stalls"][s] += num(r, s)
    total_i = sum(b["instr"] for b in blocks) or 1.0
    total_s = sum(b["samples"] for b in blocks) or 1.0
    print(f"{len(data)} instructions, {len(blocks)} blocks, {total_i:.4g} warp instructions executed"
          + (f", {total_i / a.voxels:.3f} a voxel" if a.voxels else "")
          + f", {total_s:.0f} stall samples")
    by_reason = {s: sum(b["stalls"][s] for b in blocks) for s in stalls}
    print("stall samples by reason: " + ", ".join(
        f"{s[6:]} {100 * v / total_s:.1f} %" for s, v in
        sorted(by_reason.items(), key=lambda kv: -kv[1]) if v / total_s >= 0.01))
    print(f"{'offset':>8} {'len':>4} {'execs':>10} {'% instr':>7} {'% stall':>7}  top stalls | first .. last")
    for b in sorted(blocks, key=lambda b: -(b["instr"] / total_i + b["samples"] / total_s))[:a.top]:
        top = sorted(b["stalls"].items(), key=lambda kv: -kv[1])[:2]
        why = ", ".join(f"{s[6:]} {100 * v / total_s:.1f}" for s, v in top if v > 0)
        first = data[b["first"]][col["Source"]].strip()
        last = data[b["last"]][col["Source"]].strip()
        print(f"{addr[b['first']] - base:>8x} {b['len']:>4} {b['n']:>10.0f} "
              f"{100 * b['instr'] / total_i:>7.2f} {100 * b['samples'] / total_s:>7.2f}  {why} | "
              f"{first[:40]} .. {last[:40]}")


if __name__ == "__main__":
    main()
