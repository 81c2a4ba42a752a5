"""Requests the server answered during the schemathesis run, by operation and status, from its
JSON log (tower-http's "finished processing request" events). Usage: log_summary.py SERVER_LOG
"""

import collections
import json
import sys

counts: collections.Counter = collections.Counter()
for line in open(sys.argv[1], encoding="utf-8"):
    try:
        event = json.loads(line)
    except ValueError:
        continue
    if event.get("message") != "finished processing request":
        continue
    span = event.get("span", {})
    path = span.get("uri", "").split("?")[0]
    counts[(path, span.get("method", "?"), event.get("status"))] += 1

documented = ("/v1/", "/healthz", "/readyz", "/metrics")
paths = sorted({p for p, _, _ in counts if p.startswith(documented)})
statuses = sorted({s for (p, _, s) in counts if p in paths})
print("requests answered, by path and status (every method; 405 = a method the path lacks):")
print(f"  {'path':20}" + "".join(f"{s:>6}" for s in statuses) + f"{'total':>8}")
for p in paths:
    row = [sum(c for (q, _, s), c in counts.items() if q == p and s == st) for st in statuses]
    print(f"  {p:20}" + "".join(f"{n:6d}" for n in row) + f"{sum(row):8d}")
other = sum(c for (p, _, _), c in counts.items() if p not in paths)
print(f"  other paths (probes of undocumented ones): {other}")
print(f"  all: {sum(counts.values())}")
