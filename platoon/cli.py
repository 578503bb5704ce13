"""The ``platoon`` command line: a thin door onto :func:`platoon.run.run`."""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

from tqdm import tqdm

from platoon.backends import BACKENDS
from platoon.controllers import CONTROLLERS
from platoon.errors import PlatoonError, RunStopped, ScenarioError
from platoon.results import write_run_folder
from platoon.run import run
from platoon.scenario.builtins import builtin_titles
from platoon.scenario.kinds import KINDS, kind_entry
from platoon.scenario.limits import Limits
from platoon.scenario.load import load_scenario, parse_value
from platoon.scenario.platoon import ALWAYS_FAIL, SAFETY_CONDITIONS
from platoon.statuses import RunStatus

EXIT_OK, EXIT_RUN_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
PROGRESS_LINE_EVERY_S = 30.0  # [s] of wall time between progress lines where standard error is not a terminal


class _TqdmHandler(logging.Handler):
    """Log lines that do not tear a progress bar apart."""

    def emit(self, record: logging.LogRecord) -> None:
        tqdm.write(self.format(record), file=sys.stderr)


def _overrides(pairs: Sequence[str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for pair in pairs:
        path, sep, value = pair.partition("=")
        if not sep or not path:
            raise ScenarioError([("", f"--set {pair!r}: expected PATH=VALUE, e.g. vehicles.0.tau=0.71")])
        out[path.strip()] = parse_value(value)
    return out


def _limits(args: argparse.Namespace) -> Limits | None:
    """This machine's budget for one run (:meth:`Limits.for_this_machine`), or none with ``--no-limits``."""
    return None if args.no_limits else Limits.for_this_machine(lift="--no-limits lifts the limits")


def _refuse_unwritable(folder: Path) -> None:
    """Refuse an ``--out`` that cannot hold a run's files, before any work, so that none is lost to it.

    Raises
    ------
    PlatoonError
        Saying why (a usage error: exit 2).
    """
    if folder.exists() and not folder.is_dir():
        raise PlatoonError(f"--out: {folder} is a file, not a folder")
    parent = folder
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise PlatoonError(f"--out: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PlatoonError(f"--out: {parent} is not writable")


@contextlib.contextmanager
def _first_ctrl_c_stops(stop: list[bool]) -> Iterator[None]:
    """The first Ctrl-C sets ``stop`` (the run ends at its next sample and keeps what it has); a second one
    interrupts at once, as Ctrl-C always does."""

    def first(signum: int, frame: object) -> None:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        stop.append(True)
        tqdm.write("platoon: stopping at the next sample, keeping what ran (Ctrl-C again: stop now)", file=sys.stderr)

    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers belong to the main thread; elsewhere Ctrl-C is not this call's to catch
        return
    previous = signal.signal(signal.SIGINT, first)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _cmd_list(args: argparse.Namespace) -> int:
    if args.what == "sweeps":
        from platoon.batch.sweep import builtin_sweeps, read_sweep

        rows = [(name, str(read_sweep(name)[0].get("title", ""))) for name in builtin_sweeps()]
    elif args.what == "scenarios":
        rows = [(name, title) for name, title in builtin_titles().items()]
    elif args.what == "kinds":
        rows = [(name, entry.description) for name, entry in KINDS.items()]
    elif args.what == "backends":
        rows = [(entry.kind, entry.name, entry.description) for _, entry in BACKENDS.items()]
    elif args.what == "networks":
        from platoon.backends.sumo.networks import available, network

        rows = [
            (name, str(network(name).net_file.parent), " ".join(sorted(network(name).routes))) for name in available()
        ]
    else:
        rows = [(name, entry.description) for name, entry in CONTROLLERS.items()]
    for row in rows:
        print("\t".join(row))
    return EXIT_OK


def _cmd_gains(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, _overrides(args.set), limits=_limits(args))
    kind = kind_entry(scenario.kind)
    print(json.dumps(kind.design(kind.assemble(scenario)), indent=2))
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    overrides = _overrides(args.set)
    if args.fail_on is not None:
        overrides["metrics.fail_on"] = [c.strip() for c in args.fail_on.split(",") if c.strip()]
    scenario = load_scenario(args.scenario, overrides, backend=args.backend, limits=_limits(args))
    out = Path(args.out) if args.out else Path("runs") / f"{scenario.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    _refuse_unwritable(out)
    # shutil honours COLUMNS/LINES and falls back where a terminal reports a zero size,
    # which would make tqdm draw nothing.
    size = shutil.get_terminal_size()
    stop: list[bool] = []
    with (
        _first_ctrl_c_stops(stop),
        tqdm(
            total=scenario.duration,
            unit="s",
            desc=scenario.name,
            disable=not sys.stderr.isatty(),
            ncols=size.columns,
            nrows=size.lines,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]",
            file=sys.stderr,
        ) as bar,
    ):
        lines = _ProgressLines(scenario.name, scenario.duration) if bar.disable else None

        def progress(t: float) -> None:
            bar.update(t - bar.n)
            if lines is not None:
                lines(t)
            if stop:
                raise RunStopped(f"stopped by Ctrl-C at t = {t:.6g} s")

        # A comparison writes its sub-runs as they end; a single run is written once it is known not to be
        # refused, so that a refusal, like an invalid scenario, is a usage error that leaves no folder.
        single = not scenario.variants()
        result = run(scenario, out=None if single else out, plots=not args.no_plots, progress=progress)
    if single and result.status == RunStatus.REFUSED:
        print(f"platoon: error: {result.message}", file=sys.stderr)
        return EXIT_USAGE
    if single:
        write_run_folder(result, out, plots=not args.no_plots)
    m = result.metrics
    print(f"{scenario.name}: {result.status} on backend {scenario.backend} in {m['wall_time_s']:.2f} s")
    if result.message:
        print(f"  {result.message}")
    for line in kind_entry(scenario.kind).summary(m):
        print(line)
    print(f"  run folder: {out}")
    if m.get("plots"):
        print(f"  plots:      {out / 'plots'} ({', '.join(m['plots'])})")
    if m.get("plot_error"):
        print(f"  plots:      not drawn: {m['plot_error']}")
    if result.status == RunStatus.CANCELLED:
        return EXIT_INTERRUPTED
    return EXIT_OK if result.status == RunStatus.SUCCEEDED else EXIT_RUN_FAILED


class _ProgressLines:
    """Where no bar is drawn (a CI log, a file): a line of simulated time and ETA every
    :data:`PROGRESS_LINE_EVERY_S`, so that a long run is seen to move."""

    def __init__(self, name: str, duration: float) -> None:
        self.name, self.duration = name, duration
        self.start = self.last = time.monotonic()

    def __call__(self, t: float) -> None:
        now = time.monotonic()
        if now - self.last < PROGRESS_LINE_EVERY_S:
            return
        self.last = now
        elapsed = now - self.start
        eta = f", ETA {elapsed * (self.duration - t) / t:.0f} s" if t > 0 else ""
        print(
            f"{self.name}: {t:.6g}/{self.duration:g} s simulated in {elapsed:.0f} s{eta}", file=sys.stderr, flush=True
        )


def _stored_scenario(scenario_id: str) -> dict | None:
    """A scenario stored in the service's database (``PLATOON_DATABASE_URL``, else its SQLite file), if any."""
    from pydantic import ValidationError

    from services import crud
    from services.core.config import Settings
    from services.core.db import make_engine

    try:
        settings = Settings()
    except ValidationError:
        return None
    if settings.url.startswith("sqlite") and not settings.data_dir.exists():
        return None  # no service has stored anything here; do not create its folder by looking
    row = crud.get_scenario(engine=make_engine(settings.url), scenario_id=scenario_id)
    return None if row is None else json.loads(row.body)


def _cmd_batch(args: argparse.Namespace) -> int:
    from platoon.batch import load_sweep, run_batch

    if args.workers is not None and args.workers < 1:
        print("platoon: error: --workers: at least 1", file=sys.stderr)
        return EXIT_USAGE
    if args.retries < 0:
        print("platoon: error: --retries: not negative", file=sys.stderr)
        return EXIT_USAGE
    plan = load_sweep(args.sweep, stored=_stored_scenario, limits=_limits(args))
    out = Path(args.out) if args.out else Path("batches") / plan.spec.name
    _refuse_unwritable(out)
    points = len({t.point for t in plan.tasks})
    print(
        f"{plan.spec.name}: {len(plan.tasks)} tasks ({points} points x {len(plan.spec.seed_values())} seeds), "
        f"{len(plan.unique())} simulations, into {out}",
        flush=True,
    )
    outcome = run_batch(
        plan,
        out,
        workers=args.workers,
        scheduler=args.scheduler,
        retries=args.retries,
        keep_runs=args.keep_runs,
        plots=not args.no_plots,
        progress=True,
    )
    counts = ", ".join(f"{n} {status}" for status, n in sorted(outcome.counts().items()))
    print(f"  tasks: {counts}")
    print(f"  ran {outcome.ran}, found {outcome.skipped} done, in {outcome.wall_time_s:.1f} s")
    print(f"  results: {out / 'results.csv'} (and .parquet), per point: {out / 'summary.csv'}")
    if outcome.plot_error:
        print(f"  plots: not drawn: {outcome.plot_error}")
    if outcome.interrupted:
        print("  interrupted: run the same command again to finish what is missing", file=sys.stderr)
        return EXIT_INTERRUPTED
    if outcome.lost:
        print(f"  {outcome.lost} simulations lost their worker past --retries: run again to retry them")
        return EXIT_RUN_FAILED
    if outcome.unwritten:
        print(f"  {outcome.unwritten} run folders not written (run_folder_error): run again to write them")
        return EXIT_RUN_FAILED
    return EXIT_OK


def _float_list(text: str | None) -> list[float] | str | None:
    """Numbers separated by commas; the text itself where one is not a number (the options' model refuses it)."""
    if text is None:
        return None
    try:
        return [float(x) for x in text.replace(",", " ").split()]
    except ValueError:
        return text


def _cmd_analyse(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from platoon.analysis.report import AnalyseOptions, analyse, lines

    try:
        options = AnalyseOptions(
            frequency=args.frequency,
            periods=_float_list(args.periods),
            delays=_float_list(args.delays),
            time_domain=not args.no_time_domain,
            measure=args.measure,
        )
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        option = "--" + str(err["loc"][0]).replace("_", "-") if err["loc"] else "options"
        print(f"platoon: error: {option}: {err['msg'].removeprefix('Value error, ')}", file=sys.stderr)
        return EXIT_USAGE
    scenario = load_scenario(args.scenario, _overrides(args.set), backend=args.backend, limits=_limits(args))
    if args.out:
        _refuse_unwritable(Path(args.out))
    if scenario.kind != "platoon":
        print(f"platoon: error: SCENARIO: analyse takes a platoon scenario, not a {scenario.kind} one", file=sys.stderr)
        return EXIT_USAGE
    result = analyse(scenario, options)
    if args.out:
        result.document["files"] = result.write(Path(args.out))
    if args.json:
        print(json.dumps(result.document, indent=2))
    else:
        for line in lines(result.document):
            print(line)
        if args.out:
            print(f"  written to {args.out}: {', '.join(result.document['files'])}")
    return EXIT_OK


def _cmd_serve(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from services.core.config import Settings
    from services.main import serve

    try:
        settings = Settings()
    except ValidationError as exc:
        for err in exc.errors(include_url=False):
            name = "PLATOON_" + "_".join(str(p) for p in err["loc"]).upper()
            print(f"platoon: error: {name}: {err['msg'].removeprefix('Value error, ')}", file=sys.stderr)
        return EXIT_USAGE
    print(
        f"platoon service on http://{args.host}:{args.port} (data in {settings.data_dir}, {settings.workers} workers)",
        flush=True,
    )
    serve(settings, args.host, args.port)
    return EXIT_OK


def _cmd_bench(args: argparse.Namespace) -> int:
    from platoon.bench import BENCHMARKS

    return BENCHMARKS[args.name](as_json=args.json)


def parser() -> argparse.ArgumentParser:
    """The argument parser (also used to document the commands)."""
    from platoon.bench import BENCHMARKS

    p = argparse.ArgumentParser(prog="platoon", description="Cooperative platoons and formation control.")
    p.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = p.add_subparsers(dest="command", required=True)

    ls = sub.add_parser("list", help="built-in scenarios (name and title), or what the registries hold")
    ls.add_argument(
        "what",
        nargs="?",
        default="scenarios",
        choices=("scenarios", "sweeps", "kinds", "backends", "controllers", "networks"),
    )
    ls.set_defaults(func=_cmd_list)

    set_help = "override a scenario field by dotted path, e.g. vehicles.0.tau=0.71 (repeatable)"
    no_limits_help = (
        "lift the budget of one run (integration steps, recorded samples within half this machine's "
        "memory, graph events) that refuses a scenario before it is validated"
    )
    r = sub.add_parser("run", help="run a scenario (file or built-in name) into a run folder")
    r.add_argument("scenario", help="scenario file (YAML/JSON) or built-in name")
    r.add_argument("--backend", help="simulation backend (default: the scenario's)")
    r.add_argument("--out", help="run folder (default: runs/NAME-TIMESTAMP)")
    r.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help=set_help)
    r.add_argument("--no-plots", action="store_true", help="do not write plots/*.png")
    r.add_argument("--no-limits", action="store_true", help=no_limits_help)
    r.add_argument(
        "--fail-on",
        metavar="CONDITIONS",
        help=f"comma-separated safety conditions that end the run unsafe (exit 1): {', '.join(SAFETY_CONDITIONS)}; "
        f"{', '.join(ALWAYS_FAIL)} always do",
    )
    r.set_defaults(func=_cmd_run)

    g = sub.add_parser("gains", help="designed gains as JSON")
    g.add_argument("scenario")
    g.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help=set_help)
    g.add_argument("--no-limits", action="store_true", help=no_limits_help)
    g.set_defaults(func=_cmd_gains)

    an = sub.add_parser("analyse", help="string-stability verdicts: frequency domain, sampled-data V2V, time domain")
    an.add_argument("scenario", help="platoon scenario file (YAML/JSON) or built-in name")
    an.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help=set_help)
    an.add_argument("--backend", help="backend of the time-domain runs (default: the scenario's)")
    an.add_argument("--json", action="store_true", help="print one JSON document instead of text")
    an.add_argument("--out", help="folder for analysis.json and the plots (bode.png, sampled_map.png, ...)")
    an.add_argument("--frequency", type=float, metavar="HZ", help="the sinusoidal disturbance's frequency [Hz]")
    an.add_argument("--periods", metavar="T,...", help="beacon periods of the sampled-data map [s]")
    an.add_argument("--delays", metavar="D,...", help="delays of the sampled-data map [s]")
    an.add_argument("--measure", help="the verdict's measure: gap_error (default), spacing_error or acceleration")
    an.add_argument("--no-time-domain", action="store_true", help="skip the simulated disturbances")
    an.add_argument("--no-limits", action="store_true", help=no_limits_help)
    an.set_defaults(func=_cmd_analyse)

    bt = sub.add_parser("batch", help="run a sweep of scenarios (grid, zip, list, random, seeds) into one table")
    bt.add_argument("sweep", help="sweep file (YAML/JSON) or built-in sweep name (platoon list sweeps)")
    bt.add_argument("--out", help="batch folder; running into it again skips what is done (default: batches/NAME)")
    bt.add_argument("--workers", type=int, help="worker processes (default: this machine's cores)")
    bt.add_argument(
        "--scheduler",
        metavar="ADDRESS|local",
        help="run on Dask: a scheduler's address (tcp://...), or 'local' for a LocalCluster of --workers processes",
    )
    bt.add_argument("--retries", type=int, default=1, help="tries again for a task whose worker died (default 1)")
    bt.add_argument("--keep-runs", action="store_true", help="write each task's run folder (with plots) to OUT/runs")
    bt.add_argument("--no-plots", action="store_true", help="do not write the summary plots (OUT/plots)")
    bt.add_argument("--no-limits", action="store_true", help=no_limits_help)
    bt.set_defaults(func=_cmd_batch)

    s = sub.add_parser("serve", help="the REST service on embedded defaults (SQLite, local workers)")
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--port", type=int, default=8000)
    s.set_defaults(func=_cmd_serve)

    b = sub.add_parser("bench", help="performance comparisons, ratios measured in one run")
    b.add_argument("name", choices=BENCHMARKS.names())
    b.add_argument("--json", action="store_true", help="print JSON instead of a table")
    b.set_defaults(func=_cmd_bench)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``platoon`` console script; returns the exit code."""
    args = parser().parse_args(argv)
    handler = _TqdmHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s: %(message)s"))
    root = logging.getLogger("platoon")
    root.handlers[:] = [handler]
    root.setLevel(logging.DEBUG if args.verbose else logging.INFO)
    root.propagate = False
    try:
        return args.func(args)
    except PlatoonError as exc:
        print(f"platoon: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("platoon: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
