#!/bin/bash
# OpenFOAM's twoPhaseEulerFoam on its tutorial RAS/fluidisedBed with a laminar gas, for bench/bubbling_bed.py.
# Copies the installed tutorial (Debian package openfoam-examples) to a temporary folder, makes the gas laminar,
# shortens the run to END simulated seconds, and runs blockMesh, setFields and the solver (niced).
# Usage: bench/bubbling_bed_openfoam.sh END [WORKDIR]   -> prints wall seconds, steps and the log path.
set -euo pipefail
END=${1:-0.2}
WORK=${2:-$(mktemp -d /tmp/fluidisedBed.XXXXXX)}
TUTORIAL=/usr/share/doc/openfoam-examples/examples/multiphase/twoPhaseEulerFoam/RAS/fluidisedBed
export WM_PROJECT_DIR=/usr/share/openfoam
mkdir -p "$WORK" && rm -rf "$WORK/case" && cp -r "$TUTORIAL" "$WORK/case" && cd "$WORK/case"
for f in 0/*.gz; do gunzip -f "$f"; done
for f in 0/*.orig; do cp "$f" "${f%.orig}"; done
sed -i 's/^simulationType .*/simulationType  laminar;/' constant/turbulenceProperties.air
sed -i "s/^endTime .*/endTime         $END;/; s/^writeInterval .*/writeInterval   $END;/" system/controlDict
blockMesh > log.blockMesh 2>&1
setFields > log.setFields 2>&1
start=$(date +%s.%N)
nice -n 10 twoPhaseEulerFoam > log.twoPhaseEulerFoam 2>&1
stop=$(date +%s.%N)
steps=$(grep -c "^Time = " log.twoPhaseEulerFoam)
echo "wall_s $(echo "$stop - $start" | bc) steps $steps end $END log $WORK/case/log.twoPhaseEulerFoam"
