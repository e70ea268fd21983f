#!/bin/bash
# OpenFOAM's twoPhaseEulerFoam on its tutorial RAS/fluidisedBed with a laminar gas, for bench/bubbling_bed.py.
# Copies the installed tutorial (Debian package openfoam-examples) to a temporary folder, makes the gas laminar,
# shortens the run to END simulated seconds, and runs blockMesh, setFields and the solver (niced).
# With WRITE (bench/bubbling_bed_compare.py): fields written every WRITE simulated seconds and, every step,
# the area averages of p and p_rgh on the inlet and outlet patches (postProcessing/p_inlet, p_outlet).
# ISOTHERMAL=1: both phases start at the inlet gas's 300 K instead of the tutorial's 600 K (a constant gas density,
# as in tribopde).
# Usage: [ISOTHERMAL=1] bench/bubbling_bed_openfoam.sh END [WORKDIR [WRITE]]   -> prints wall seconds, steps and the log path.
set -euo pipefail
END=${1:-0.2}
WORK=${2:-$(mktemp -d /tmp/fluidisedBed.XXXXXX)}
WRITE=${3:-}
TUTORIAL=/usr/share/doc/openfoam-examples/examples/multiphase/twoPhaseEulerFoam/RAS/fluidisedBed
export WM_PROJECT_DIR=/usr/share/openfoam
mkdir -p "$WORK" && rm -rf "$WORK/case" && cp -r "$TUTORIAL" "$WORK/case" && cd "$WORK/case"
for f in 0/*.gz; do gunzip -f "$f"; done
for f in 0/*.orig; do cp "$f" "${f%.orig}"; done
sed -i 's/^simulationType .*/simulationType  laminar;/' constant/turbulenceProperties.air
if [ "${ISOTHERMAL:-0}" = 1 ]; then sed -i 's/^internalField .*/internalField       uniform 300;/' 0/T.air 0/T.particles; fi
sed -i "s/^endTime .*/endTime         $END;/; s/^writeInterval .*/writeInterval   ${WRITE:-$END};/" system/controlDict
if [ -n "$WRITE" ]; then
    # the function objects go into the tutorial's functions dictionary (after its fieldAverage1)
    patch_average() {
        printf '    p_%s\n    {\n        type surfaceFieldValue;\n        libs (fieldFunctionObjects);\n' "$1"
        printf '        writeControl timeStep;\n        writeInterval 1;\n        log false;\n'
        printf '        writeFields false;\n        regionType patch;\n        name %s;\n' "$1"
        printf '        operation areaAverage;\n        fields (p p_rgh);\n    }\n'
    }
    objects=$(patch_average inlet; patch_average outlet)
    python3 - "$objects" <<'PY'
import sys
text = open("system/controlDict").read()
head, tail = text.rsplit("}", 1)          # the closing brace of functions
open("system/controlDict", "w").write(head + sys.argv[1] + "\n}" + tail)
PY
fi
blockMesh > log.blockMesh 2>&1
setFields > log.setFields 2>&1
start=$(date +%s.%N)
nice -n 10 twoPhaseEulerFoam > log.twoPhaseEulerFoam 2>&1
stop=$(date +%s.%N)
steps=$(grep -c "^Time = " log.twoPhaseEulerFoam)
echo "wall_s $(echo "$stop - $start" | bc) steps $steps end $END log $WORK/case/log.twoPhaseEulerFoam"
