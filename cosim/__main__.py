"""Command line: ``python -m cosim {freqresp,bench,run,sweep,refs,demo,study,compare,export-ssp} ...`` (``--help`` on each)."""
from __future__ import annotations

import argparse
import importlib
import math
import sys
from pathlib import Path


def _floats(text: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        values = [math.nan]
    if not all(math.isfinite(v) for v in values):  # nan, inf: refused here, before numpy warns about them
        raise argparse.ArgumentTypeError(f"expected comma-separated finite numbers, got {text!r}")
    return values


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of parallel runs, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _non_negative(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def freqresp(args) -> int:
    from . import freqresp as fr

    if not 1e3 <= args.pressure <= 2e6:
        raise ValueError(f"--pressure = {args.pressure:g} Pa is outside the allowed range [1000, 2e+06] Pa (abs)")
    if args.line_model not in (0, 1):
        raise ValueError(f"--line-model = {args.line_model} is not allowed; allowed: 0 (steady, isothermal), "
                         "1 (unsteady friction and heat transfer)")
    segments = fr.line_variable("line_segments")
    if not segments.min <= args.segments <= segments.max:
        raise ValueError(f"--segments = {args.segments} is outside the allowed range [{segments.min:g}, "
                         f"{segments.max:g}] (the line FMU's line_segments)")
    if args.grid:
        if args.out is not None:
            from .result_dir import check_output_path

            check_output_path(args.out)
        return freqresp_grid(args)
    missing = [name for name, value in (("--line-length", args.line_length), ("--end-volume", args.end_volume),
                                        ("--frequencies", args.frequencies)) if value is None]
    if missing:
        raise ValueError(f"{', '.join(missing)} required (or --grid)")
    if not args.frequencies or not all(f > 0 for f in args.frequencies):
        raise ValueError(f"--frequencies = {','.join(f'{f:g}' for f in args.frequencies) or 'none'}: expected one or more "
                         "frequencies > 0 Hz")
    if args.out is not None:
        from .result_dir import check_file_path

        check_file_path(args.out, "--out", make_parents=True)
        if Path(args.out).suffix.lower() == ".png":  # the plot goes to OUT with .png: it would overwrite the CSV
            raise ValueError(f"--out {args.out}: is the Bode plot's name; give the CSV's path (e.g. "
                             f"{Path(args.out).with_suffix('.csv')}), the plot is written next to it as .png")
    df = fr.line_volume_response(args.frequencies, args.line_length, args.line_diameter, args.end_volume,
                                 args.pressure, segments=args.segments, temperature=args.temperature,
                                 end_polytropic_exponent=args.end_exponent, line_model=args.line_model)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.5g}"))
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(out.suffix + ".part")
        df.to_csv(tmp, index=False)
        tmp.replace(out)
        png = out.with_suffix(".png")
        end = f"{args.end_volume * 1e6:g} cm3 end volume" if args.end_volume > 0 else "blocked end"
        fr.plot(df, png, title=f"{args.line_length} m x {args.line_diameter * 1e3:g} mm line, {end}, "
                               f"{args.pressure / 1e5:g} bar, N = {args.segments}, line_model = {args.line_model}")
        print(f"wrote {out} and {png}", file=sys.stderr)
    return 0


def freqresp_grid(args) -> int:
    """The whole Bergh-Tijdeman grid of cosim.line_grid: table (CSV), summary and one PNG of the errors."""
    from . import line_grid

    out = Path(args.out or "line_grid")
    out.mkdir(parents=True, exist_ok=True)

    def progress(done, total):
        if done % 20 == 0 or done == total:
            print(f"  {done}/{total} cases", file=sys.stderr)

    df = line_grid.run_grid(segments=args.segments, line_model=args.line_model, progress=progress)
    summary = line_grid.summary(df)
    print(summary.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    for name, table in (("grid.csv", df), ("summary.csv", summary)):
        tmp = out / (name + ".part")
        table.to_csv(tmp, index=False)
        tmp.replace(out / name)
    line_grid.plot_errors(df, out / "errors.png",
                          title=f"line_model = {args.line_model}, N = {args.segments}: errors vs Bergh-Tijdeman")
    print(f"wrote {out / 'grid.csv'}, {out / 'summary.csv'} and {out / 'errors.png'}", file=sys.stderr)
    return 0


def bench(args) -> int:
    from . import bench as b

    b.main(only=args.only)
    return 0


def run(args) -> int:
    from .result_dir import OutputError, check_output_path

    try:  # before the heavier imports: a refusal is immediate
        check_output_path(args.out)
    except OutputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    from .fmu_block import FMULoadError
    from .run import run_scenario
    from .scenario import ScenarioError, load_scenario

    try:
        sc = load_scenario(args.scenario, args.set or [])
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for w in sc.warnings:
        print(f"warning: {w}", file=sys.stderr)

    import time

    discards = {"shown_at": -1.0, "hidden": 0}

    def fmu_log(instance, status, category, message):
        # warnings as they come; errors are printed once, with the time, when the run stops. A rig's missed
        # deadlines (Discard) can come at every step: at most one a second is shown, the rest counted.
        if status == 2:
            if time.monotonic() - discards["shown_at"] < 1.0:
                discards["hidden"] += 1
                return
            discards["shown_at"] = time.monotonic()
        if status in (1, 2):
            print(f"warning: FMU {instance!r}: {category}: {message}", file=sys.stderr)

    try:
        result = run_scenario(sc, args.out, progress=args.progress, plots=not args.no_plots, log_callback=fmu_log)
    except (ScenarioError, OutputError, FMULoadError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if discards["hidden"]:
        print(f"warning: {discards['hidden']} more missed deadlines not shown (metrics.json, \"rig\")",
              file=sys.stderr)
    if result.status == "stopped":
        print(f"{result.error}: the blocks were terminated (a rig holds its safe command); partial trace "
              f"({len(result.trace)} points) written to {result.out_dir / 'trace.csv'}", file=sys.stderr)
        return 130
    if not result.ok:
        print(f"error: simulation failed at t = {result.error_time:.6g} s: {result.error}", file=sys.stderr)
        if result.kept_previous is not None:
            print(f"kept the previous result in {result.kept_previous} (status ok); this run's partial trace "
                  f"({len(result.trace)} points), metrics.json and error are in {result.out_dir}", file=sys.stderr)
        else:
            print(f"partial trace ({len(result.trace)} points) written to {result.out_dir / 'trace.csv'}",
                  file=sys.stderr)
        return 1
    from .demo import format_metrics

    print(format_metrics(result.summary))
    from .rig import format_rig_summary

    if "realtime" in result.summary or "rig" in result.summary:
        print(format_rig_summary(result.summary.get("realtime"), result.summary.get("rig")))
    print(f"wrote {', '.join(result.files)} to {args.out}", file=sys.stderr)
    return 0


def refs(args) -> int:
    from . import refs as r

    return r.main(names=args.names, check=args.check, study=args.sensitivity)


def sweep(args) -> int:
    from . import sweep as sw

    return sw.main(args)


def tune(args) -> int:
    from . import tune as t

    return t.main(args)


def demo(args) -> int:
    from . import demo as d

    return d.main(args.out, jobs=args.jobs, overrides=args.set or [])


STUDIES = {
    "turkseven": ("cosim.study", "Turkseven & Ueda 2017: the 32 cases of Table I / Fig. 6-10 through the sweep "
                  "engine (cached tuned gains or --retune), verdicts, sensitivity"),
    "herzig": ("cosim.study_herzig", "Herzig et al. 2018: the 2-DOF robot's Table 4, damping and tracking claims"),
}
"""``python -m cosim study NAME``: NAME -> (module with add_arguments(parser) and main(args), help). One line per
study; a study module imports only the standard library at the top (the parser imports it)."""


def study(args) -> int:
    return importlib.import_module(STUDIES[args.study][0]).main(args)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["compare"]:  # its own parser (cosim/compare.py), also usable as python -m cosim.compare
        from .compare import main as compare_main

        return compare_main(argv[1:])
    if argv[:1] == ["export-ssp"]:  # its own parser (cosim/ssp.py)
        from .ssp import main as ssp_main

        return ssp_main(argv[1:])
    parser = argparse.ArgumentParser(prog="python -m cosim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("freqresp", help="frequency response of a line ending in a volume, vs Bergh-Tijdeman")
    p.add_argument("--line-length", type=_positive, help="m (required unless --grid)")
    p.add_argument("--line-diameter", type=_positive, default=0.004, help="m (default 0.004)")
    p.add_argument("--end-volume", type=_non_negative, help="m3, 0 = blocked end (required unless --grid)")
    p.add_argument("--pressure", type=_positive, default=101325.0, help="mean pressure, Pa abs (default 101325)")
    p.add_argument("--segments", type=int, default=24, help="line nodes, 1..64 (default 24, as the FMUs)")
    p.add_argument("--temperature", type=_positive, default=293.15, help="K (default 293.15)")
    p.add_argument("--end-exponent", type=float, default=1.0,
                   help="polytropic exponent of the end volume, 1 (isothermal, default) to 1.4")
    p.add_argument("--frequencies", type=_floats, help="comma-separated, Hz, e.g. 1,2,5,10 (required unless --grid)")
    p.add_argument("--line-model", type=int, default=1,
                   help="1 unsteady friction and wall heat transfer (default), 0 steady friction, isothermal")
    p.add_argument("--grid", action="store_true",
                   help="the whole grid D 2/4/6 mm x L 1..20 m x 1/3/6 bar x end volume 0/5/20/50 cm3 x k 1/1.4 "
                        "against the targets: --out DIR gets grid.csv, summary.csv and errors.png")
    p.add_argument("--out", help="CSV path (a PNG Bode plot is written next to it); with --grid a directory")
    p.set_defaults(func=freqresp)

    p = sub.add_parser("bench", help="wall times: plant, master, closed loop, sweeps, the rig (see cosim/bench.py)")
    p.add_argument("--only", nargs="+", metavar="SECTION", help="plant, master, closed-loop, robot, sweep, throughput, rig")
    p.set_defaults(func=bench)

    p = sub.add_parser("run", help="run a scenario (TOML) and write its result directory",
                       description="Run SCENARIO.toml; write DIR/trace.csv, metrics.json, scenario.toml and PNG "
                                   "plots. Exit status: 0 ok, 1 the simulation failed (partial trace written; a "
                                   "previous good result in DIR is kept and the failure goes to DIR.failed), 2 a "
                                   "problem found before the simulation (scenario, --out, FMU) -- nothing written.")
    p.add_argument("scenario", help="scenario file, e.g. scenarios/turkseven_smc.toml")
    p.add_argument("--out", required=True, help="result directory")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a key (TOML literal), e.g. line_length=5, reference.frequency_hz=2; repeatable")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar (default: when stderr is a terminal and the run is long)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run)

    p = sub.add_parser("refs", help="regenerate the golden traces in tests/refs/ and print what changed")
    p.add_argument("names", nargs="*", help="golden scenarios to regenerate (default: all)")
    p.add_argument("--check", action="store_true",
                   help="compare only, write nothing; exit 1 when a trace is outside the tolerance band")
    p.add_argument("--sensitivity", action="store_true",
                   help="write nothing: show how far noise-sized and small real perturbations move each trace, "
                        "in multiples of the tolerance band (the evidence for the band)")
    p.set_defaults(func=refs)

    p = sub.add_parser("sweep", help="run a sweep file's cases in parallel; results.csv, one directory per case",
                       description="Run every case of SWEEP.toml (a base scenario, a [grid] and/or [[cases]]; see "
                                   "cosim/sweep_file.py) into DIR/<case>/ and write DIR/results.csv and "
                                   "results.parquet. Finished cases are skipped on a rerun. Exit status: 0 every case "
                                   "ran, 1 some case failed, 2 refused before anything ran.")
    p.add_argument("sweep", help="sweep file, e.g. scenarios/sweeps/turkseven_grid.toml")
    p.add_argument("--out", required=True, help="results directory")
    p.add_argument("--workers", type=_jobs, default=None, help="local worker processes, >= 1 (default: the CPUs)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask distributed cluster, e.g. tcp://127.0.0.1:8786 (DIR must be reachable there)")
    p.add_argument("--retry-failed", action="store_true", help="run the failed cases again")
    p.add_argument("--traces", action="store_true", help="write each case's trace.csv")
    p.add_argument("--plots", action="store_true", help="write each case's PNG plots")
    p.add_argument("--timeout", type=_positive, default=None, metavar="SECONDS",
                   help="per-case wall-time limit (default: 60 s + 10 s per simulated second)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar (default: when stderr is a terminal)")
    p.set_defaults(func=sweep)

    p = sub.add_parser("tune", help="tune every controller by one rule (scipy.optimize through the sweep engine)",
                       description="Tune the gains of every controller of SCENARIO's plant at each line length by "
                                   "the rule of cosim/tune.py; write DIR/tuned.toml (rule, search, evaluations, "
                                   "chosen gains) and DIR/scenarios/<kind>_<length>m.toml. Exit status 0: every "
                                   "configuration met the rule's constraints, 1: some did not (the closest is "
                                   "written), 2: refused.")
    p.add_argument("scenario", help="scenario file, e.g. scenarios/turkseven_mss.toml")
    p.add_argument("--out", required=True, help="output directory (the simulations go to DIR/runs, resumable)")
    p.add_argument("--line-lengths", type=_floats, default=None, help="m, comma-separated (default: the scenario's)")
    p.add_argument("--kinds", type=lambda s: [k for k in s.split(",") if k], default=None,
                   help="controllers, comma-separated (default: every one registered for the plant)")
    p.add_argument("--workers", type=_jobs, default=None, help="parallel runs (default: the CPUs)")
    p.add_argument("--seed", type=int, default=0, help="seed of the search (default 0)")
    p.add_argument("--popsize", type=_jobs, default=2, help="differential evolution popsize (default 2)")
    p.add_argument("--maxiter", type=int, default=1, help="generations after the start (default 1)")
    p.set_defaults(func=tune)

    p = sub.add_parser("demo", help="both controllers, 10 m line, 1 Hz sine and a step: MSE table, comparison.png")
    p.add_argument("--out", default="out", help="output directory (default: out)")
    p.add_argument("--jobs", type=_jobs, default=None, help="parallel runs, >= 1 (default: min(4, CPUs))")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override applied to every run")
    p.set_defaults(func=demo)

    p = sub.add_parser("study", help="reproduce a paper's claims: DIR/report.html with a verdict per claim")
    studies = p.add_subparsers(dest="study", required=True)
    for name, (module, text) in STUDIES.items():
        q = studies.add_parser(name, help=text, description=text)
        importlib.import_module(module).add_arguments(q)
        q.set_defaults(func=study)

    sub.add_parser("export-ssp", add_help=False, help="write the actuator's component FMUs, wiring and parameters as "
                   "an SSP 1.0 package: python -m cosim export-ssp --out actuator.ssp --help")
    sub.add_parser("compare", add_help=False, help="tube comparison of a run's CSV with a reference CSV (exit 1 "
                   "when a signal leaves its tube): python -m cosim compare REF.csv RUN.csv --help")

    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
