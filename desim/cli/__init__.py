"""The ``desim`` command line.

Exit status: 0 success, 2 bad input (one message, no traceback), 1 an
unexpected error.

**Ending the process.** After a command that ran in this process alone
(:data:`QUICK_EXIT`), the ``desim`` script (:func:`entry`) skips the
interpreter's teardown, which frees every object and module one by one: with
Numba and SciPy loaded that is 0.2-0.3 s, a sixth of a mission's whole
``desim run``. As at a normal exit, the output streams are flushed and the
exit handlers (:mod:`atexit`) run first; then the process ends
(:func:`os._exit`). Every file desim writes is closed before its command
returns. The normal exit is kept when another thread or a child process is
still alive, or when a plugin's code was imported (an entry point or a
``"package.module:Name"`` reference), whose open files only the teardown would
flush. :func:`main`, called from Python, returns as before.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from desim.version import __version__

EXIT_OK, EXIT_ERROR, EXIT_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    """argparse that exits with 2 and one line on a usage error (as it does) but
    without printing the whole usage block twice."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_INPUT, f"desim: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="desim", description="Discrete-event simulator for multi-UAV missions.")
    p.add_argument("--version", action="version", version=f"desim {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run one scenario and write its run folder")
    r.add_argument("scenario", type=Path, help="scenario file (TOML)")
    r.add_argument("--seed", type=int, help="override scenario.seed")
    r.add_argument("--out", type=Path, help="run folder (default runs/<name>-<seed>/)")
    r.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="override a scenario value (repeatable)")
    r.add_argument("--quiet", action="store_true", help="print nothing on success")
    _limit_options(r)

    v = sub.add_parser("validate", help="check a scenario file and print its values in SI, "
                       "or a sweep file and every point of its grid")
    v.add_argument("scenario", type=Path, help="a scenario or sweep file (TOML)")
    v.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE")
    _limit_options(v)
    pr = sub.add_parser("plot-run", help="draw a run's trajectories and near misses as PNG")
    pr.add_argument("run_dir", type=Path, help="a run folder")
    pr.add_argument("--out", type=Path, help="file to write (default RUN_DIR/trajectories.png, "
                    "timeline.png, run.gif or uav-ID.png)")
    what = pr.add_mutually_exclusive_group()
    what.add_argument("--timeline", action="store_true",
                      help="draw the per-coalition timeline instead of the trajectories")
    what.add_argument("--animate", action="store_true",
                      help="write a GIF of the run (UAVs, radio links, scenario targets)")
    what.add_argument("--uav", type=int, metavar="ID",
                      help="draw that UAV's state against time (the flying wing: bank, "
                           "altitude, airspeed and surfaces, as Fig. 3.8)")
    vw = sub.add_parser("view", help="write a run's interactive viewer: one self-contained "
                        "HTML file (map, time slider, message floods, coalition timeline, trace)")
    vw.add_argument("run_dir", type=Path, help="a run folder")
    vw.add_argument("--out", type=Path, metavar="FILE.html",
                    help="file to write (default RUN_DIR/view.html)")
    tr = sub.add_parser("trace", help="print a run's coalitions, messages and relay depths")
    tr.add_argument("run_dir", type=Path, help="a run folder")
    tr.add_argument("--msg", type=int, metavar="N",
                    help="print message N's flood as a tree (hop, time, sender -> receiver, "
                         "relayed or why not)")
    _sweep_parsers(sub)
    sub.add_parser("compile", help="compile every kernel into the on-disk cache (once, after "
                   "installing: the first run then starts as fast as later ones)")
    return p


def _limit_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--max-memory", metavar="SIZE",
                   help="memory a run may plan for, e.g. 8G (default: a quarter of this "
                        "machine's)")
    p.add_argument("--max-work", metavar="UAV_TICKS",
                   help="work a run may plan for, in UAV-ticks (default 1e10)")


def _limits(args: argparse.Namespace):
    from desim.scenarios.budget import Limits, parse_size, parse_work

    mem = parse_size(args.max_memory, "--max-memory") if args.max_memory else 0.0
    work = parse_work(args.max_work, "--max-work") if args.max_work else 0.0
    return Limits(memory=mem, work=work)


