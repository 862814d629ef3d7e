"""The `ltdsim` command: simulate, study, presets, benchmark, bench, serve, hash-key."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EXIT_INVALID = 2


def _cmd_simulate(args: argparse.Namespace) -> int:
    from engine import ConsistError, SimulationError, simulate

    try:
        text = sys.stdin.read() if args.file == "-" else Path(args.file).read_text(encoding="utf-8")
    except OSError as exc:
        print(f"ltdsim: cannot read {args.file}: {exc.strerror}", file=sys.stderr)
        return EXIT_INVALID
    except UnicodeDecodeError as exc:
        print(f"ltdsim: {args.file} is not UTF-8 text: {exc.reason}", file=sys.stderr)
        return EXIT_INVALID
    output = Path(args.output) if args.output else None
    if output is not None and not output.resolve().parent.is_dir():
        # Checked before the run, not after it.
        print(f"ltdsim: cannot write {output}: no folder {output.parent}", file=sys.stderr)
        return EXIT_INVALID
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        print(f"ltdsim: {args.file} is not valid JSON: {exc}", file=sys.stderr)
        return EXIT_INVALID
    try:
        result = simulate(data)
    except ConsistError as exc:
        print(f"ltdsim: {args.file}: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except SimulationError as exc:
        print(f"ltdsim: simulation failed: {exc}", file=sys.stderr)
        return 1
    air_brake = result.summary.get("air_brake")
    if air_brake is not None:
        # a line for the reader, on stderr: standard output stays the result JSON
        print(air_brake_line(air_brake), file=sys.stderr)
    out = json.dumps(result.to_dict(series=args.series), indent=None if args.series else 2)
    if output is not None:
        try:
            output.write_text(out + "\n", encoding="utf-8")
        except OSError as exc:
            print(f"ltdsim: cannot write {output}: {exc.strerror}", file=sys.stderr)
            return EXIT_INVALID
    else:
        print(out)
    return 0


def air_brake_line(air_brake: dict) -> str:
    """``air brake (pneumatic): front 270 m/s, onsets 0.04-5.46 s, max cylinder 380 kPa``
    from a result's summary["air_brake"] (null figures as "-")."""

    def figure(value: float | None, unit: str, digits: int) -> str:
        return "-" if value is None else f"{value:.{digits}f} {unit}"

    cylinder = max(air_brake["max_cylinder_kpa"], default=None)
    first, last = air_brake["first_onset_s"], air_brake["last_onset_s"]
    onsets = "-" if first is None else f"{first:.2f}-{last:.2f} s"
    return (
        f"air brake ({air_brake['model']}): front {figure(air_brake['front_speed_m_s'], 'm/s', 0)}"
        f", onsets {onsets}, max cylinder {figure(cylinder, 'kPa', 0)}"
    )


def _cmd_study(args: argparse.Namespace) -> int:
    """Run a study JSON file (docs/studies.md) and print its summary JSON (a calibration:
    its fit); ``--out`` writes the per-run table as CSV or Parquet."""
    from engine import ConsistError, studies

    out = Path(args.out) if args.out else None
    if out is not None and out.suffix not in (".csv", ".parquet"):
        print(f"ltdsim: --out {out}: the table is written as .csv or .parquet", file=sys.stderr)
        return EXIT_INVALID
    if out is not None and not out.resolve().parent.is_dir():
        print(f"ltdsim: cannot write {out}: no folder {out.parent}", file=sys.stderr)
        return EXIT_INVALID
    try:
        data = json.loads(Path(args.file).read_text(encoding="utf-8"))
    except OSError as exc:
        print(f"ltdsim: cannot read {args.file}: {exc.strerror}", file=sys.stderr)
        return EXIT_INVALID
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        print(f"ltdsim: {args.file} is not JSON text: {exc}", file=sys.stderr)
        return EXIT_INVALID
    try:
        built = studies.parse_study(data)
    except ConsistError as exc:
        print(f"ltdsim: {args.file}: {exc}", file=sys.stderr)
        return EXIT_INVALID
    if built.spec.kind == "calibration":
        # calibrate takes a built Study as well as its JSON; its annotation names only the JSON
        calibrated = studies.calibrate(built, workers=args.workers or 1)  # type: ignore[arg-type]
        print(json.dumps(calibrated, indent=2))
        return 0
    result = studies.study(built, workers=args.workers)
    if out is not None:
        try:
            if out.suffix == ".csv":
                result.table.to_csv(out, index=False)
            else:
                result.table.to_parquet(out, index=False)
        except OSError as exc:
            print(f"ltdsim: cannot write {out}: {exc.strerror}", file=sys.stderr)
            return EXIT_INVALID
    print(json.dumps(result.summary, indent=2))
    return 0


