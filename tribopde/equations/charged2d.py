r"""The 2-D two-fluid model with the transported particle charge: :class:`~tribopde.equations.twofluid2d.TwoFluid2D`
coupled to :class:`~tribopde.equations.charge.ChargeTransport` (closures.md 2.6, 3.5; two-fluid-2d.md 4).

    d(n Q)/dt + div(N Q) = -div J,   J = sigma_q E - kappa_eff grad Q,   N = 6 S/(pi d^3),
    div(eps grad phi) = -n Q,         E = -grad phi,
    f_s = n Q E                       (the solids body force of TwoFluid2D's momentum balance (M), (F)).

S is the solids face volume flux of the continuity equation (C) of the flow step (``TwoFluid2D.solids_flux_n``,
alpha_up u_s plus the phase-pressure correction), so N is the particle number flux that moved alpha: with
implicit Euler in both, (n^{k+1} - n^k)/dt + div N = 0 holds discretely and a uniform Q stays uniform
(d(nQ)/dt + div(N Q) = Q (dn/dt + div N) = 0).  The charge step is implicit Euler (``scheme="euler"``) for that
reason (BDF2's n-history would not match the flow's Euler continuity).

Step (one accepted flow step, including each half of a rejected one): the flow step with f_s from the Q, phi of
the previous step (lagged; n from the current alpha iterate), then one coupled charge-Gauss step at the new
alpha, Theta, g0 and S.  A failed charge solve rejects the whole step (Q, phi restored with the flow fields).

Force discretisation.  E_n at the faces is compact (-dphi/dn at interior faces, like the pressure gradient of
(F)); at a conducting wall face it is the wall field E_w.k of ChargeTransport's second-order wall closure
(k = -n, the normal into the flow), at the bottom and top faces 0 (zero normal field).  The face force of (F)
is f_n = (n Q)_f E_n, (n Q)_f the arithmetic mean of the face's two cells
(:meth:`ChargedTwoFluid2D.face_body_force`, TwoFluid2D's face hook; wall cells with an unresolved layer: see
Resolution of the wall layer below): at a face where the velocities vanish,
(F) is then the steady riser's lateral balance P_p,i+1 - P_p,i = -(nQ)_f (phi_i+1 - phi_i), and the charged
1-D riser is a steady state of this step to round-off (tests/test_riser_transient.py).  TwoFluid2D's momentum
predictor carries no pressure, gravity or body force of its own (they enter the face balance (F), from which
the cell velocities are rebuilt; with ``predictor_forces`` the face forces reconstructed to the cells), so
f_s enters once, at the faces.  The cell field, the mean of the two faces normal to each component
(:func:`~tribopde.equations.twofluid2d.reconstruct_cell_vector`), gives the cell force n Q E of
:meth:`ChargedTwoFluid2D.electric_force` (a diagnostic).  (The earlier form, that cell force averaged back to
the faces, moved the charged riser's alpha_wall by 0.6 % in one 50 ms step.)

Boundaries of the charge: the side walls are grounded conducting walls ([wall] potential, q_eq or
dphi/delta_c) with the Robin condition of closures.md 3.5 (``wall_charging=False``: sigma_qw = 0, the walls
then exchange no charge but stay at their potential); the distributor (bottom) and the outlet screen (top)
are zero-flux for charge (no solids cross them, and they are not charging surfaces) and zero normal field
(phi Neumann), so all of the field's flux leaves through the side walls: int_walls eps E.n dA = int n Q dV.
With periodic sides there is no wall (ChargeTransport's periodic gauge).

Resolution of the wall layer (``wall_layer``, the case's ``[charge] wall_layer``).  ChargeTransport's Taylor wall
closure (boundaries.py) is second order when the wall cell's half width delta resolves the charge layer (the
screening length lambda, ~1 d in a dense bed, and while charging the diffusive depth sqrt(kappa_eff t/n), ~0.05 mm
after 30 ms).  A bubbling-bed cell does not (delta/lambda ~ 5-10), and there the Taylor moment spreads the layer's
wall charge Q_w >> Q_P over the half cell: the wall cell's potential carries the offset ~ -delta^2 n Q_w/(2 eps)
(-22 kV against +80 V on grids that resolve the layer, bench/wall_charge_layer.md), which varies along the wall,
and its spurious vertical field at the bed surface empties the surface wall cell.  The default ``auto`` gives a
wall cell with delta > lambda the screening layer's sub-cell profile Q_N + (Q_w - Q_N) exp(-x/lambda), anchored to
the next cell's charge Q_N (:func:`tribopde.equations.boundaries.wall_layer_profile`): the potential offset goes,
and in the face force such a wall cell enters (n Q)_f with its bulk charge n Q_N while its inner face takes the
layer's compaction force (:meth:`ChargedTwoFluid2D.layer_force`): the wall-charged bed's solids are drawn to the
walls as on the resolved grids (tests/test_charge2d_flow.py), by a smaller amount (its wall cells take in less
charge: their Theta, the flow's, is ~100 times lower than in the resolved grids' 10-20 um wall cells).
Resolved wall cells (delta <= lambda, e.g. the riser's) keep the Taylor closure bit for bit; ``taylor`` keeps it
everywhere.  A pre-charged bed without exchange is not exempt: with no wall
flux its conduction current along E_w is balanced by diffusion back into the bed, so its wall faces too carry
Q_w > Q_P (Taylor: Q_w - Q_P = -sigma_q delta E_w.k/kappa_eff; measured ~10 Q_P on the tiny bed after 3 ms).

On several MPI ranks (FiPy splits the grid along y, each rank holding its rows and two ghost rows) the charge
step is one distributed PETSc solve (ChargeTransport's solver), and every sum over wall faces or cells is global
(:func:`tribopde.parallel.face_sum`, :func:`tribopde.parallel.integral`): a ghost row's wall faces are also its
owner's, so a local sum would count them on two ranks.  The wall layer's next cell (``bulk``) is the wall cell's
neighbour along x, in the same row and so on the same rank, ghost rows included.

Diagnostics: :meth:`ChargedTwoFluid2D.wall_current` (the charge the walls give to the particles per unit time,
from the wall exchange law h (q_eq - Q_w) + sigma'_qw E_w.k at the wall faces), ``wall_exchange`` (its
time integral over the accepted charge steps, implicit Euler like the step), :meth:`total_charge`.
"""
import numpy as np