def _sweep_parsers(sub: Any) -> None:
    w = sub.add_parser("worker", help="start a Dask worker for `desim sweep --scheduler`, "
                       "with NumPy on the code `desim run` uses (as `dask worker`, whose "
                       "options follow)")
    w.add_argument("dask_args", nargs=argparse.REMAINDER, metavar="SCHEDULER [OPTION ...]",
                   help="the scheduler's address and any `dask worker` options")
    s = sub.add_parser("sweep", help="run a sweep file's grid x seeds; one result row per run")
    s.add_argument("sweep", type=Path, help="sweep file (TOML)")
    where = s.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="local worker processes (default: CPU count; 0: in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on a Dask cluster, e.g. tcp://127.0.0.1:8786 or tls://host:port "
                            "(it runs whatever it is sent: connect only to schedulers you "
                            "trust)")
    s.add_argument("--tls-ca-file", metavar="FILE", help="CA certificate for a tls:// scheduler")
    s.add_argument("--tls-cert", metavar="FILE", help="client certificate for a tls:// scheduler")
    s.add_argument("--tls-key", metavar="FILE", help="client key for a tls:// scheduler")
    s.add_argument("--out", type=Path, default=Path("results"),
                   help="results root (default results/); rows go to OUT/<sweep name>/")
    s.add_argument("--keep-runs", action="store_true",
                   help="also write every run folder under OUT/<sweep name>/runs/")
    s.add_argument("--flush-every", type=float, default=2.0, metavar="SECONDS",
                   help="write finished rows at least this often (default 2; 0: every run)")
    _limit_options(s)
    rs = sub.add_parser("results", help="print a sweep's mean, std and 95%% CI per grid point")
    rs.add_argument("dir", type=Path, help="results folder (results/<sweep name>/)")
    rs.add_argument("--metric", dest="metrics", action="append", metavar="NAME",
                    help="only this metric (repeatable)")
    rs.add_argument("--csv", action="store_true", help="print CSV instead of a table")
    pl = sub.add_parser("plot", help="draw a sweep metric's mean and 95%% CI against a grid key")
    pl.add_argument("dir", type=Path, help="results folder (results/<sweep name>/)")
    pl.add_argument("--x", required=True, metavar="KEY", help="grid key on the x axis")
    pl.add_argument("--y", required=True, metavar="METRIC", help="metric on the y axis")
    pl.add_argument("--hue", metavar="KEY", help="grid key: one line per value")
    pl.add_argument("--where", action="append", default=[], metavar="KEY=VALUE",
                    help="fix another grid key (repeatable)")
    pl.add_argument("--out", type=Path, help="PNG to write (default DIR/<y>-vs-<x>.png)")


def _load(args: argparse.Namespace):
    import desim.scenarios

    overrides = desim.scenarios.parse_overrides(args.overrides)
    if getattr(args, "seed", None) is not None:
        overrides["scenario.seed"] = args.seed
    return desim.scenarios.load(args.scenario, overrides)


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _cmd_run(args: argparse.Namespace) -> int:
    from desim.scenarios import execute as run

    sc = _load(args)
    out = args.out or Path("runs") / f"{sc.name}-{sc.seed}"
    res = run(sc, out, limits=_limits(args))
    if not args.quiet:
        rows = [(k, v) for k, v in res.summary.items()
                if not isinstance(v, dict) and k not in ("parameters", "overrides")]
        width = max(len(k) for k, _ in rows)
        print(f"{sc.name} (seed {sc.seed}) -> {res.path}")
        for k, v in rows:
            print(f"  {k:<{width}}  {_fmt(v)}")
    return EXIT_OK


def _is_sweep_file(path: Path) -> bool:
    """Whether ``path`` reads as TOML with a ``[sweep]`` table (anything else goes to the
    scenario loader, which reports what is wrong with it)."""
    import tomllib

    try:
        return isinstance(tomllib.loads(path.read_bytes().decode("utf-8")).get("sweep"), dict)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False


def _validate_sweep(args: argparse.Namespace) -> int:
    from desim.errors import ScenarioError
    from desim.sweeps.spec import load_sweep

    if args.overrides:
        raise ScenarioError(str(args.scenario), "--set", "no --set with a sweep file (its "
                            "[grid] says what varies)", args.overrides[0])
    sw = load_sweep(args.scenario, _limits(args))
    print(f"{args.scenario}: valid sweep {sw.name!r} of {sw.scenario_path.name}: "
          f"{sw.n_points} grid points x {len(sw.seeds)} seeds = {sw.n_jobs} runs, "
          "every point checked")
    for axis in sw.axes:
        if len(axis) > 1:
            print(f"  linked, {len(sw.grid[axis[0]])} values stepping together:")
        for k in axis:
            unit = f" [{sw.units[k]}]" if sw.units.get(k) else ""
            indent = "    " if len(axis) > 1 else "  "
            print(f"{indent}{k}{unit} = {', '.join(_fmt(v) for v in sw.grid[k])}")
    print(f"  metrics = {', '.join(sw.metrics)}")
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    from desim.scenarios import budget

    if _is_sweep_file(args.scenario):
        return _validate_sweep(args)
    sc = _load(args)
    limits = _limits(args)
    est = budget.check(sc, limits)
    print(f"{args.scenario}: valid {sc.kind.name} scenario (values in SI units)")
    limit = limits.work
    if not est.bounded:
        work = f"up to {est.work:.3g} UAV-ticks"
    elif est.worst > limit:  # the whole upper bound would take longer than the limit
        work = (f"bounded while it runs: stopped at {limit:.3g} UAV-ticks if it gets there "
                f"(scenario.duration, an upper bound, would allow {est.worst:.3g})")
    else:
        work = (f"bounded while it runs: up to {est.worst:.3g} UAV-ticks "
                "(scenario.duration is an upper bound)")
    print(f"  plan: about {budget.human_bytes(est.memory)} of memory, {work}")
    for sec, vals in sc.si.items():
        if isinstance(vals, list):
            print(f"  [[{sec}]] x {len(vals)}")
            continue
        for k, v in vals.items():
            print(f"  {sec}.{k} = {_fmt(v)}")
    return EXIT_OK


