"""Case-file keys of the DEM (merged over the Eulerian kinds' schemas for the kinds in DEM_KINDS).

The DEM also reads [domain] length and width (box Lx x width x width) and [initial] Q0 (and shape/mode
for the box), declared by the Eulerian kinds (tribopde.cases.charge).

Times in [dem] are in units of t* = d / sqrt(Theta) (the paper's scaled time), the field in V/m.
"""
from ..cases.casefile import Key

SCHEMA = {
    "dem": {
        "seed": Key(1, int, lo=0, doc="seed of the lattice-melt start (site choice and Maxwellian velocities)"),
        "dt": Key(0.005, lo=0, lo_open=True, unit="t*", doc="time step; refused if the fastest particle moves > d/10"),
        "melt": Key(5.0, lo=0, unit="t*", doc="elastic melt of the lattice start, before t = 0"),
        "run": Key(100.0, lo=0, lo_open=True, unit="t*", doc="measured run after the melt"),
        "sample_interval": Key(0.5, lo=0, lo_open=True, unit="t*", doc="interval of profiles and modes"),
        "poisson_interval": Key(0.05, lo=0, lo_open=True, unit="t*", doc="interval of Poisson solves"),
        "cells_per_d": Key(1.0, lo=0.25, hi=4.0, doc="field mesh cells per particle diameter"),
        "transfer": Key("linear", str, choices=("linear", "exponential"),
                        doc="charge-transfer law: linearised (Eq. 2.30 right) or exponential (B5)"),
        "equalisation": Key(True, bool, doc="the (q1 - q2)/(pi eps0 d^2) term of the pair transfer"),
        "external_field": Key(0.0, unit="V/m", doc="imposed uniform field along x"),
        "poisson_feedback": Key(True, bool, doc="field of the particle charges (spectral Poisson)"),
        "profile_bin": Key(1.0, lo=0, lo_open=True, unit="d", doc="slab width of the charge profile Q(x)"),
        "skin": Key(0.3, lo=0.05, hi=2.0, unit="d", doc="Verlet-list skin"),
        "threads": Key(1, int, lo=1, doc="numba threads (near-list build and per-step sweeps run in parallel)"),
        "backend": Key("numba", str, choices=("numba", "numpy"), doc="numba kernels or the numpy reference"),
    },
}
