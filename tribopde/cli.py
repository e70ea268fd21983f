"""Command line: ``tribopde closures``, ``tribopde run CASE``, ``tribopde dem CASE``.

Bad input prints one line ``tribopde: error: ...`` naming the parameter and its allowed range and exits
with status 2, before anything is solved; a diverging solve prints ``tribopde: diverged: ...`` and exits 3.
"""
import argparse
import json
import sys

from .errors import DivergenceError, InputError


def _case(args, default_kind="uniform"):
    from .cases import case_from_dict, load_case
    if getattr(args, "case", None):
        return load_case(args.case, args.set)
    return case_from_dict({"case": {"kind": default_kind}}, args.set)


def cmd_closures(args):
    from .io import closure_summary
    values = closure_summary(_case(args))
    units = values.pop("units")
    if args.json:
        print(json.dumps({**values, "units": units}, indent=2))
    else:
        width = max(map(len, values))
        for name, value in values.items():
            print(f"{name:<{width}}  {value:<12.6g} {units[name]}")


def _run(args, registry_name):
    from . import cases
    case = _case(args)
    registry = getattr(cases, registry_name)
    module = cases.kind_module(case.kind, registry)
    runner = module.run if registry_name == "KINDS" else module.run_dem
    summary = runner(case, out=args.out, progress=not args.no_progress)
    print(f"tribopde: results written to {summary['out']}")
    return summary


def build_parser():
    parser = argparse.ArgumentParser(prog="tribopde", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    set_help = "override a case-file value, e.g. --set particle.d=1e-4 (repeatable)"

    p = sub.add_parser("closures", help="print every closure value of a uniform state, with its unit")
    p.add_argument("--case", help="case file (default: the paper's box particles at alpha=0.35, Theta=0.01)")
    p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", help=set_help)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_closures)

    for name, registry, text in (("run", "KINDS", "solve a case with the Eulerian model"),
                                 ("dem", "DEM_KINDS", "run the hard-sphere DEM version of a case")):
        p = sub.add_parser(name, help=text)
        p.add_argument("case", help="case file, e.g. models/periodic_box.toml")
        p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", help=set_help)
        p.add_argument("--out", help="output folder (default: a fresh folder under runs/)")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        p.set_defaults(func=lambda a, r=registry: _run(a, r))
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except InputError as exc:
        print(f"tribopde: error: {exc}", file=sys.stderr)
        return 2
    except DivergenceError as exc:
        print(f"tribopde: diverged: {exc}", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
