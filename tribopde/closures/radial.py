"""Radial distribution function at contact, g0(alpha), selected by name.

All forms use only arithmetic and powers, so they accept floats, numpy arrays and FiPy variables.
"""
from ..errors import InputError


def carnahan_starling(alpha, alpha_max=None):
    """g0 = (1 - alpha/2) / (1 - alpha)^3 (Carnahan & Starling 1969): the right dilute limit, g0 -> 1."""
    return (1 - alpha / 2) / (1 - alpha) ** 3


def kolafa(alpha, alpha_max=None):
    """g0 = (Z - 1)/(4 alpha) from Kolafa's hard-sphere equation of state,
    Z = (1 + a + a^2 - (2/3)(a^3 + a^4)) / (1 - a)^3; a little above Carnahan-Starling
    (1.0014, 1.0030, 1.0037 times it at alpha = 0.15, 0.25, 0.35), and what an exact DEM measures."""
    z = (1 + alpha + alpha ** 2 - (2 / 3) * (alpha ** 3 + alpha ** 4)) / (1 - alpha) ** 3
    return (z - 1) / (4 * alpha)


def lun_savage(alpha, alpha_max=0.64):
    """g0 = (1 - alpha/alpha_max)^(-5 alpha_max / 2) (Lun & Savage 1986)."""
    return (1 - alpha / alpha_max) ** (-2.5 * alpha_max)


def ma_ahmadi(alpha, alpha_max=0.64356):
    """g0 = (1 + 2.5a + 4.5904a^2 + 4.515439a^3) / [1 - (a/alpha_max)^3]^0.67802 (Ma & Ahmadi 1986)."""
    return ((1 + 2.5 * alpha + 4.5904 * alpha ** 2 + 4.515439 * alpha ** 3)
            / (1 - (alpha / alpha_max) ** 3) ** 0.67802)


def sinclair_jackson(alpha, alpha_max=0.64):
    """g0 = 1 / [1 - (alpha/alpha_max)^(1/3)] (Sinclair & Jackson 1989; Lun et al.). Note g0(0) = 1
    only at alpha = 0 exactly: at alpha = 0.02 it is 1.46, against 1.03 for Carnahan-Starling."""
    return 1 / (1 - (alpha / alpha_max) ** (1 / 3))


G0_MODELS = {
    "carnahan-starling": carnahan_starling,
    "kolafa": kolafa,
    "lun-savage": lun_savage,
    "ma-ahmadi": ma_ahmadi,
    "sinclair-jackson": sinclair_jackson,
}


def radial_distribution(alpha, model="carnahan-starling", alpha_max=0.64):
    """g0(alpha) by model name (see :data:`G0_MODELS`), or a given number (``model=2.5``)."""
    if isinstance(model, (int, float)) and not isinstance(model, bool):
        if model < 1:
            raise InputError(f"closures.g0 = {model} is out of range: a given g0 must be >= 1")
        return model + 0 * alpha
    try:
        fn = G0_MODELS[model]
    except (KeyError, TypeError):
        raise InputError(f"closures.g0 = {model!r} is unknown: allowed are {', '.join(G0_MODELS)} "
                         "or a number >= 1") from None
    if fn in (carnahan_starling, kolafa):
        return fn(alpha)
    return fn(alpha, alpha_max)
