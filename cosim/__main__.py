"""Command line: ``python -m cosim {freqresp,bench} ...`` (``--help`` on each)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _floats(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def freqresp(args) -> int:
    from . import freqresp as fr

    df = fr.line_volume_response(args.frequencies, args.line_length, args.line_diameter, args.end_volume,
                                 args.pressure, segments=args.segments, temperature=args.temperature,
                                 end_polytropic_exponent=args.end_exponent)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.5g}"))
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(out.suffix + ".part")
        df.to_csv(tmp, index=False)
        tmp.replace(out)
        png = out.with_suffix(".png")
        fr.plot(df, png, title=f"{args.line_length} m x {args.line_diameter * 1e3:g} mm line, "
                               f"{args.end_volume * 1e6:g} cm3 end volume, {args.pressure / 1e5:g} bar, N = {args.segments}")
        print(f"wrote {out} and {png}", file=sys.stderr)
    return 0


def bench(args) -> int:
    from . import bench as b

    b.main()
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cosim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("freqresp", help="frequency response of a line ending in a volume, vs Bergh-Tijdeman")
    p.add_argument("--line-length", type=_positive, required=True, help="m")
    p.add_argument("--line-diameter", type=_positive, default=0.004, help="m (default 0.004)")
    p.add_argument("--end-volume", type=_positive, required=True, help="m3")
    p.add_argument("--pressure", type=_positive, default=101325.0, help="mean pressure, Pa abs (default 101325)")
    p.add_argument("--segments", type=int, default=20, help="finite-volume cells, 1..64 (default 20)")
    p.add_argument("--temperature", type=_positive, default=293.15, help="K (default 293.15)")
    p.add_argument("--end-exponent", type=float, default=1.0,
                   help="polytropic exponent of the end volume, 1 (isothermal, default) to 1.4")
    p.add_argument("--frequencies", type=_floats, required=True, help="comma-separated, Hz, e.g. 1,2,5,10")
    p.add_argument("--out", help="CSV path (a PNG Bode plot is written next to it)")
    p.set_defaults(func=freqresp)

    p = sub.add_parser("bench", help="wall time of the actuator FMU vs real time")
    p.set_defaults(func=bench)

    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
