"""The ``desim`` command line.

Exit status: 0 success, 2 bad input (one message, no traceback), 1 an
unexpected error.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import desim

EXIT_OK, EXIT_ERROR, EXIT_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    """argparse that exits with 2 and one line on a usage error (as it does) but
    without printing the whole usage block twice."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_INPUT, f"desim: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="desim", description="Discrete-event simulator for multi-UAV missions.")
    p.add_argument("--version", action="version", version=f"desim {desim.__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run one scenario and write its run folder")
    r.add_argument("scenario", type=Path, help="scenario file (TOML)")
    r.add_argument("--seed", type=int, help="override scenario.seed")
    r.add_argument("--out", type=Path, help="run folder (default runs/<name>-<seed>/)")
    r.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="override a scenario value (repeatable)")
    r.add_argument("--quiet", action="store_true", help="print nothing on success")

    v = sub.add_parser("validate", help="check a scenario file and print its values in SI")
    v.add_argument("scenario", type=Path)
    v.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE")
    pr = sub.add_parser("plot-run", help="draw a run's trajectories and near misses as PNG")
    pr.add_argument("run_dir", type=Path, help="a run folder")
    pr.add_argument("--out", type=Path, help="PNG to write (default RUN_DIR/trajectories.png)")
    return p


def _load(args: argparse.Namespace):
    import scenarios

    overrides = scenarios.parse_overrides(args.overrides)
    if getattr(args, "seed", None) is not None:
        overrides["scenario.seed"] = args.seed
    return scenarios.load(args.scenario, overrides)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _cmd_run(args: argparse.Namespace) -> int:
    from desim.run import run

    sc = _load(args)
    out = args.out or Path("runs") / f"{sc.name}-{sc.seed}"
    res = run(sc, out)
    if not args.quiet:
        rows = [(k, v) for k, v in res.summary.items()
                if not isinstance(v, dict) and k not in ("parameters", "overrides")]
        width = max(len(k) for k, _ in rows)
        print(f"{sc.name} (seed {sc.seed}) -> {res.out}")
        for k, v in rows:
            print(f"  {k:<{width}}  {_fmt(v)}")
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    sc = _load(args)
    print(f"{args.scenario}: valid {sc.kind.name} scenario (values in SI units)")
    for sec, vals in sc.si.items():
        if isinstance(vals, list):
            print(f"  [[{sec}]] x {len(vals)}")
            continue
        for k, v in vals.items():
            print(f"  {sec}.{k} = {_fmt(v)}")
    return EXIT_OK


def _cmd_plot_run(args: argparse.Namespace) -> int:
    from desim.plots import plot_run
    from scenarios.errors import ScenarioError

    if not (args.run_dir / "states.parquet").is_file():
        raise ScenarioError(str(args.run_dir), "", "a run folder with states.parquet")
    try:
        out = plot_run(args.run_dir, args.out)
    except FileNotFoundError as exc:
        raise ScenarioError(str(args.run_dir), "", f"fleet samples to draw ({exc})") from None
    print(out)
    return EXIT_OK


COMMANDS = {"run": _cmd_run, "validate": _cmd_validate, "plot-run": _cmd_plot_run}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``desim`` console script; returns the exit status."""
    args = _parser().parse_args(argv)
    from scenarios.errors import ScenarioError

    try:
        return COMMANDS[args.command](args)
    except ScenarioError as exc:
        print(f"desim: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("desim: interrupted", file=sys.stderr)
        return 130
    except Exception:  # unexpected: show where
        traceback.print_exc()
        return EXIT_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