def _cmd_preset(args: argparse.Namespace) -> int:
    from engine import presets

    try:
        print(json.dumps(presets.load(args.name), indent=2))
    except KeyError as exc:
        print(f"ltdsim: {exc.args[0]}", file=sys.stderr)
        return EXIT_INVALID
    return 0


def _cmd_presets(args: argparse.Namespace) -> int:
    from engine import presets

    for name in presets.names():
        print(f"{name}\t{presets.load(name).get('name', '')}")
    return 0


def _cmd_benchmark(args: argparse.Namespace) -> int:
    """Run one train of the international LTD benchmark from its preset; print the
    figures the results paper compares, and with --out write the outputs as CSV."""
    from engine import presets, simulate
    from engine.presets import ltd_intl_2017 as benchmark

    if args.rebuild_presets is not None:
        data = Path(args.rebuild_presets) if args.rebuild_presets else None
        for train in benchmark.TRAINS:
            path = benchmark.write_preset(train, data)
            print(f"wrote {path}")
        return 0
    if args.train is None:
        print("ltdsim benchmark: give a train (1-4) or --rebuild-presets", file=sys.stderr)
        return EXIT_INVALID
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    consist = presets.load(benchmark.preset_name(args.train))
    if args.duration is not None:
        consist["scenario"]["duration_s"] = args.duration
        consist["scenario"]["max_duration_s"] = args.duration
    result = simulate(consist)
    figures = benchmark.figures(result, consist, args.train)
    if out is not None:
        for name, table in benchmark.output_tables(result, consist, args.train).items():
            table.to_csv(out / f"train{args.train}_{name}.csv", index=False, float_format="%.6g")
        (out / f"train{args.train}_figures.json").write_text(
            json.dumps(figures, indent=2) + "\n", encoding="utf-8"
        )
    print(json.dumps(figures, indent=2))
    return 0


def _source_checkout() -> Path | None:
    """The source checkout this app runs from (the folder holding app/ and tests/benchmarks/),
    or None for an installed copy, which ships no benchmarks."""
    root = Path(__file__).resolve().parents[1]
    return root if (root / "tests" / "benchmarks" / "__init__.py").is_file() else None


def _cmd_bench(args: argparse.Namespace) -> int:
    # The benchmarks live beside the product (tests/benchmarks), outside the installed
    # packages: importable from a source checkout only, whatever the install put on the path.
    root = _source_checkout()
    if root is None:
        print(
            "ltdsim bench: the benchmarks are in a source checkout only (tests/benchmarks); "
            "run it from a clone of the repository",
            file=sys.stderr,
        )
        return 2
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    from tests.benchmarks import long_trains, service_load, solver, studies

    if args.long_trains:
        return long_trains.run_long_train_bench(quick=args.quick, as_json=args.json)
    if args.study:
        # a study through the service on both backends against simulate_many
        return studies.run_study_bench(
            runs=args.runs or (200 if args.quick else 2000), workers=args.workers
        )
    if args.service:
        return service_load.run_service_bench(
            quick=args.quick,
            as_json=args.json,
            runs=args.runs,
            clients=args.clients,
            readers=args.readers,
            workers=args.workers,
            database_url=args.database_url,
        )
    return solver.run_bench(quick=args.quick, as_json=args.json)


def _cmd_serve(args: argparse.Namespace) -> int:
    from app.server import serve

    serve(host=args.host, port=args.port)
    return 0


