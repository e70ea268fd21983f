"""Shared test setup: tribopde is imported first, so that it chooses FiPy's solver suite (SciPy in a serial run,
whatever petsc4py being importable would make FiPy take) before any test module imports FiPy."""
import tribopde  # noqa: F401