def _cmd_plot_run(args: argparse.Namespace) -> int:
    from desim.errors import ScenarioError
    from desim.plots.runs import plot_run

    if args.timeline:
        from desim.analysis import is_run_dir
        from desim.plots.timeline import plot_timeline

        if not is_run_dir(args.run_dir):
            raise ScenarioError(str(args.run_dir), "", "a run folder with trace.parquet")
        print(plot_timeline(args.run_dir, args.out))
        return EXIT_OK
    if not (args.run_dir / "states.parquet").is_file():
        raise ScenarioError(str(args.run_dir), "", "a run folder with states.parquet")
    try:
        if args.animate:
            from desim.plots.timeline import animate_run

            out = animate_run(args.run_dir, args.out)
        elif args.uav is not None:
            from desim.plots.runs import plot_uav

            try:
                out = plot_uav(args.run_dir, args.uav, args.out)
            except KeyError as exc:
                raise ScenarioError(str(args.run_dir), "--uav",
                                    f"a UAV the run sampled ({exc.args[0]})", args.uav) from None
        else:
            out = plot_run(args.run_dir, args.out)
    except FileNotFoundError as exc:
        raise ScenarioError(str(args.run_dir), "", f"fleet samples to draw ({exc})") from None
    print(out)
    return EXIT_OK


def _cmd_view(args: argparse.Namespace) -> int:
    from desim.viewer import write_page

    print(write_page(args.run_dir, args.out))
    return EXIT_OK


def _cmd_trace(args: argparse.Namespace) -> int:
    from desim.analysis import flood_tree, is_run_dir, load, report
    from desim.errors import RunFolderError

    if not is_run_dir(args.run_dir):
        raise RunFolderError(str(args.run_dir), "", "a run folder with trace.parquet and "
                             "summary.json")
    run = load(args.run_dir)
    print(report(run) if args.msg is None else flood_tree(run.trace, args.msg))
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace) -> int:
    from desim.errors import ScenarioError
    from desim.runfolder import check_writable
    from desim.sweeps.executors import check_address, tls_security
    from desim.sweeps.runner import run_sweep
    from desim.sweeps.spec import load_sweep

    if args.workers is not None and args.workers < 0:
        raise ScenarioError("--workers", "", "a number of processes >= 0", args.workers)
    security = tls_security(args.tls_ca_file, args.tls_cert, args.tls_key)
    if args.scheduler is not None:
        check_address(args.scheduler)
        if args.scheduler.startswith("tls://") and security is None:
            raise ScenarioError("--scheduler", "", "--tls-ca-file, --tls-cert and --tls-key "
                                "with a tls:// address", args.scheduler)
    sweep = load_sweep(args.sweep, _limits(args))
    check_writable(args.out / sweep.name)
    report = run_sweep(sweep, args.out, workers=args.workers,
                       scheduler=args.scheduler, keep_runs=args.keep_runs,
                       flush_every=max(0.0, args.flush_every), security=security)
    print(report.line())
    for err, n in report.errors.most_common(5):
        print(f"  {n} run{'s' if n > 1 else ''} failed: {err}", file=sys.stderr)
    return EXIT_ERROR if report.failed else EXIT_OK


def _cmd_results(args: argparse.Namespace) -> int:
    from desim.errors import ScenarioError
    from desim.sweeps.aggregate import aggregate, to_long
    from desim.sweeps.store import failed, read_results

    df = read_results(args.dir)
    metrics = args.metrics or df.attrs["metrics"]
    for m in metrics:
        if m not in df.attrs["metrics"]:
            raise ScenarioError(str(args.dir), "--metric",
                                "one of the metrics " + ", ".join(df.attrs["metrics"]), m)
    agg = aggregate(df, metrics)
    if args.csv:
        print(agg.to_csv(index=False), end="")
        return EXIT_OK
    print(f"{df.attrs['sweep']}: {len(df)} runs, {len(agg)} grid points, "
          f"{int(failed(df).sum())} failed (mean, std, 95% CI half-width)")
    table = to_long(agg, metrics)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}") if len(table) else
          "  (no runs yet)")
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from desim.errors import ScenarioError
    from desim.plots.sweeps import plot_sweep
    from desim.scenarios.loader import parse_value

    where = {}
    for item in args.where:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError("--where", item, "KEY=VALUE")
        where[key.strip()] = parse_value(value.strip())
    print(plot_sweep(args.dir, args.x, args.y, hue=args.hue, where=where, out=args.out))
    return EXIT_OK


