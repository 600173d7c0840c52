"""Benchmark flexpin's coupled dynamics next to pin.aba (same run). Prints a table.

Usage: python benchmarks/bench_dynamics.py [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json

from flexpin.bench import format_table, run_benchmarks

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="few repetitions (smoke test)")
    ap.add_argument("--json", action="store_true", help="JSON output")
    a = ap.parse_args()
    rows = run_benchmarks(quick=a.quick)
    print(json.dumps([r.as_dict() for r in rows], indent=2) if a.json else format_table(rows))
