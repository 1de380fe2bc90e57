#!/usr/bin/env python3
"""What a single relay could connect at best (issue 13, item 4).

Reads `uavsearch simulate --out` files of runs without a relay (S2, S2-offset)
and measures, over every step and every pair of active rotors:

- `apart`: the share of pairs farther apart than the rotors' own link range
  (no direct link);
- `bridgeable`: of those, the share within twice the relay's range (some
  position of a relay would link both at once);
- `one_relay`: of those, the share one relay can bridge at the same time at
  its best position (the most pairs any one point within `relay_range` of
  both rotors of each pair links; candidates: a fine grid over the area);
- `all_in_reach`: the share of steps when one relay position reaches every
  active rotor (a full exchange in one step).

Usage: relay_reach.py RUN.json [RUN.json ...] [--rotor-range 160]
       [--relay-range 300] [--area 1600x800] [--grid 50] [--every 5]
"""
import argparse
import itertools
import json
import math


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--rotor-range", type=float, default=160.0)
    ap.add_argument("--relay-range", type=float, default=300.0)
    ap.add_argument("--area", default="1600x800")
    ap.add_argument("--grid", type=float, default=50.0)
    ap.add_argument("--every", type=int, default=5, help="use every n-th step")
    a = ap.parse_args()
    w, h = (float(v) for v in a.area.split("x"))
    cands = [(x * a.grid, y * a.grid)
             for x in range(int(w / a.grid) + 1)
             for y in range(int(h / a.grid) + 1)]
    apart = bridge = best = pairs = steps = full = 0
    for path in a.runs:
        with open(path) as f:
            run = json.load(f)
        for rec in run["series"][::a.every]:
            pos = [(u["x"], u["y"]) for u in rec["uavs"]
                   if u["active"] and u["type"] == "rotor"]
            if len(pos) < 2:
                continue
            steps += 1
            far = [(p, q) for p, q in itertools.combinations(pos, 2)
                   if math.dist(p, q) > a.rotor_range]
            pairs += len(pos) * (len(pos) - 1) // 2
            apart += len(far)
            bridge += sum(math.dist(p, q) <= 2 * a.relay_range for p, q in far)
            r = a.relay_range
            if far:
                best += max(
                    sum(math.dist(c, p) <= r and math.dist(c, q) <= r for p, q in far)
                    for c in cands)
            full += any(all(math.dist(c, p) <= r for p in pos) for c in cands)
    print(json.dumps({
        "runs": len(a.runs),
        "steps": steps,
        "apart": apart / pairs,
        "bridgeable": bridge / apart if apart else 0.0,
        "one_relay": best / apart if apart else 0.0,
        "all_in_reach": full / steps,
    }, indent=1))


if __name__ == "__main__":
    main()