def _cmd_hash_key(_args: argparse.Namespace) -> int:
    """The ``sha256:<hex>`` of the key on standard input, for LTDSIM_API_KEY_HASHES.

    From standard input, not an argument: a key on the command line stays in the shell's
    history and is visible to every user in the process list. One trailing newline (of
    ``echo`` or a terminal) is not part of the key."""
    import hashlib

    key = sys.stdin.buffer.read().removesuffix(b"\n").removesuffix(b"\r")
    if not key.strip():
        print("hash-key: no key on standard input", file=sys.stderr)
        return EXIT_INVALID
    print("sha256:" + hashlib.sha256(key).hexdigest())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ltdsim", description="Longitudinal dynamic forces in a braking train."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="run a consist JSON file and print the result JSON")
    p.add_argument("file", help="consist JSON file (- for standard input)")
    p.add_argument("--series", action="store_true", help="include the sampled time series")
    p.add_argument("-o", "--output", help="write the result here instead of standard output")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser(
        "study", help="run a study JSON file and print its summary JSON (docs/studies.md)"
    )
    p.add_argument("file", help="study JSON file")
    p.add_argument("--workers", type=int, help="processes (default: one per CPU)")
    p.add_argument("--out", help="write the per-run table here (.csv or .parquet)")
    p.set_defaults(func=_cmd_study)

    p = sub.add_parser("preset", help="print a shipped consist as JSON")
    p.add_argument("name")
    p.set_defaults(func=_cmd_preset)

    p = sub.add_parser("presets", help="list the shipped consists")
    p.set_defaults(func=_cmd_presets)

    p = sub.add_parser(
        "benchmark", help="run a train of the international LTD benchmark (docs/benchmark.md)"
    )
    p.add_argument("train", nargs="?", type=int, choices=(1, 2, 3, 4), help="train 1-4")
    p.add_argument(
        "--out", help="folder for the outputs as CSV (docs/benchmark-spec.md §11 layout)"
    )
    p.add_argument("--duration", type=float, help="simulated time [s] (default 5000)")
    p.add_argument(
        "--rebuild-presets",
        nargs="?",
        const="",
        metavar="DATA_DIR",
        help="write engine/presets/benchmark-t*.json from the benchmark's tables "
        "(default engine/data/ltd_intl_2017, shipped in the package)",
    )
    p.set_defaults(func=_cmd_benchmark)

    p = sub.add_parser("bench", help="benchmark the solvers (docs/performance.md)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--quick", action="store_true", help="one short round, to check it works")
    p.add_argument(
        "--service",
        action="store_true",
        help="load-test a real `ltdsim serve` against engine.simulate_many (tests.benchmarks.service_load)",
    )
    p.add_argument(
        "--study",
        action="store_true",
        help="a study of --runs paper runs (default 2000) through `ltdsim serve`, process "
        "pool and Dask, against engine.simulate_many (tests.benchmarks.studies)",
    )
    p.add_argument(
        "--long-trains",
        action="store_true",
        help="benchmark train 3 at 60 to 500 vehicles: steps, rejections and where they go "
        "(tests.benchmarks.long_trains, issue #26)",
    )
    p.add_argument("--runs", type=int, help="--service: distinct runs (default 100, quick 20)")
    p.add_argument("--clients", type=int, help="--service: submitting clients (default 4)")
    p.add_argument("--readers", type=int, help="--service: series readers (default 2, quick 1)")
    p.add_argument("--workers", type=int, help="--service: server workers (default: CPUs)")
    p.add_argument(
        "--database-url", help="--service: PostgreSQL URL (default: SQLite in a temp folder)"
    )
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("serve", help="start the REST service and dashboard")
    p.add_argument("--host", default=None, help="bind address (default from settings: 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="port (default from settings: 8000)")
    p.set_defaults(func=_cmd_serve)

    p = sub.add_parser(
        "hash-key", help="print the hash of an API key read from stdin, for LTDSIM_API_KEY_HASHES"
    )
    p.set_defaults(func=_cmd_hash_key)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