from .. import parallel
from ..closures import gamma_q, number_density, robin_coefficient, sigma_qw
from .twofluid2d import TwoFluid2D, normal_component, reconstruct_cell_vector


def number_flux_vector(solids_flux_n, mesh, d):
    """The particle number flux N [1/(m2 s)] as FiPy's rank-1 face vector: 6 S/(pi d^3) times the face normals,
    S the solids face volume flux [m/s] (normal component, FiPy's face orientation)."""
    return number_density(np.asarray(solids_flux_n), d) * np.asarray(mesh.faceNormals)


class ChargedTwoFluid2D(TwoFluid2D):
    """TwoFluid2D with the charge (module docstring).

    Arguments as :class:`TwoFluid2D` (the solids body force is this class's n Q E at the faces), plus: ``wall``
    (:class:`tribopde.materials.Wall`: potential, q_eq or dphi/delta_c, e, Y, nu of the side walls), ``Q0``
    [C] the initial uniform charge per particle, ``wall_charging`` (False: no charge exchange at the walls),
    ``solver`` (ChargeTransport's linear solver, default ``auto``), ``wall_layer`` (ChargeTransport's wall closure:
    ``auto``, default, or ``taylor``; module docstring).  Attributes: ``charge`` (the
    ChargeTransport), ``Q``, ``phi``, ``number_flux``, ``wall_exchange`` [C per m depth]."""

    def __init__(self, mesh, particle, gas, choice, friction, alpha0, theta0, *, wall, Q0=0.0,
                 wall_charging=True, solver="auto", wall_layer="auto", **flow):
        import fipy as fp

        from .charge import ChargeTransport
        super().__init__(mesh, particle, gas, choice, friction, alpha0, theta0, wall=wall, **flow)
        self.wall, self.wall_factor = wall, 1.0 if wall_charging else 0.0
        self.number_flux = fp.FaceVariable(mesh=mesh, rank=1, value=0.0)
        periodic = not bool(np.any(np.asarray((mesh.facesLeft & mesh.exteriorFaces).value)))
        sides = () if periodic else (("left", wall), ("right", wall))
        self.charge = ChargeTransport(mesh, particle, self.alpha, self.theta, choice, g0=self.g0,
                                      number_flux=self.number_flux, walls=sides, scheme="euler", solver=solver,
                                      wall_conductivity_factor=self.wall_factor, wall_layer=wall_layer)
        self.Q, self.phi = self.charge.Q, self.charge.phi
        if wall_layer == "auto":
            self._inner_faces()
        self.Q.setValue(Q0)
        self.force_scale = 1.0   # a factor on n Q E in the momentum (a homotopy's; riser_transient's pseudo-transient)
        self.charge.solve_potential()
        self.charge.restart()  # the first old value n Q is the initial one, before alpha moves
        self.wall_exchange = 0.0

    def fields(self):
        """The flow's cell fields and the charge Q [C] and potential phi [V]."""
        return {**super().fields(), "Q": self.Q, "phi": self.phi}

    # -- the force ----------------------------------------------------------------------------------
    def face_field(self):
        """E.n [V/m] at every face (FiPy's face normals): -dphi/dn inside, the wall field at conducting walls,
        0 on the other boundary faces."""
        E_n = -normal_component(self.phi.faceGrad, self.mesh)
        E_n = np.where(self.exterior, 0.0, E_n)
        for w in self.charge.walls:
            E_n = np.where(w.faces, -np.asarray(w.field.value), E_n)  # E_w.k with k = -n into the flow
        return E_n

    def electric_force(self):
        """n Q E [N/m3] at the cells, (2, N), E the cell field of :meth:`face_field` (a diagnostic: the momentum
        balance takes :meth:`face_body_force`, which differs from it in wall cells with an unresolved layer)."""
        E = reconstruct_cell_vector(self.face_field(), self.mesh)
        return np.asarray((self.charge.n * self.Q).value) * E

    def face_body_force(self):
        """f_n = (n Q)_f E_n [N/m3] at the faces, (n Q)_f the arithmetic mean of the face's two cells and E_n of
        :meth:`face_field`: the steady riser's lateral balance P_p,i+1 - P_p,i = -(nQ)_f (phi_i+1 - phi_i) is
        the (F) of a face where the velocities vanish.  A wall cell with an unresolved layer
        (:meth:`layer_force`) enters (n Q)_f with its bulk charge n Q_N, and its inner face takes the layer's
        force in addition."""
        nQ = np.array((self.charge.n * self.Q).value)      # a copy: its wall cells may be changed below
        extra = np.zeros(self.mesh.numberOfFaces)
        for w in self.charge.walls:
            u = np.asarray(getattr(w.unresolved, "value", w.unresolved)) > 0
            if not np.any(u & w.faces):
                continue
            faces = np.nonzero(u & w.faces)[0]
            cells = np.asarray(self.mesh.faceCellIDs[0])[faces]
            nQ[cells] = np.asarray(self.charge.n.value)[cells] * np.asarray(self.charge.bulk.value)[faces]
            extra[self._inner_face[faces]] += self.layer_force(w)[faces] * self._inner_sign[faces]
        return self.force_scale * (self._face(nQ) * self.face_field() + extra)

    def layer_force(self, w):
        r"""The layer's force on the cell scale [N/m3] along k (into the flow) at the inner face of each wall cell
        of wall ``w`` (values at its wall faces; use where ``w.unresolved``).  In a wall cell wider than the
        screening length the charge's excess over the next cell's Q_N lies in the layer
        rho_l = n (Q_w - Q_N) exp(-x/lambda) (boundaries.wall_layer_profile), of sheet charge sigma_l = n (Q_w -
        Q_N) lambda, in the field E(x) = E_w.k + (sigma_l/eps0)(1 - exp(-x/lambda)).  Its force rho_l E presses
        the layer onto the wall (borne there, not by the cell's faces), so the wall cell takes its bulk charge
        in (n Q)_f; but at rest it raises the solids pressure in the layer (dP_s/dx = rho_l E), and the layer
        holds the extra solids V_l = int (P_s - P_out)/P_s' dx = -M_1/P_s' per unit wall area at the pressure
        P_out outside it, M_1 = int_0^inf x rho_l E dx = sigma_l lambda (E_w.k + 3 sigma_l/(4 eps0)) (< 0 when the
        force points to the wall; integrated by parts from P_s - P_out = -int_x^inf rho_l E dx').  The wall
        cell's P_s, a function of its mean alpha, is then high by P_s' V_l/(2 delta) = -M_1/(2 delta); the inner
        face (centre distance d_PN) corrects that with

            f.k = M_1/(2 delta d_PN)

        (negative: toward the wall).  It holds up to exp(-2 delta/lambda) (the layer's tail beyond the cell)."""
        n = np.asarray(self.charge.n.arithmeticFaceValue)
        lam = np.asarray(w.screening.value)
        with np.errstate(over="ignore", invalid="ignore"):
            sheet = n * (np.asarray(w.charge.value) - np.asarray(self.charge.bulk.value)) * lam
            moment = sheet * lam * (np.asarray(w.field.value) + 0.75 * sheet / np.asarray(
                self.charge.eps.arithmeticFaceValue))
            return np.where(w.faces, moment / (2 * self._wall_delta * self._inner_distance), 0.0)

    def _inner_faces(self):
        """For each wall face: the wall cell's face towards the next cell (``_inner_face``), k.n there
        (``_inner_sign``, k into the flow), the centre distance of the two cells (``_inner_distance``) and the
        wall cell's half width (``_wall_delta``)."""
        m, nf = self.mesh, self.mesh.numberOfFaces
        ids = np.asarray(m.faceCellIDs.filled(-1)) if hasattr(m.faceCellIDs, "filled") else np.asarray(m.faceCellIDs)
        centres, normals = np.asarray(m.cellCenters), np.asarray(m.faceNormals)
        faces_x = np.asarray(m.faceCenters)
        self._inner_face, self._inner_sign = np.zeros(nf, dtype=int), np.zeros(nf)
        self._inner_distance, self._wall_delta = np.ones(nf), np.ones(nf)
        inner = self.charge._inner
        for f in np.nonzero(self.charge._wall_faces)[0]:
            c, N = ids[0, f], inner[f]
            shared = np.nonzero(((ids[0] == c) & (ids[1] == N)) | ((ids[0] == N) & (ids[1] == c)))[0][0]
            k = -normals[:, f]                       # the outward normal of a boundary face, reversed
            self._inner_face[f], self._inner_sign[f] = shared, float(k @ normals[:, shared])
            self._inner_distance[f] = float(np.linalg.norm(centres[:, N] - centres[:, c]))
            self._wall_delta[f] = abs(float(normals[:, f] @ (faces_x[:, f] - centres[:, c])))

    # -- stepping -----------------------------------------------------------------------------------
    def _try_step(self, dt):
        super()._try_step(dt)
        self.number_flux.setValue(number_flux_vector(self.solids_flux_n, self.mesh, self.p.d))
        self.charge.step(dt)
        self.wall_exchange += dt * self.wall_current()

    def _store(self):
        return super()._store(), np.array(self.Q.value), np.array(self.phi.value)

    def _restore(self, saved):
        flow, Q, phi = saved
        super()._restore(flow)
        self.Q.setValue(Q)
        self.phi.setValue(phi)

    # -- diagnostics --------------------------------------------------------------------------------
    def wall_current(self):
        """Charge given to the particles by the walls per unit time [C/s per m depth]: the sum over the wall
        faces of (h (q_eq - Q_w) + sigma'_qw E_w.k) A_f (closures.md 3.5; h = 2 sigma'_qw/(pi eps0 d^2),
        sigma'_qw = sigma_qw/(1 - gamma_q), the wall-cell alpha and Theta), with Q_w and E_w.k the wall
        values of ChargeTransport."""
        if not self.charge.walls:
            return 0.0
        p, a, th = self.p, self.alpha, self.theta
        sqw = self.wall_factor * sigma_qw(p, self.wall, a, th, self.g0, self.choice.wall_conductivity)
        gq = gamma_q(p, self.wall, th)
        sp = np.asarray((sqw / (1 - gq)).arithmeticFaceValue)
        h = np.asarray(robin_coefficient(sqw, gq, p.d).arithmeticFaceValue)
        q_eq, area = self.wall.equilibrium_charge(p), np.asarray(self.mesh._faceAreas)  # FiPy: no public name
        total = 0.0
        for w in self.charge.walls:
            flux = h * (q_eq - np.asarray(w.charge.value)) + sp * np.asarray(w.field.value)
            total += parallel.face_sum(self.mesh, flux * area, w.faces)
        return total

    def total_charge(self):
        """int n Q dV [C per m depth]."""
        return self.charge.total_charge()

    def mean_charge(self):
        """Particle-averaged charge int n Q dV / int n dV [C]."""
        return self.total_charge() / parallel.integral(self.charge.n, self.mesh)


__all__ = ["ChargedTwoFluid2D", "number_flux_vector"]
