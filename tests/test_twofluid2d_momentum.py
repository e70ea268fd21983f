"""The 2-D step's cell velocities keep the solids momentum of its face velocities (issue 12's momentum balance).

After the face balance (F) of tribopde.equations.twofluid2d, step 5 sets the cell velocities from the face
velocities u_f.  The solids momentum the faces carry, Sum_f V_f alpha_f u_f n_c over the interior faces normal
to axis c (V_f = A_f h_f, h_f the distance of the face's cell centres, alpha_f = (alpha_P + alpha_N)/2, the
face alpha of (F)), must be the cells' Sum_c V_c alpha_c U_s,c: otherwise every step makes or destroys
momentum that no force accounts for.  Weighting every face by its upwind alpha dropped the momentum of faces
falling into denser solids: 1.4 % of the bed's weight as a net upward force on 10 x 50 cells.  (Faces that carry
near-empty solids, upwind alpha below twofluid2d.CARRYING_ALPHA, are the exception by design: they must not
lend their speed to a denser cell.)
"""
import numpy as np
import pytest

pytest.importorskip("fipy")

from tribopde.cases.bubbling_bed import build  # noqa: E402

MODEL = "models/bubbling_bed.toml"


def face_momentum(model, component):
    """Sum_f V_f alpha_f u_f n_c over the interior faces [m3/s per m depth], from the mesh's geometry."""
    mesh = model.mesh
    ids = np.asarray(mesh.faceCellIDs.filled(-1))
    inner = ids[1] >= 0
    alpha = np.asarray(model.alpha.value)
    alpha_f = 0.5 * (alpha[ids[0][inner]] + alpha[ids[1][inner]])
    volume_f = np.asarray(mesh._faceAreas)[inner] * np.asarray(mesh._cellDistances)[inner]
    n_c = np.asarray(mesh.faceNormals)[component][inner]
    return float(np.sum(volume_f * alpha_f * model.u_solids_n[inner] * n_c))


def test_cell_velocities_keep_the_face_momentum():
    """A 4 x 16 bed fluidized at 0.25 m/s, alpha 0.55 under a freeboard at 0.15 (above CARRYING_ALPHA, so every
    face counts fully), 12 steps of 1 ms: after every step the cells' solids momentum equals the faces' to
    round-off in both components (the solids cannot cross an exterior face, so the interior faces carry all
    of it)."""
    bed = build(MODEL, ["domain.nx=4", "domain.ny=16", "domain.height=0.08", "domain.width=0.02",
                        "initial.bed_height=0.04", "initial.freeboard_alpha=0.15", "time.t_end=1", "time.dt=1e-3",
                        "output.plots=false"])
    m = bed.model
    volumes = np.asarray(m.mesh.cellVolumes)
    for _ in range(12):
        bed.step(bed.time(), 1e-3)
        alpha = np.asarray(m.alpha.value)
        assert np.all(m.u_solids_n[m.exterior] == 0)
        for c in range(2):
            U = np.asarray(m.U_s[c].value)
            cells = float(np.sum(volumes * alpha * U))
            scale = float(np.sum(volumes * alpha * np.abs(U)))
            assert scale > 0
            assert cells == pytest.approx(face_momentum(m, c), abs=1e-12 * scale), (bed.time(), c)
