"""traffic reproduce: the paper's whole numerical section."""

from __future__ import annotations

from ._common import _progress, add_parallel


def add(command, scenario, control, study) -> None:
    """The subcommand's parser."""
    rp = command("reproduce", help="the paper's whole numerical section: figures, CSV tables, report.md")
    rp.add_argument("--out", default="reproduce", help="directory (its rows are resumed)")
    rp.add_argument("--quick", action="store_true", help="coarse grids (a few minutes)")
    add_parallel(rp)
    rp.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def run(args) -> int:
    """Carry the subcommand out; the exit status."""
    from ..reproduce import reproduce

    _progress(f"reproducing the paper's numerical section into {args.out}/ ({'quick' if args.quick else 'full'})",
              args.quiet)
    report = reproduce(args.out, quick=args.quick, jobs=args.jobs, scheduler=args.scheduler,
                       progress=not args.quiet)
    print(f"report written to {report}")
    return 0

