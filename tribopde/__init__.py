"""tribopde: Eulerian (two-fluid, kinetic theory) simulation of gas-solid flows with triboelectric charging.

After Kolehmainen, Ozel & Sundaresan, J. Fluid Mech. 848 (2018), with the corrections of the project's
equation sheet.  Sign convention: J = sigma_q E - kappa_eff grad Q, d(nQ)/dt + div(nQU) = -div J.
"""
from .errors import DivergenceError, InputError
from .materials import EPS0, Gas, Particle, Wall

__version__ = "0.1.0"
__all__ = ["EPS0", "Gas", "Particle", "Wall", "InputError", "DivergenceError", "__version__"]
