"""Kind ``uniform``: a uniform state with no solve; ``tribopde run`` reports its closure values.

This is also the built-in case of ``tribopde closures`` without ``--case``: the paper's periodic-box
particles (d = 250 um, rho_p = 1500 kg/m3, Y = 0.5 MPa, nu = 0.42) at alpha = 0.35, Theta = 0.01 m2/s2.
"""
import time

from ..io import base_summary, finish_summary, prepare_output_dir, write_summary

SCHEMA = {}


def run(case, out=None, trackers=(), progress=False):
    """Write summary.json with the inputs and the closure values; return the summary."""
    t0 = time.perf_counter()
    out = prepare_output_dir(out, case.kind)
    summary = finish_summary({**base_summary(case, out), "files": {}}, {}, "ok", t0)   # no results: no solve
    write_summary(out, summary)
    return summary
