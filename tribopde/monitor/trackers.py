"""py-pde trackers for FiPy runs: steady state by relative change, and integrals such as the total charge.

They receive the :class:`pde.FieldCollection` that :class:`tribopde.monitor.FieldAdapter` builds, so fields
are addressed by name (``state["Q"]``).  Any py-pde tracker (``"progress"``, ``pde.CallbackTracker``,
``pde.DataTracker``, storage trackers, ...) works alongside them.
"""
import time

import numpy as np
import pde
from pde.trackers.base import FinishedSimulation, TrackerBase

from ..cases.model import Series


class SteadyStateTracker(TrackerBase):
    """Ends the run (raises :class:`pde.trackers.base.FinishedSimulation`) once every watched field changes by
    less than ``rtol`` times its own maximum magnitude between two consecutive interrupts:

        max |X(t) - X(t_prev)| <= rtol max |X(t)|   for every field X in ``fields`` (default: all).

    Unlike py-pde's own SteadyStateTracker (absolute rates of the stacked data) this is unit-free, so a
    collection of fields of very different scales (charge in C, potential in V) is judged fairly.
    After the run, ``steady`` says whether the criterion was met and ``t_steady`` when.
    """

    name = "relative_steady_state"

    def __init__(self, interrupts=1, rtol=1e-6, fields=None):
        super().__init__(interrupts=interrupts)
        self.rtol = float(rtol)
        self.fields = None if fields is None else list(fields)
        self._last = None
        self.steady = False
        self.t_steady = None
        self.last_change = np.inf

    def _watched(self, state):
        labels = [f.label for f in state] if hasattr(state, "fields") else [state.label]
        names = labels if self.fields is None else self.fields
        return {name: np.array(state[name].data if hasattr(state, "fields") else state.data) for name in names}

    def handle(self, field, t):
        current = self._watched(field)
        if self._last is not None:
            change = max(np.max(np.abs(current[k] - self._last[k])) / max(np.max(np.abs(current[k])), 1e-300)
                         for k in current)
            self.last_change = float(change)
            if change <= self.rtol:
                self.steady, self.t_steady = True, t
                raise FinishedSimulation(f"steady state at t = {t:g} (relative change {change:.2g} <= {self.rtol:g})")
        self._last = current


class IntegralTracker(TrackerBase, Series):
    """Records ``quantity(state)`` (a callable returning a number) at every interrupt.

    ``times`` and ``values`` hold the record; ``drift`` is ``max |value(t) - value(t_0)| / scale`` with
    ``scale`` the first value's magnitude, or ``scale(state)`` if a callable is given
    (:class:`tribopde.cases.model.Series`, recorded from the states the tracker is handed).
    """

    name = "integral"

    def __init__(self, quantity, interrupts=1, scale=None):
        TrackerBase.__init__(self, interrupts=interrupts)
        Series.__init__(self, quantity, scale)

    def handle(self, field, t):
        self.record(t, field)


class TotalChargeTracker(IntegralTracker):
    """Total charge C(t) = integral of n Q dV of a state with fields ``n`` [1/m3] and ``Q`` [C]
    (per unit cross-section in 1-D, per unit depth in 2-D).  ``drift`` is max |C(t) - C(0)| divided by
    the integral of n |Q| at the first record, so a neutral box (C = 0) has a meaningful relative drift.
    """

    name = "total_charge"

    def __init__(self, interrupts=1, charge="Q", density="n"):
        super().__init__(lambda s: (s[density] * s[charge]).integral, interrupts,
                         scale=lambda s: (s[density] * s[charge].apply(np.abs)).integral)


class ProgressTracker(pde.trackers.ProgressTracker):
    """py-pde's progress bar reading in simulated time: ``t = 0.04/0.15 [00:12<00:33, 0.0033 t/s]`` where the
    rate is simulated time per wall second (tqdm's own rate would read the inverse, "40.53s/it")."""

    def initialize(self, field, info=None):
        result = super().initialize(field, info)
        self._wall0 = time.perf_counter()
        self._t0 = (info or {}).get("controller", {}).get("t_start", 0) or 0
        self.progress_bar.bar_format = ("{desc}{percentage:3.0f}%|{bar}| t = {n:.4g}/{total:.4g} "
                                        "[{elapsed}<{remaining}{postfix}]")
        return result

    def handle(self, field, t):
        super().handle(field, t)
        wall = time.perf_counter() - self._wall0
        if wall > 0 and t > self._t0:
            self.progress_bar.set_postfix_str(f"{(t - self._t0) / wall:.3g} t per wall s", refresh=False)