def _cmd_worker(args: argparse.Namespace) -> int:
    """``dask worker`` in this process's place, started after ``import desim``.

    ``dask worker`` imports NumPy before anything imports ``desim``, so on a CPU
    with AVX-512 its NumPy would keep its AVX-512 routines and the jobs of a
    sweep made by ``desim sweep`` refuse to run there (:mod:`desim.simd`). This
    process imported ``desim`` first, which set ``NPY_DISABLE_CPU_FEATURES``
    in its environment; the worker inherits it.
    """
    import os

    if not args.dask_args:
        print("desim: worker: expected the scheduler's address (e.g. tcp://127.0.0.1:8786) "
              "or `dask worker` options (e.g. --scheduler-file FILE)", file=sys.stderr)
        return EXIT_INPUT
    cmd = [sys.executable, "-m", "dask", "worker", *args.dask_args]
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(sys.executable, cmd)
    return EXIT_ERROR  # pragma: no cover - execv does not return


def _cmd_compile(args: argparse.Namespace) -> int:
    from desim.scenarios.warmup import warm_up

    print(warm_up().line())
    return EXIT_OK


COMMANDS = {"compile": _cmd_compile, "run": _cmd_run, "validate": _cmd_validate,
            "plot-run": _cmd_plot_run, "trace": _cmd_trace, "sweep": _cmd_sweep,
            "results": _cmd_results, "plot": _cmd_plot, "view": _cmd_view,
            "worker": _cmd_worker}


def _show_warning(message: Warning | str, category: type[Warning], filename: str,
                  lineno: int, file: Any = None, line: str | None = None) -> None:
    """A warning as the command line shows it: one line, ``desim: warning: ...``."""
    from desim.errors import one_line

    print(f"desim: warning: {one_line(str(message))}", file=sys.stderr)


#: Commands that leave nothing running when they return (no worker, server or
#: child process), after which :func:`entry` may end the process at once.
QUICK_EXIT = frozenset({"compile", "plot", "plot-run", "results", "run", "trace", "validate"})

_command: str | None = None  # the command :func:`main` ran last in this process


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    global _command
    argv = list(sys.argv[1:] if argv is None else argv)
    _command = None
    if argv[:1] == ["worker"] and not {"-h", "--help"} & set(argv[1:2]):
        # everything after `worker` is `dask worker`'s, options first or not
        return _cmd_worker(argparse.Namespace(dask_args=argv[1:]))
    args = _parser().parse_args(argv)
    import warnings

    _command = args.command
    with warnings.catch_warnings():  # (restores the caller's display on return)
        warnings.showwarning = _show_warning
        return _run_command(args)


def entry() -> NoReturn:
    """The ``desim`` console script and ``python -m desim``: :func:`main`, then the
    process ends, at once after a :data:`QUICK_EXIT` command (module notes)."""
    code = main()
    if _command in QUICK_EXIT:
        quick_exit(code)
    sys.exit(code)


def _alone() -> bool:
    """Whether nothing but this thread runs and no plugin code was imported."""
    import threading

    from desim.registry import plugins_loaded

    if threading.active_count() > 1 or plugins_loaded():
        return False
    mp = sys.modules.get("multiprocessing")
    return mp is None or not mp.active_children()


def quick_exit(code: int) -> NoReturn:
    """End the process with status ``code`` without the interpreter's teardown:
    flush the output streams, run the exit handlers, then :func:`os._exit`. Falls
    back to :func:`sys.exit` when :func:`_alone` says something else may still need
    the teardown, or when a stream cannot be flushed (a closed pipe)."""
    import atexit
    import os

    if not _alone():
        sys.exit(code)
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        atexit._run_exitfuncs()  # as at a normal exit (coverage, logging, finalizers)
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # nowhere to write: the normal path reports it
        sys.exit(code)
    os._exit(code)


def _run_command(args: argparse.Namespace) -> int:
    from desim.errors import InputError, one_line

    try:
        return COMMANDS[args.command](args)
    except InputError as exc:  # one line, whatever characters the input held
        print(f"desim: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # output piped into `head` and the like: not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except KeyboardInterrupt:
        print("desim: interrupted", file=sys.stderr)
        return 130
    except Exception:  # unexpected: show where
        traceback.print_exc()
        return EXIT_ERROR


if __name__ == "__main__":  # pragma: no cover
    entry()
