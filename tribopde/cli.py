"""Command line: ``tribopde closures``, ``tribopde run CASE``, ``tribopde dem CASE``, ``tribopde keys KIND``.

Bad input prints one line ``tribopde: error: ...`` naming the parameter and its allowed range and exits
with status 2, before anything is solved or written; a diverging solve prints ``tribopde: diverged: ...`` and
exits 3; SIGINT (Ctrl-C) or SIGTERM stops a run cleanly (summary.json status "interrupted", fields.h5 readable
up to the last stored state) with one line and exit status 130 or 143.  Under mpirun every rank exits with the
same status and rank 0 alone prints these lines and the warnings: bad input found on any rank (the case file
and its overrides are read on each) is every rank's (:func:`tribopde.parallel.agreed`).
"""
import argparse
import json
import os
import sys
import warnings

from .errors import DivergenceError, InputError, Interrupted


def _case(args, default_kind="uniform"):
    from .cases import case_from_dict, load_case
    if getattr(args, "case", None):
        return load_case(args.case, args.set)
    return case_from_dict({"case": {"kind": default_kind}}, args.set)


def _warn(case):
    for note in case.warnings:
        _say(f"tribopde: warning: {note}")


def _say(line):
    """Print ``line`` to stderr, on rank 0 only under an MPI launcher (the other ranks would repeat it)."""
    from .parallel import launched_rank
    if launched_rank() == 0:
        print(line, file=sys.stderr)


def cmd_closures(args):
    from .io import closure_summary
    case = _case(args)
    _warn(case)
    values = closure_summary(case)
    units = values.pop("units")
    if args.json:
        print(json.dumps({**values, "units": units}, indent=2))
    else:
        width = max(map(len, values))
        for name, value in values.items():
            print(f"{name:<{width}}  {value:<12.6g} {units[name]}")


def cmd_keys(args):
    from .cases import BASE_SCHEMA, KINDS, REQUIRED, kind_schema, merge_schemas
    if args.kind not in KINDS:
        from .cases.casefile import did_you_mean
        raise InputError(f"kind {args.kind!r} is unknown: {did_you_mean(args.kind, KINDS)}allowed are "
                         f"{', '.join(KINDS)}")
    schema = merge_schemas(BASE_SCHEMA, kind_schema(args.kind))
    print(f"# keys of a {args.kind} case file (default, unit, allowed values, meaning)")
    for table, keys in schema.items():
        print(f"\n[{table}]")
        width = max(map(len, keys))
        for name, key in keys.items():
            default = "(required)" if key.default is REQUIRED else ("-" if key.default is None
                                                                    else json.dumps(key.default))
            print(f"  {name:<{width}}  {default:<20} {key.unit or '-':<8} {key.describe():<28} {key.doc}".rstrip())


def _run(args, registry_name):
    from . import cases, interrupts, parallel, runner
    from .io import OutputFolder
    parallel.check_launch()
    case = parallel.agreed(_case, args)
    _warn(case)
    cases.kind_module(case.kind, getattr(cases, registry_name))      # an unknown kind for this command: refused
    if registry_name == "KINDS":
        solve = runner.run
    else:
        cases.kind_module(case.kind, cases.DEM_KINDS).refuse_time_overrides(case, args.set)
        solve = runner.run_dem
    with interrupts.handled():
        summary = solve(case, out=OutputFolder(args.out, args.overwrite), progress=not args.no_progress)
    for note in summary.get("warnings", [])[len(case.warnings):]:    # the case's own were printed by _warn
        _say(f"tribopde: warning: {note}")
    if parallel.is_root():  # one report for a run on several MPI ranks
        if summary.get("stop_reason"):
            print(f"tribopde: stopped early: {summary['stop_reason']}")
        print(f"tribopde: results written to {summary['out']}")
    return summary


def build_parser():
    from . import __version__
    parser = argparse.ArgumentParser(prog="tribopde", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"tribopde {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    set_help = "override a case-file value, e.g. --set particle.d=1e-4 (repeatable)"

    p = sub.add_parser("closures", help="print every closure value of a uniform state, with its unit")
    p.add_argument("--case", help="case file (default: the paper's box particles at alpha=0.35, Theta=0.01)")
    p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", help=set_help)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_closures)

    p = sub.add_parser("keys", help="list a case kind's tables and keys: default, unit, allowed values, meaning")
    p.add_argument("kind", help="case kind, e.g. periodic_box")
    p.set_defaults(func=cmd_keys)

    for name, registry, text in (("run", "KINDS", "solve a case with the Eulerian model"),
                                 ("dem", "DEM_KINDS", "run the hard-sphere DEM version of a case")):
        p = sub.add_parser(name, help=text)
        p.add_argument("case", help="case file, e.g. models/periodic_box.toml")
        p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", help=set_help)
        p.add_argument("--out", help="output folder (default: a fresh folder under runs/); refused if not empty")
        p.add_argument("--overwrite", action="store_true",
                       help="replace the previous run in a non-empty --out (only a run's own files are removed)")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        p.set_defaults(func=lambda a, r=registry: _run(a, r))
    return parser


def main(argv=None):
    from .cases.casefile import InputWarning
    args = build_parser().parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InputWarning)  # printed once, as one line, by _warn
            args.func(args)
    except InputError as exc:
        _say(f"tribopde: error: {exc}")
        return 2
    except DivergenceError as exc:
        _say(f"tribopde: diverged: {exc}")
        return 3
    except BrokenPipeError:            # e.g. `tribopde closures | head`: the reader left, nothing to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else 2
        where = getattr(exc, "out", None)
        _say(f"tribopde: interrupted by {'SIGTERM' if signum == 15 else 'SIGINT'}"
             + (f"; summary.json (status \"interrupted\") and the states stored so far are in {where}" if where
                else ""))
        return 128 + signum
    return 0


if __name__ == "__main__":
    sys.exit(main())
