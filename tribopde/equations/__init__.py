"""FiPy terms and equations: charge transport coupled to Gauss's law (:mod:`.charge`, :mod:`.electrostatics`,
:mod:`.boundaries`) and the granular temperature (:mod:`.granular`).  Import the submodules directly."""
