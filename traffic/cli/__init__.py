"""The traffic command: hold limits of a guided OVM ring or open road, its diagrams, and the paper's studies."""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import Sequence

import sampledata as sd

from . import _design, _hold_limit, _reproduce, _safety, _simulate, _study
from ._common import _Formatter, parents, resolve_scenario

__all__ = ["main"]

#: Each subcommand's module: ``add`` builds its parser, ``run`` carries it out.
COMMANDS = {"hold-limit": _hold_limit, "design": _design, "safety": _safety, "simulate": _simulate,
            "study": _study, "reproduce": _reproduce}


def _parser() -> argparse.ArgumentParser:
    # no prefix matching: "--hold 1.5" was taken for "--holds" and failed as an invalid distribution
    ap = argparse.ArgumentParser(prog="traffic", description=__doc__, formatter_class=_Formatter, allow_abbrev=False)
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    scenario, control, study = parents()

    def command(name, **kw):
        return sub.add_parser(name, formatter_class=_Formatter, allow_abbrev=False, **kw)

    for module in COMMANDS.values():
        module.add(command, scenario, control, study)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``traffic`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (``sys.argv[1:]`` by default).

    Returns
    -------
    int
        The exit status: 0, 2 for bad input (the message on stderr), 130 when interrupted (Ctrl-C).
    """
    args = _parser().parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sd.HoldLimitWarning)
            resolve_scenario(args)
            return sd.one_blas_thread(COMMANDS[args.command].run)(args)
    except ValueError as exc:
        print(f"traffic: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # every finished point of a study is on disk already (appended as it ends)
        print("traffic: interrupted; a study's finished points are kept in its --out directory and a rerun "
              "resumes from them", file=sys.stderr)
        return 130
