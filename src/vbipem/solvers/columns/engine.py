"""The shared engine: excitation blocks through the coupled system, outputs accumulated.

PEM and MCM differ only by their blocks (pseudo-excitations vs samples) and by how the
per-step outputs are reduced (Σ |ỹ|² vs sample moments). Everything else is shared: the
operator of Eq. 32 (:mod:`vbipem.coupling.system`), the time stepping
(:mod:`vbipem.solvers.integration.stepper`: the damping-free trapezoidal steps of D-30 under perfect
contact with a train, otherwise the general Newmark rule) and the output definitions
(:mod:`vbipem.response.outputs`), which this module evaluates from the blocks' inputs and
the state.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.coupling.residual_coordinates import StructureBlocks
from vbipem.coupling.system import CoupledSystem
from vbipem.forked import blas_threads, resolve_workers
from vbipem.kinematics import analysis_end, analysis_start
from vbipem.linalg import rmatmul
from vbipem.response.low_pass import StepLowPass, bridge_acceleration_rows
from vbipem.response.outputs import case_layout
from vbipem.response.relative import relative_rows
from vbipem.solvers.blocks.approach_ground import ApproachGround
from vbipem.solvers.blocks.contract import ExcitationBlock
from vbipem.solvers.columns.step_structure import StepStructure
from vbipem.solvers.integration.modal_trapezoid import ModalTrapezoid, mc_apply, uses_trapezoid
from vbipem.solvers.integration.newmark import GeneralNewmark
from vbipem.solvers.integration.residual_trapezoid import (
    ResidualOperator,
    ResidualTrapezoid,
    uses_trapezoid_residual,
)
from vbipem.solvers.integration.shared_operator import OperatorRing
from vbipem.solvers.integration.step_inputs import Excitation, StepInputs
from vbipem.solvers.integration.stepper import SharedSteps, StepGrid, run_steps
from vbipem.vehicle.wheel_loads import wheel_pair

log = logging.getLogger(__name__)

Array = NDArray[np.float64]


def time_grid(system: CoupledSystem) -> Array:
    """t_k = t_first + k dt from the start of the analysis window
    (:func:`vbipem.kinematics.analysis_start`, ≤ 0) to its end
    (:func:`vbipem.kinematics.analysis_end`) for the system's case: the window of
    ``system.kinematics`` for a system built from, or set to
    (:func:`vbipem.coupling.system.with_case`), the case it runs."""
    case = system.case
    dt = case.analysis.dt_s
    x_w0, x_s = system.kinematics.x_w0, system.structure.x_supports
    t_end = analysis_end(case, x_w0, x_s)
    t_first = analysis_start(case, x_w0, x_s)
    n_steps = max(1, math.ceil((t_end - t_first) / dt - 1e-9))
    return np.asarray(t_first + np.arange(n_steps + 1) * dt, dtype=np.float64)


def run_in_steps(case: Case, blocks: Sequence[ExcitationBlock], dt: float) -> int:
    """Steps integrated before the window starts: ``analysis.run_in_s / dt``, or 0 when
    every block is at rest before the window (seismic blocks: ``at_rest_before_zero``: the
    window starts before anything seismic moves, D-36) and the system starts at rest there
    anyway."""
    if all(b.at_rest_before_zero for b in blocks):
        return 0
    return round(case.run_in_s / dt)


def describe_run_in(case: Case) -> str:
    """The run-in of ``case`` in words for the log: its seconds and where they come from."""
    if case.analysis.run_in_s == "auto":
        return (
            f'{case.run_in_s:.3f} s, analysis.run_in_s = "auto": 1 s taper + decay of the '
            "slowest vehicle mode"
        )
    return f"{case.run_in_s:g} s, analysis.run_in_s"


class Engine:
    """Drives blocks of columns through the coupled system and evaluates all outputs.

    A block (:class:`vbipem.solvers.blocks.contract.ExcitationBlock`) is a set of integrator columns
    with a ``name`` and a column count ``m`` that drives the wheelsets (effective
    irregularity r, ṙ, r̈, each 3 N_w × m), the supports (ground motions u_g, u̇_g, ü_g, each
    n_g × m: n_b rows per seismic component, direction-major, in the order of the block's
    ``directions`` — ground DOF offsets y = 1, z = 2 — or of ``system.seismic_directions``
    if it has none) and/or carries wheel loads (contact forces carried with the wheelsets,
    e.g. the static loads of the self-weight, 3 N_w × m), as its flags say; ``complex =
    False`` marks real blocks (MCM).
    """

    def __init__(
        self, system: CoupledSystem, blocks: Sequence[ExcitationBlock], fast: bool = True
    ) -> None:
        #: use the damping-free trapezoidal step where it applies (perfect contact, a train
        #: on the structure, no raw state wanted); False forces the general Newmark path
        self.fast = fast
        #: (ring, worker) where forked workers share the per-step operator (accumulate)
        self.operator_share: tuple[OperatorRing, int] | None = None
        self.sys = system
        self.blocks = list(blocks)
        self.m = sum(b.m for b in self.blocks)
        self.has_ground = any(b.drives_ground for b in self.blocks)
        self.has_loads = any(b.carries_loads for b in self.blocks)
        self.complex = any(b.complex for b in self.blocks)
        self.load_cols, self.seismic_idx = self._column_groups()
        case = system.case
        st = system.structure
        phi = system.modes.phi
        self.formulation = case.analysis.seismic_formulation
        self.damping_term = case.analysis.seismic_damping_term
        nb = system.n_supports
        #: ground DOF offsets of the ground inputs (y 1, z 2), direction-major rows
        self.directions = self._ground_directions()
        # ground partition: support j's DOF in direction d is column 3 j + d
        self.ground_cols = np.concatenate([np.arange(nb) * 3 + d for d in self.directions])
        # output rows of the bridge, in modal and ground coordinates
        rows_y, rows_z, gyz = self._absolute_rows(st)
        #: the ground inputs' columns of the absolute rows (y, z), or None
        self.Oyz_g: tuple[Any, Any] | None = gyz
        # lateral and vertical rows stacked: one pass over q for both directions; below
        # them the relative displacements' rows (span midpoints relative to the girder ends,
        # then the piers' drifts y, x: vbipem.response.relative)
        self.n_out_y = rows_y.shape[0]
        rel_f, rel_g = relative_rows(st)
        rel_g = rel_g[:, self.ground_cols]
        #: the relative rows' count (the last rows of Oyz)
        self.n_out_rel = rel_f.shape[0]
        self.Oyz = np.vstack(
            [np.asarray(rows_y @ phi), np.asarray(rows_z @ phi), np.asarray(rel_f @ phi)]
        )
        #: the relative rows' ground part: u_rel = rel_f u_f + rel_g u_g
        self.Orel_g = np.asarray(rel_g.toarray())
        if self.has_ground:
            if self.formulation == "decomposition":
                if system.R is None:
                    raise ValueError(
                        "ground blocks under the decomposition formulation need the "
                        "quasi-static influence R: build the system with_seismic=True"
                    )
                Rg = system.R[:, self.ground_cols]
                self.Rg = Rg
                oy, oz = np.asarray(rows_y @ Rg), np.asarray(rows_z @ Rg)
                self.Oyz_g = (oy, oz) if gyz is None else (oy + gyz[0], oz + gyz[1])
                # u_f = Φ q + R u_g: the quasi-static part of the relative rows
                self.Orel_g = self.Orel_g + np.asarray(rel_f @ Rg)
                # inertial load −Φᵀ(M R + M_fg) ü_g (Eq. 40) and the damping twin (Eq. 39)
                self.Lm = -np.asarray(phi.T @ (st.M @ Rg + st.M_fg[:, self.ground_cols]))
                self.Lc = -np.asarray(phi.T @ (st.C @ Rg + st.C_fg[:, self.ground_cols]))
            else:
                self.Lk = -np.asarray(phi.T @ st.K_fg[:, self.ground_cols])
                self.Lc = -np.asarray(phi.T @ st.C_fg[:, self.ground_cols])
                self.Lm = -np.asarray(phi.T @ st.M_fg[:, self.ground_cols])
        #: start of the output window, s (the time grid's first point)
        self.t0 = system.kinematics.t_first_s
        #: the travelling ground under the approaches at the wheels (D-36), or None
        self.approach = self._approach_ground()
        tr = system.train
        self.body_y = np.asarray(tr.body_lateral_v_index, dtype=int)
        self.body_z = np.asarray(tr.body_vertical_v_index, dtype=int)
        self.layout = case_layout(case, system)
        self._cache_k = -1
        self._cache: StepInputs | None = None
        #: this run's structure blocks of the residual rail and its residual output rows
        self.step_structure = StepStructure(system, self.n_out_y, st.n_spans, self.n_out_rel)
        self._constant: tuple[Any, ...] | None = None
        self._ex_buf: tuple[Any, Any, Any] | None = None

    def _ground_directions(self) -> tuple[int, ...]:
        """The seismic directions the ground blocks drive (one set for all of them), or the
        system's where they do not say."""
        found = {
            tuple(int(d) for d in dirs)
            for b in self.blocks
            if b.drives_ground and (dirs := b.directions) is not None
        }
        if len(found) > 1:
            raise ValueError(f"ground blocks drive different seismic directions: {sorted(found)}")
        return found.pop() if found else tuple(self.sys.seismic_directions)

    def _absolute_rows(self, st: Any) -> tuple[Any, Any, tuple[Any, Any] | None]:
        """The absolute output rows (free part) in y and z: span midpoints, pier tops, deck
        output points (``Structure.deck_rows``), and the ground's own part of them on the
        ground inputs' columns (nonzero only for deck points in an end span), or None."""
        rows_y, rows_y_g = st.deck_rows("y", ground=True)
        rows_z, rows_z_g = st.deck_rows("z", ground=True)
        #: spans and piers among the absolute rows of each direction (the points follow)
        self.n_spans_out, self.n_piers_out = st.n_spans, st.pier_xyz.shape[0]
        gyz = None
        if rows_y_g.nnz or rows_z_g.nnz:
            gyz = (
                np.asarray(rows_y_g[:, self.ground_cols].toarray()),
                np.asarray(rows_z_g[:, self.ground_cols].toarray()),
            )
        return rows_y, rows_z, gyz

    def _column_groups(self) -> tuple[list[slice], Any]:
        """The columns of the blocks that carry wheel loads (slices), and those that carry
        ground motion (the seismic blocks'): the ground terms are formed there only, not on
        the track columns where they are zero (a slice where they are one run)."""
        load_cols: list[slice] = []
        seismic: list[Any] = []
        col = 0
        for b in self.blocks:
            if b.carries_loads:
                load_cols.append(slice(col, col + b.m))
            if b.drives_ground:
                seismic.append(np.arange(col, col + b.m))
            col += b.m
        sc = np.concatenate(seismic) if seismic else np.zeros(0, dtype=int)
        idx: Any = slice(None) if sc.size == self.m else sc
        if sc.size and sc.size < self.m and np.all(np.diff(sc) == 1):
            idx = slice(int(sc[0]), int(sc[-1]) + 1)  # one block: a view
        return load_cols, idx

    def static_start(self) -> NDArray[np.bool_]:
        """Real integrator columns that start in static equilibrium (x = K⁻¹ F, ẋ = ẍ = 0)
        instead of at rest: those of the blocks that ask for it (``static_start``: the
        train's weight on a track already deflected under it, D-42); complex column j is
        real columns 2j, 2j + 1."""
        mask = self.block_columns(lambda b: b.static_start)
        return np.repeat(mask, 2) if self.complex else mask

    def block_columns(self, which: Callable[[ExcitationBlock], bool]) -> NDArray[np.bool_]:
        """The columns (of the m) of the blocks for which ``which`` is true."""
        mask = np.zeros(self.m, dtype=bool)
        col = 0
        for b in self.blocks:
            if which(b):
                mask[col : col + b.m] = True
            col += b.m
        return mask

    def _approach_ground(self) -> ApproachGround | None:
        """The travelling approach ground at the wheels (D-36), or None where it vanishes;
        every ground block must then give its motions off the support grid (``ground_at``)."""
        if not self.has_ground:
            return None
        sys_ = self.sys
        ag = ApproachGround.from_case(
            sys_.case,
            sys_.kinematics,
            sys_.structure.x_supports,
            self.directions,
            fastener_x=sys_.structure.fastener_x,
        )
        missing = [b.name for b in self.blocks if b.drives_ground and not b.ground_off_grid]
        if ag is not None and missing:
            raise ValueError(f"ground blocks without ground_at (approach ground): {missing}")
        return ag

    # ---- per-step evaluation ---------------------------------------------------------------
    def excitation(self, t: float, reuse: bool = False) -> Excitation:
        """The blocks' inputs at time t: effective irregularities r_e, ṙ_e, r̈_e at the
        wheelsets (3 N_w × m: track input plus, in the decomposition, the quasi-static rail
        motion W_g u_g; also stacked as ``r3``, 3 × 3 N_w × m), support motions u_g, u̇_g, ü_g,
        the modal seismic load on the seismic columns ``fg`` (n_q × their number; ``fq`` is
        it on all m columns when every column is seismic, else None) and the carried wheel
        loads (3 N_w × m or None).

        With ``reuse`` the arrays are the engine's own buffers, overwritten by the next call
        (the trapezoidal step uses them within its step only): every block rewrites its
        columns, blocks with ``wheel_inputs_into`` only their nonzero rows."""
        sys_ = self.sys
        nw3 = 3 * sys_.n_wheelsets
        n_g = self.ground_cols.size
        dtype = complex if self.complex else float
        buf = self._ex_buf if reuse else None
        if buf is None:
            # r, ṙ, r̈ stacked in one array: the trapezoidal step applies them in one product
            r3 = np.zeros((3, nw3, self.m), dtype)
            ug3 = np.zeros((3, n_g, self.m), dtype)
            loads = np.zeros((nw3, self.m), dtype) if self.has_loads else None
            if reuse:
                self._ex_buf = buf = (r3, ug3, loads)
        else:
            r3, ug3, loads = buf
            if self.has_ground:  # the quasi-static rail motion is added there below
                r3[:, :, self.seismic_idx] = 0.0
        r, rd, rdd = r3[0], r3[1], r3[2]
        ug, ugd, ugdd = ug3[0], ug3[1], ug3[2]
        approach = self.approach.state(t) if self.approach is not None else None
        approach_blocks: list[tuple[ExcitationBlock, slice]] = []
        col = 0
        for b in self.blocks:
            sl = slice(col, col + b.m)
            if b.drives_wheels:
                b.wheel_inputs_into(t, r[:, sl], rd[:, sl], rdd[:, sl])
            if b.drives_ground:
                ug[:, sl], ugd[:, sl], ugdd[:, sl] = b.ground_inputs(t)
                if approach is not None:
                    approach_blocks.append((b, sl))
            if loads is not None and b.carries_loads:
                loads[:, sl] = b.wheel_loads(t)
            col += b.m
        # contact "creep": the rails' own velocity inside ṙ_e, not seen by the creepage (D-205)
        rdm = np.zeros_like(rd) if sys_.contact == "creep" else None
        if self.approach is not None and approach is not None:
            self._approach_into(t, approach, approach_blocks, r3, ug3, rdm)
        fq = fg = None
        if self.has_ground:
            gi = self.seismic_idx
            g0, g1, g2 = ug[:, gi], ugd[:, gi], ugdd[:, gi]
            if self.formulation == "decomposition":
                Wg, Wgd, Wgdd = sys_.contact_rows(t, self.Rg)
                r[:, gi] += rmatmul(Wg, g0)
                wg1 = rmatmul(Wg, g1)
                rd[:, gi] += rmatmul(Wgd, g0) + wg1
                if rdm is not None:
                    rdm[:, gi] += wg1
                rdd[:, gi] += rmatmul(Wgdd, g0) + 2.0 * rmatmul(Wgd, g1) + rmatmul(Wg, g2)
                fg = rmatmul(self.Lm, g2)
                if self.damping_term:
                    fg = fg + rmatmul(self.Lc, g1)
            else:
                fg = rmatmul(self.Lk, g0) + rmatmul(self.Lc, g1) + rmatmul(self.Lm, g2)
            if fg.shape[1] == self.m:
                fq = fg
        rd_conv = None if rdm is None else rd - rdm
        return Excitation(r, rd, rdd, r3, ug, ugd, ugdd, fq, fg, loads, rd_conv)

    def _approach_into(
        self,
        t: float,
        approach: Any,
        blocks: list[tuple[ExcitationBlock, slice]],
        r3: Any,
        ug3: Any,
        rdm: Any,
    ) -> None:
        """The approach ground's correction of each ground block's wheel inputs (in place);
        ``rdm`` (or None) receives the rails' own velocity in it (contact "creep")."""
        assert self.approach is not None
        for b, sl in blocks:
            ground = (ug3[0][:, sl], ug3[1][:, sl], ug3[2][:, sl])
            wheel = (r3[0][:, sl], r3[1][:, sl], r3[2][:, sl])
            material = None if rdm is None else rdm[:, sl]
            self.approach.add_to(t, b, ground, wheel, approach, material=material)

    def inputs(self, k: int, t: float) -> StepInputs:
        """Eq. 32's matrices, contact rows and load at step k (time t), kept until another
        step is asked (the general path asks for them more than once per step)."""
        if k == self._cache_k and self._cache is not None:
            return self._cache
        sys_ = self.sys
        kres = sys_.residual_stiffness(t) if sys_.keeps_wheelsets and sys_.n_wheelsets else None
        if sys_.n_wheelsets or self._constant is None:
            blk = self.step_structure.blocks(t) if sys_.n_z else None
            M, C, K, (W, Wd, Wdd) = sys_.matrices_at(t, kres, structure=blk)
            if not sys_.n_wheelsets:  # no train: the operator is constant, build it once
                self._constant = (M, C, K, (W, Wd, Wdd))
        else:
            M, C, K, (W, Wd, Wdd) = self._constant
        ex = self.excitation(t)
        r, rd, rdd, fq, loads = ex.r, ex.rd, ex.rdd, ex.fq, ex.loads
        if fq is None and ex.fg is not None:  # f_g on the seismic columns only
            fq = np.zeros((ex.fg.shape[0], self.m), dtype=np.result_type(ex.fg, r))
            fq[:, self.seismic_idx] = ex.fg
        dtype = complex if self.complex else float
        static_corr = sys_.keeps_wheelsets
        if loads is not None and not static_corr:
            # moving loads: the rails feel −Wᵀ F (virtual work, Eq. 26), only in the columns
            # of the blocks that carry loads (e.g. the one self-weight column of PEM)
            fl = np.zeros((W.shape[1], self.m), dtype=dtype)
            for sl in self.load_cols:
                fl[:, sl] = -rmatmul(W.T, loads[:, sl])
            if fq is not None:  # f_q on the modal rows of the structure coordinates
                fl[fl.shape[0] - fq.shape[0] :] += fq
            fq = fl
        F = sys_.forcing_from(W, r, rd, rdd, fq, kres, rd_conv=ex.rd_conv)
        if loads is not None and static_corr:
            # the static contact loads push the wheelsets onto the rails' residual springs
            F[sys_.n_v : sys_.s_offset] -= loads
        self._cache_k = k
        self._cache = StepInputs(ex, M, C, K, W, Wd, Wdd, F, kres)
        return self._cache

    def outputs(self, k: int, t: float, x: Any, v: Any, a: Any) -> Any:
        """All outputs (layout.size × m) at step k from the state blocks."""
        c = self.inputs(k, t)
        sys_ = self.sys
        o = sys_.q_offset
        d_yz, a_yz = rmatmul(self.Oyz, x[o:]), rmatmul(self.Oyz, a[o:])
        if self.residual_outputs:  # the girder motion of the residual shapes (D-49)
            P, Pd, Pdd = self.residual_output_rows(t)
            z0 = o - sys_.n_z
            z, zd, zdd = x[z0:o], v[z0:o], a[z0:o]
            d_yz = d_yz + rmatmul(P, z)
            a_yz = a_yz + rmatmul(P, zdd) + rmatmul(2.0 * Pd, zd) + rmatmul(Pdd, z)
        Fc = None
        if sys_.n_wheelsets:
            ex = c.ex
            Fc = sys_.contact_force(
                *(c.W, c.Wd, c.Wdd, x, v, a, ex.r, ex.rd, ex.rdd, c.kres),
                rd_conv=ex.rd_conv,
            )
            if ex.loads is not None and sys_.contact == "perfect":
                Fc = Fc + ex.loads  # under the static correction Fc already is the total
        return self.stack(c.ex, d_yz, a_yz, a[self.body_y], a[self.body_z], Fc)

    @property
    def threads(self) -> int:
        """BLAS threads of the time stepping: ``analysis.blas_threads`` for the run's
        processes (:func:`vbipem.forked.blas_threads`)."""
        an = self.sys.case.analysis
        return blas_threads(an.blas_threads, resolve_workers(an.workers))

    @property
    def residual_outputs(self) -> bool:
        """Whether the bridge outputs take in the residual coordinates' girder motion (the
        residual rail with a train on it, decisions.md D-49)."""
        band = self.sys.residual
        return bool(self.sys.n_z) and band is not None and band.outputs is not None

    def residual_output_rows(
        self, t: float, blocks: StructureBlocks | None = None
    ) -> tuple[Any, Any, Any]:
        """P, Ṗ, P̈ of the residual coordinates on the rows of ``Oyz`` at time t
        (:meth:`StepStructure.output_rows`, from ``blocks`` or this run's blocks of t)."""
        return self.step_structure.output_rows(t, blocks)

    def stack(self, c: Excitation, d_yz: Any, a_yz: Any, car_y: Any, car_z: Any, Fc: Any) -> Any:
        """The output block from the bridge rows Oyz q, Oyz q̈ (modal part; the relative
        displacements' rows last, their accelerations unused), the car-body
        accelerations and the total contact forces (3 N_w × m); adds the quasi-static
        (ground) part of the bridge motion in the decomposition."""
        Y = np.zeros((self.layout.size, d_yz.shape[1]), dtype=d_yz.dtype)
        L = self.layout.slices
        ny = self.n_out_y
        nyz = 2 * ny
        dy, dz, drel = d_yz[:ny], d_yz[ny:nyz], d_yz[nyz:]
        ay, az = a_yz[:ny], a_yz[ny:nyz]
        if self.has_ground:  # the ground's part of the relative rows
            gi = self.seismic_idx
            drel[:, gi] += rmatmul(self.Orel_g, c.ug[:, gi])
        if self.has_ground and self.Oyz_g is not None:  # decomposition, or points by an abutment
            gi = self.seismic_idx
            ug, ugdd = c.ug[:, gi], c.ugdd[:, gi]
            oy, oz = self.Oyz_g
            dy[:, gi] += rmatmul(oy, ug)
            dz[:, gi] += rmatmul(oz, ug)
            ay[:, gi] += rmatmul(oy, ugdd)
            az[:, gi] += rmatmul(oz, ugdd)
        ns, npr = self.n_spans_out, self.n_piers_out
        Y[L["bridge_lateral_displacement"]] = dy[:ns]
        Y[L["bridge_vertical_displacement"]] = dz[:ns]
        Y[L["pier_top_lateral_displacement"]] = dy[ns : ns + npr]
        Y[L["bridge_point_lateral_displacement"]] = dy[ns + npr :]
        Y[L["bridge_point_vertical_displacement"]] = dz[ns + npr :]
        Y[L["bridge_point_lateral_acceleration"]] = ay[ns + npr :]
        Y[L["bridge_point_vertical_acceleration"]] = az[ns + npr :]
        ny = ns
        nrel = 2 * ns
        Y[L["bridge_lateral_relative_displacement"]] = drel[:ny]
        Y[L["bridge_vertical_relative_displacement"]] = drel[ny:nrel]
        npier = (drel.shape[0] - nrel) // 2
        Y[L["pier_lateral_drift"]] = drel[nrel : nrel + npier]
        Y[L["pier_longitudinal_drift"]] = drel[nrel + npier :]
        Y[L["bridge_lateral_acceleration"]] = ay[:ns]
        Y[L["bridge_vertical_acceleration"]] = az[:ns]
        if Fc is not None:
            Y[L["car_lateral_acceleration"]] = car_y
            Y[L["car_vertical_acceleration"]] = car_z
            fy, fz, mx = Fc[0::3], Fc[1::3], Fc[2::3]
            Y[L["wheel_lateral_force"]] = fy
            Y[L["wheel_vertical_force"]] = fz
            Y[L["wheel_left_load"]], Y[L["wheel_right_load"]] = wheel_pair(fz, mx, self.sys.gauge)
        return Y

    # ---- run ------------------------------------------------------------------------------
    def _band_limited(
        self, reduce: Callable[[int, Any], None], dt: float
    ) -> Callable[[int, Any], None]:
        """``reduce`` behind the bridge accelerations' low-pass filter
        (``analysis.bridge_acceleration_cutoff_hz``, :mod:`vbipem.response.low_pass`), from
        rest at the first output time; ``reduce`` itself where the case asks for none."""
        cut = self.sys.case.analysis.bridge_acceleration_low_pass_hz
        if cut is None:
            return reduce
        rows = bridge_acceleration_rows(self.layout.slices)
        warped = self.block_columns(lambda b: b.prewarped)  # prewarped frequencies (D-48)
        if not warped.any():
            filters = [StepLowPass(cut, dt, rows)]
        else:  # prewarped columns through the filter matched to them, others not
            filters = [StepLowPass(cut, dt, rows, True, cols=np.flatnonzero(warped))]
            if not warped.all():
                filters.append(StepLowPass(cut, dt, rows, cols=np.flatnonzero(~warped)))

        def filtered(k: int, Y: Any) -> None:
            for low_pass in filters:
                low_pass(Y)
            reduce(k, Y)

        return filtered

    def run(
        self,
        times: Array,
        reduce: Callable[[int, Any], None],
        progress: Callable[[int], None] | None = None,
        state: Callable[[int, Any, Any, Any], None] | None = None,
        steps: Callable[[int, int], None] | None = None,
    ) -> None:
        """Integrate over ``times`` (uniform, from the window start ``t0``) and call
        ``reduce(k, Y)`` every step.

        ``progress(k)`` follows the window's steps (k = 1 … n_t − 1); ``steps(i, n)``, if
        given, every step integrated, the run-in's first (i = 1 … n, n − (n_t − 1) of them
        before t = 0). ``state(k, x, v, a)``, if given, also receives the raw state blocks. With
        ``analysis.run_in_s`` = T > 0 the integration starts at t = −T (the train further
        back, the track input tapered in by the blocks) and ``reduce``/``state`` see only
        t_k = k dt ≥ 0, with k counted from t = 0. Blocks that are at rest before t = 0 (the
        seismic ones: ``at_rest_before_zero``) need no run-in; if all are, it is skipped.
        """
        dt = float(times[1] - times[0]) if times.size > 1 else self.sys.case.analysis.dt_s
        k0 = run_in_steps(self.sys.case, self.blocks, dt)
        reduce = self._band_limited(reduce, dt)
        grid = StepGrid(self.t0, dt, times.size - 1 + k0, k0)

        def tick(k: int) -> None:
            if steps is not None:
                steps(k, grid.n_steps)
            if progress is not None and k > k0:
                progress(k - k0)

        threads = self.threads
        if self.fast and state is None and uses_trapezoid_residual(self.sys):
            form = ResidualTrapezoid(self, grid)
            share = None
            if self.operator_share is not None:
                ring, worker = self.operator_share
                form.factored = ring.layout["T"][0] == 0  # the ring's route
                share = SharedSteps(ring, worker, ResidualOperator.arrays, ResidualOperator.of)
            run_steps(form, grid, reduce, tick, share, threads)
        elif self.fast and state is None and uses_trapezoid(self.sys):
            run_steps(ModalTrapezoid(self, grid), grid, reduce, tick, threads=threads)
        else:
            form_g, observed = self._general(grid, reduce, state)
            run_steps(form_g, grid, observed, tick, threads=threads)

    def _general(
        self,
        grid: StepGrid,
        reduce: Callable[[int, Any], None],
        state: Callable[[int, Any, Any, Any], None] | None,
    ) -> tuple[GeneralNewmark, Callable[[int, Any], None]]:
        """The general path: :class:`~vbipem.solvers.integration.newmark.GeneralNewmark` on the
        engine's M, C, K and F at t_k = t0 + (k − k0) Δt, with the structured M u + C w
        (:func:`~vbipem.solvers.integration.modal_trapezoid.mc_apply`) where the operator changes
        with the train under perfect contact; a structure without a train has a constant operator,
        factorised once. The second item turns the window's states into ``reduce``'s outputs (and
        ``state``'s raw blocks)."""
        sys_ = self.sys
        constant = sys_.n_wheelsets == 0
        engine = self

        class _Step:
            def matrices(self, k: int) -> tuple[Array, Array, Array]:
                c = engine.inputs(k, grid.time(k))
                return c.M, c.C, c.K

            def forcing(self, k: int) -> Any:
                return engine.inputs(k, grid.time(k)).F

        def structured(k: int, u: Array, w: Array) -> Array:
            c = engine.inputs(k, grid.time(k))
            return mc_apply(sys_, c.W, c.Wd, u, w)

        # the structured M u + C w pays when the operator changes (a train on the bridge)
        use_mc = not constant and sys_.contact == "perfect" and sys_.n_z == 0
        form = GeneralNewmark(
            _Step(),
            grid.dt,
            constant_operator=constant,
            static_start=self.static_start(),
            mc_product=structured if use_mc else None,
        )

        def observed(k: int, xva: tuple[Any, Any, Any]) -> None:
            x, v, a = xva
            ks = k + grid.k0
            reduce(k, self.outputs(ks, grid.time(ks), x, v, a))
            if state is not None:
                state(k, x, v, a)

        return form, observed
