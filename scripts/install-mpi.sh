#!/usr/bin/env bash
# Optional MPI path (issue 15): Open MPI, Debian's PETSc 3.18, and petsc4py / mpi4py in the project's venv, so that
# `FIPY_SOLVERS=petsc mpirun -np N tribopde run CASE` partitions the 2-D cases and solves with PETSc.
#
# Usage: bash scripts/install-mpi.sh [VENV]   (VENV defaults to .venv; it must already hold tribopde)
#
# Why not a pip extra alone: petsc4py has no wheel on PyPI, and Debian's python3-petsc4py is built against
# Debian's numpy 1.24, which py-pde (numpy >= 2) cannot use. So petsc4py 3.18.5 (the release matching Debian's
# PETSc 3.18) is built from its PyPI source against Debian's PETSc, inside the venv (about 5 minutes on 2 cores).
# Its build needs setuptools < 70 with wheel (newer setuptools changed the distutils rpath hook it overrides).
set -euo pipefail
VENV=${1:-.venv}
PY="$VENV/bin/python"
[ -x "$PY" ] || { echo "install-mpi.sh: no python at $PY (make the venv and install tribopde first)" >&2; exit 2; }

need=()
for pkg in libpetsc-real3.18-dev openmpi-bin libopenmpi-dev python3-dev; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
    SUDO=; [ "$(id -u)" -eq 0 ] || SUDO=sudo
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${need[@]}"
fi

# Debian's real-scalar PETSc 3.18 folder, the one listed as .../petscdir/petsc3.18/x86_64-linux-gnu-real.
PETSC_DIR=$(dpkg -L libpetsc-real3.18-dev | grep -E '/petscdir/petsc3\.18/[^/]*-real$' | head -n 1)
[ -n "$PETSC_DIR" ] || { echo "install-mpi.sh: no PETSc 3.18 real folder in dpkg -L libpetsc-real3.18-dev" >&2; exit 1; }

"$PY" -m pip install -q numpy cython "setuptools<70" wheel mpi4py
if ! "$PY" -c "import petsc4py" 2>/dev/null; then
    PETSC_DIR="$PETSC_DIR" PETSC_ARCH= "$PY" -m pip install -q --no-build-isolation petsc4py==3.18.5
fi
"$PY" -c "from petsc4py import PETSc; from mpi4py import MPI; print('petsc4py', PETSc.Sys.getVersion(), 'MPI', MPI.Get_library_version().splitlines()[0])"
