#!/usr/bin/env python3
"""Live sessions under batch load (issue 16's figures).

Against a running `uavsearch serve` (release build, fresh database):
starts an experiment of 60 runs, then N live simulated sessions at speed
1 (one step a second), waits for them, and prints the p50/p99/max
lateness of their steps, how many were later than 100 ms, and how long
the experiment took; run it once with N = 0 for the experiment alone.

    python3 benches/load/live_pacing.py http://127.0.0.1:8080 64 [--duration 60]
"""
import json
import sys
import time
import urllib.request


def call(base, method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=60) as r:
        return json.loads(r.read() or b"null")


def main():
    base, n = sys.argv[1], int(sys.argv[2])
    duration = float(sys.argv[sys.argv.index("--duration") + 1]) if "--duration" in sys.argv else 60
    exp = call(base, "POST", "/api/experiments",
               {"scenario": "paper-homogeneous", "variants": ["S1", "S2"], "runs": 30})["id"]
    t0 = time.time()
    ids = [call(base, "POST", "/api/runs", {"scenario": "paper-dynamic", "mode": "live",
                                             "speed": 1, "seed": k, "duration": duration})["id"]
           for k in range(n)]
    exp_wall = None
    while True:
        runs = [call(base, "GET", f"/api/runs/{i}")["status"] for i in ids]
        e = call(base, "GET", f"/api/experiments/{exp}")["status"]
        if exp_wall is None and e not in ("queued", "running"):
            exp_wall = time.time() - t0
        if all(s not in ("queued", "running") for s in runs) and exp_wall is not None:
            break
        time.sleep(1)
    late = []
    for i in ids:
        series = call(base, "GET", f"/api/runs/{i}/metrics")["series"]
        late += [r["late_ms"] for r in series if "late_ms" in r]
    late.sort()
    pick = lambda q: late[min(len(late) - 1, int(q * len(late)))] if late else 0.0
    over = sum(1 for x in late if x > 100.0)
    print(json.dumps({"sessions": n, "steps": len(late), "p50_ms": round(pick(0.5), 2),
                      "p99_ms": round(pick(0.99), 2), "max_ms": round(late[-1], 2) if late else 0.0,
                      "over_100ms": over, "experiment_s": round(exp_wall, 1)}))


if __name__ == "__main__":
    main()
