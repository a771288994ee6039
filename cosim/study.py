"""``python -m cosim study turkseven --out DIR``: a paper's study run through the sweep engine, written as DIR/report.html.

Studies: ``turkseven`` (:mod:`cosim.study_turkseven`, Turkseven & Ueda 2017: the 32 cases of Table I / Fig. 6-10,
verdicts on the paper's claims, sensitivity).  Exit status 0: the report is written, 1: some case failed (the
report says which), 2: refused (e.g. no cached gains for a configuration).
"""

from __future__ import annotations

import sys
import time


def add_arguments(p) -> None:
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--retune", action="store_true", help="tune the gains again instead of loading the cached ones")
    p.add_argument("--workers", type=int, default=None, help="parallel runs, >= 1 (default: the CPUs)")
    p.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity section's runs")


def main(args) -> int:
    from .result_dir import OutputError

    if args.workers is not None and args.workers < 1:
        print(f"error: --workers = {args.workers} must be >= 1", file=sys.stderr)
        return 2
    from . import study_turkseven as st

    t0 = time.monotonic()
    try:
        result = st.run_study(args.out, retune=args.retune, workers=args.workers,
                              sensitivity=not args.no_sensitivity)
    except (OutputError, st.StudyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for v in result.verdicts:
        print(f"[{v.label:^13s}] {v.claim}\n                {v.evidence}")
    print(f"wrote {result.report} ({time.monotonic() - t0:.0f} s; {result.failed} case(s) failed)", file=sys.stderr)
    return 1 if result.failed else 0
