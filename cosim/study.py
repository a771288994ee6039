"""``python -m cosim study NAME --out DIR``: a paper's study run through the sweep engine, written as DIR/report.html.

Studies: ``turkseven`` (:mod:`cosim.study_turkseven`, Turkseven & Ueda 2017: the 32 cases of Table I / Fig. 6-10,
verdicts on the paper's claims, sensitivity).  Exit status 0: the report is written, 1: some case failed (the
report says which), 2: refused (e.g. no cached gains for a configuration).
"""

from __future__ import annotations

import sys
import time


def main(args) -> int:
    from .result_dir import OutputError

    if args.name != "turkseven":
        print(f"error: no study {args.name!r} (available: turkseven)", file=sys.stderr)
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
