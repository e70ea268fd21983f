"""Exact solutions used by the tests and the gallery."""


def haff_theta(t, theta0, tau):
    """Haff's law for the homogeneous cooling of Eq. 2.26 without gas (two-fluid.md section 8):
    Theta(t) = Theta0 / (1 + t/tau)^2, with tau from :func:`tribopde.closures.kinetic.haff_time`."""
    return theta0 / (1 + t / tau) ** 2
