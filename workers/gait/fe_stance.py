"""FE stance of a ``TemplateModel`` on CalculiX: frames, retries, pressures, metrics (issue 6).

Seed 000 §2.2 simulates "the support phases of a gait cycle" with the foot on "a rigid plate",
"a rotation angle-time series and a simulated ground-support force-time series at the talus" and
"static friction coefficient 0.6"; its outputs are the plantar pressures of the ground elements,
the COP by eq. 2.1 and the peak pressures of seven regions (Table 3). This module runs that on
the deck of :mod:`workers.gait.fe_deck` (bones one rigid body, per-set hyperelastic soft
tissue, surface-to-surface frictional contact with a rigid plate), one ccx job per frame.

Frames are independent
----------------------
Every frame starts from the undeformed model: the foot is posed at the frame's angle, the plate
touches and is then loaded to the frame's vertical GRF. Frames can therefore run in parallel
(``parallel_frames`` ccx jobs at once here; a Celery chord across workers would do the same)
and a failed frame does not poison the next. The price is path dependence:
with friction the tangential tractions depend on the slip history, and a chained stance would
carry the heel's sticking zone of loading response into mid stance, and the sign change of the
AP shear. Here each frame's shear is that of a proportional load from touch to the frame's
AP/ML GRF (the plate's horizontal dofs force-driven, ``FrameLoad.horizontal_force_n``). That is
accepted in this first step because the normal pressures — what Table 3 and eq. 2.1 use —
depend on the shear only through the tissue's lateral spreading (μ = 0.6 against stick slope
≤ 0.1 MPa/mm, issue 6); chaining (one ccx job, one step per frame) is the next step to check it.

Retries (never silent)
----------------------
A frame that fails (ccx error, NaN watchdog, time limit) is rerun down :data:`FALLBACKS`:
halved increments, then a deeper displacement-driven touch (2 mm) with a small first load
increment, then — with the MTP hinge at heel rise only — the toes laid flat on the plate
(``toes_flat``: the hinge rotation imposed, load increments of 2 %), then softer contact
(1 MPa/mm), then frictionless. The frame records every attempt and the fallback that
succeeded; the metrics carry a warning per fallback frame, and a frame that failed all of them
has zero pressure and a warning (its force balance then fails). A ``toes_flat`` rung that would
change nothing (no hinge, or ψ ≥ 0) is not run and not recorded.

``toes_flat`` is a kinematic assumption, not a numerical setting: the toes' MTP dorsiflexion is
imposed (= the heel-rise angle, toes parallel to the ground, as in walking until toe-off)
instead of resulting from the windlass spring, and the hinge moment that holds them is printed
in the ``.dat`` (``toes_rot`` RF). It exists because the free toes must otherwise be turned up
by contact at their tips, which crushes the tip pulp; a frame that needed it is flagged by name.

Pressures
---------
ccx's ``CONTACT`` block gives CPRESS per slave node, referred to the slave area at the start of
the increment (measured on the flat punch, ``test_ccx_contact``). The pressure of a plantar
element (skin triangle of :func:`workers.gait.metrics.plantar_elements`) is the mean of its
three nodes' CPRESS (zero at nodes not in contact), so Σ p·A over the elements is a quadrature
of the contact force on the undeformed skin. The force balance that the 2 % criterion checks is
the ``*CONTACT PRINT`` CF total against the applied vertical GRF; Σ p·A is reported next to it.

Measured on ``coarse`` at mid stance (frame 10 of 21, 533 N): CF_z = 533.1 N, but Σ p·A = 954 N
(1.79×), and the nodes with CPRESS > 0 carry ~8,000 mm² of lumped area against ccx's contact area
of 5,190 mm² (a 540 N run: 7,980 against 5,220).
On the flat punch the two agree to 1e-6, so the mismatch is most probably the quadrature of a
sharply bounded contact patch on coarse slave faces (edges 5–14 mm, median 8 mm): the linear
interpolant of nodal CPRESS spreads each edge node's pressure over its whole neighbouring faces,
while the penalty pressure at the integration points, which ccx sums into CF, drops to zero
inside those faces (the contact nodes' penetration is only ~0.02 mm). Integrating the penalty
law over the linear interpolant of the gap (CPRESS/k at contact nodes, the geometric gap at
open ones) still gave 620–820 N (undeformed/deformed area; the soft tissue spreads ~30 %
laterally), so that is not the whole story; a finer slave mesh is the test to run next.
The same quadrature gives too little on the heel-rise diagnosis run below (CF_z / Σ p·A = 1.53).
It is not hidden: ``FrameResult.pressure_scale``
is CF_z / Σ p·A, ``gait_metrics``' force balance (Σ p·A vs GRF) shows it, and
``scale_to_contact_force=True`` scales each frame's pressures by it (distribution from CPRESS,
total from ccx's own integral) — regional peaks then drop by the same factor.

Measured (coarse template, 10,385 soft C3D4, one ccx thread, the other core busy with other
jobs; normative loading for 69.7 kg on 21 frames)
-------------------------------------------------------------------------------------------
=========================  ======  =====  ==========  ==========  ============================
frame                      angle   GRF_z  ccx wall    increments  result
=========================  ======  =====  ==========  ==========  ============================
1 (loading response)       10.3°   281 N  14–16 s     12          nominal; heel only
5 (first peak)             0°      758 N  21 s        12          nominal
10 (valley, mid stance)    0°      533 N  24–41 s     12          nominal
15 (second peak)           −13.1°  745 N  138 s, all  —           failed all five rungs
18 (pre-swing)             −35°    442 N  212 s, all  —           failed all five rungs
=========================  ======  =====  ==========  ==========  ============================

CF_z equals the applied force to 1e-7 in every converged frame. The heel-rise frames put the
whole GRF on the forefoot and toes, rigidly joined to the rest (no MTP hinge yet) and on the
3.2 kPa filled-muscle law of the template's pads; ccx diverges there (the best rung,
``deeper_touch``, reached 92 % of the load at −13°). Diagnosis run (not a fix): with the five
forefoot pad sets at μ = 15 kPa (the order of seed 000's SWE moduli) frame 15 converges on the
nominal controls in 39 s (20 increments), CF_z = 745.0 N — but the rigid toes then take the whole
load (first toe 1,526 kPa, toes 2–5 920 kPa, metatarsal heads 0): without the MTP hinge the
heel-rise frames are not meaningful, whatever the pads. With the experimental MTP hinge
(``mtp_hinge=True``) frame 15 did not converge either: template pads, nominal 23 % and
``deeper_touch`` 17 % of the load before the cutbacks ran out; μ = 15 kPa pads, NaN in the
first load increment. At mid stance the hinged model converges on the nominal controls
(24 s, toes extended 0.11°, regional peaks within 3 % of the one-body model). There Σ p·A = 486 N (CF_z / Σ p·A =
1.53), so the nodal-CPRESS quadrature is not biased one way; it is inaccurate on coarse faces. Sensitivity at mid stance: stick slope
0.05 instead of 0.1 MPa/mm moves the regional peaks by ≤ 10 % (midfoot 81 → 89 kPa, heel
646 → 662 kPa); the frictionless rung diverged at mid stance in its second load increment, so
it is a last resort that is not known to help.

Heel rise on the MTP hinge (measured on ``coarse``, 10-frame normative stance)
-----------------------------------------------------------------------------
The hinged runs above still held the MTP joint's cartilage (194 tetrahedra with all four nodes
on the two bodies, 45 MPa): the toes turned 0.27° under ~240 N at −5.9°, the hinge was locked
and the rigid toes took the load (toes 2–5 749 kPa). ``stance_mesh.stance_mesh`` now drops that
cartilage with the hinge. One ccx job at a time, one thread, ``nice``, other jobs on the CPU:

==  ============  ==========================================  ================================  =====
#   frame         change                                      result                            ccx s
==  ============  ==========================================  ================================  =====
1   6: −5.9° 645  hinge (cartilage kept), ``deeper_touch``    NaN at 23 %                       65
2   6             hinge, cartilage dropped, ``deeper_touch``  **converged**, 29 inc., toes 8°   77
3   6             same, nominal (0.3 mm touch)                NaN, 1st load inc. (3 mm² cont.)  13
4   7: −16° 750   hinge, ``deeper_touch``                     NaN at 21 %, toe tips crushed     43
5   7             touch 10 mm, then force                     NaN at 23 %                       86
6   7             ``deeper_touch``, increments 0.02           NaN at 14 %                       60
7   7             ν 0.499 on the 3.2 kPa sets (K ×5)          NaN at 11 %, contact 181 mm²      30
8   7             toes flat (plate at the end height)         NaN at 96 %                       105
9   8: −33° 484   same                                        NaN, 1st iter. (726 faces over)   2
10  8             toes flat, plate following the toes         contact lost at 52 % of touch     22
11  7             toes flat, plate following (as 10)          NaN at 96 %                       82
12  7             deck of 11, no watchdog (6 GB cap)          SPOOLES crash after the NaN       79
13  7             toes flat, load increments 0.02             **converged**, 63 inc.            89
14  4: 0° 554     hinge, nominal                              **converged**, 12 inc., toes 3°   24
15  8             hinge, ``deeper_touch``                     increment < minimum at 10 %       53
16  8             toes flat, touch by t = 0.1, inc. 0.02      NaN at 60 % of touch step         18
==  ============  ==========================================  ================================  =====

Percentages are of the load step reached. (5) A deep displacement touch is no hybrid: ccx
starts the CLOAD of the next step from zero, so the plate falls back in its first increment.
(7) A stiffer bulk modulus made the contact smaller and failed earlier (C3D4 lock
volumetrically). (12) ccx does not recover from the NaN line search: the watchdog's kill loses
nothing. (16) 2–15 contact elements at the hallux tip while the toes turn 33°, then 363 at
once as the forefoot lands: the path is kept linear (as 13).
Converged: frame 6 CF_z = 645.1 N, contact
3,895 mm², peaks first toe 268, toes 2–5 286, MTH1 447, MTH2–3 294, MTH4–5 190, midfoot 74,
heel 0 kPa; frame 7 (``toes_flat``) CF_z = 750.0 N, 2,677 mm², first toe 963, toes 2–5 422,
MTH1 1,183, MTH2–3 584, MTH4–5 126, midfoot 7, heel 0 kPa, hinge moment 4.0 N·m; frame 4
(foot flat, hinged) CF_z = 554.0 N, peaks within 10 % of the one-body model except the toes
(first toe 196 → 83, toes 2–5 425 → 284 kPa: they extend 2.8°). Pre-swing (−33°) does not
converge on any rung.

The whole ladder, ``podotwin simulate --solver fe --fe-frames 10 --fe-mtp-hinge`` (coarse,
723 s): frames 1–4 (2.4°, 0°) nominal, 26–44 s each; frame 5 (−0.9°, 553 N) and frame 6
(−5.9°, 645 N) ``halved_increments`` (122 s and 99 s with the failed nominal; on the hinge the
first 10 % load step throws the barely touching toes, so foot-flat-to-heel-rise frames need
the smaller step — without the hinge frame 5 converged nominally); frame 7 (−16.1°, 750 N)
``toes_flat`` (180 s over five rungs); frame 8 (−33°, 484 N) failed all six rungs (194 s).
CF_z equals the GRF to 1e-7 in every converged frame: 7 of 8 loaded frames, against 5 of 8
with one rigid body.

**What the converged heel-rise frames show is a tissue-law problem, not a solver one.** The
template's forefoot pads use the filled-muscle Ogden law (μ = 3.2 kPa, ν = 0.495, so
K = 0.32 MPa: of the order of the plantar pressure itself). Their tetrahedra lose up to 91 %
of their volume (J = 0.09, smallest principal stretch 0.05 under MTH1 at −16°; J = 0.12 already
at foot flat, 764 N), which no nearly incompressible tissue does; the regional peaks of frame 7
(MTH1 1.2 MPa against seed 000 Table 3's 255 kPa) follow from that. The divergences above are
the same collapse one increment further. The fix belongs to the materials (forefoot pads with a
chamber law or SWE-personalised moduli, and a bulk modulus that keeps J near 1 — which on C3D4
needs a locking-free element), not to the load path.

**Forefoot pads at the seed 000 Table A1 cohort means** (``workers.template.materials``: hallux
and lesser toes 14.1, MTH1 10.9, MTH2–3 12.3, MTH4–5 13.6 kPa; ν 0.495) made the stance sturdy:
``podotwin simulate --solver fe --fe-frames 10 --fe-parallel 2`` on coarse converges **8 of 8
loaded frames** in 348 s (ccx 502 s over both cores), frames 1–6 nominal (22–106 s), frames 7
(−16.1°, 750 N) and 8 (pre-swing, −33°, 484 N, never converged before) on
``halved_increments``; CF_z = GRF to 1e-7, CF/Σp·A 0.61–0.94. Regional peaks over the stance
(kPa, frame in brackets): first toe 1,424 (8), toes 2–5 504 (7), MTH1 725 (7), MTH2–3 678 (7),
MTH4–5 479 (2), midfoot 124 (2), heel 580 (1); the pre-swing hallux (the whole 484 N on the
toes and MTH2–3) is the outlier. With the reshaped tarsus and the shorter dorsal fillet of
issue 3 on the same pads, 7 of 8 converge (frames 4 and 6 on ``deeper_touch``; pre-swing fails
every rung, ``softer_contact`` reaching 96 % of the load), against 3 of 8 with 3.2 kPa pads.

**With the AP/ML GRF imposed** (the default since: the plate's horizontal dofs force-driven,
friction 0.6, stick slope 0.1 MPa/mm), same command on the reshaped tarsus: 7 of 8 loaded
frames in 301 s (ccx 462 s), frames 1–5 nominal, 6 ``deeper_touch``, 7 ``toes_flat``,
pre-swing failing every rung; CF_x, CF_y equal the AP/ML GRF to 1e-4 N in every converged
frame (|GRF_xy| up to 127 N, braking −122 N at frame 2, propulsion +115 N at frame 7).
Regional peaks over the stance (kPa, without → with the shear): first toe 821 → 379, toes 2–5
1,351 → 638, MTH1 550 → 553, MTH2–3 770 → 1,119, MTH4–5 380 → 425, midfoot 127 → 192,
heel 409 → 446; inside the literature corridors of Table 3 with the shear: first toe (all
three studies) and MTH4–5 (Bryant); the forefoot peaks come from the heel-rise frames, whose
rung changed (frame 7 ``nominal`` → ``toes_flat``), so they say more about those frames'
fragility than about the shear.

**The 40 mm sub-model** (``max_height_mm=40``, ``--fe-max-height-mm 40``: the soft tissue more
than 40 mm above the sole joins the rigid bones; 6,893 of the 10,325 soft tetrahedra written)
runs the same 10-frame stance in **174 s** (the whole model 301 s) with the same 7 of 8 frames
(frame 6 nominal instead of ``deeper_touch``). Per frame, its regional peaks are within 3 % of the
whole model's at foot flat and heel rise except the midfoot (−16 to −20 % in frames 1–3) and the
heel (−8 to +7 %); over the stance: first toe 375 / 379, toes 2–5 638 / 638, MTH1 553 / 553,
MTH2–3 1,119 / 1,119, MTH4–5 428 / 425, midfoot 153 / 192, heel 455 / 446 kPa. The bones are
one rigid body, so the tissue above them carries nothing; what the cut changes is the arch's
and the heel's sides. CI runs it (``tests/workers/gait/test_fe_stance_run.py``, 7 frames,
~100 s); the command keeps the whole model by default.

Why Σ p·A ≠ CF, looked at once more (frame 2, reshaped tarsus): integrating the penalty law
p = K·g exactly over each slave triangle, with g from the frd's DISP and the plate's top, gives
0.73–1.23× CF_z over the foot-flat frames (1.00 at frame 2 only by cancellation) and 3× at heel
rise: the heel and midfoot come out 2–4× below the nodal mean, and four lesser-toe pulp
nodes (the lowest of the posed foot, z ≈ 0.1 mm) end 0.8–3.8 mm inside the plate with zero
CPRESS: ccx's few integration points per coarse slave face stay out of the plate while a node
between them is in. So the pressures cannot be recovered from the geometry either; the nodal
CPRESS mean stays, with ``scale_to_contact_force`` as the documented correction, and the toe
pulps want finer slave faces.

C3D4 against C3D10 on the foot (volumetric locking; ``docs/fe_model.md``)
-------------------------------------------------------------------------
``benchmarks/fe_locking.py`` shows C3D4 1.6–1.9× too stiff at ν = 0.495 and 3.6–5.3× at
ν = 0.499 on a bonded layer, C3D10 within the closed form's own scatter. On the foot:
frame 2 of the 10-frame coarse stance (foot flat, 0°, 764.2 N, normative loading for 69.7 kg,
MTP hinge), C3D4 force-driven (nominal, 12 increments, ccx 43 s) against C3D10 with the load
step **displacement-driven to the C3D4 plate rise** (8.374 mm; 20 increments of 0.4 mm,
ccx 604 s, 2 threads on a shared machine): the force-driven C3D10 load step diverged in its
first increment on the nominal rung (76 N threw the plate: 11,600 contact elements) and in its
second on ``deeper_touch`` (3.8 N increments), so the comparison is made at the same pose,
which is also the question asked of the fast model. Σ p·A is the corner-CPRESS quadrature
(midside quadrature, :mod:`workers.gait.fe_quadratic`, in brackets):

==========  =========  =========  =======  ==========  ==========  =======
region      F C3D4 N   F C3D10 N  ratio    peak C3D4   peak C3D10  ratio
==========  =========  =========  =======  ==========  ==========  =======
first toe   28.0       17.4       1.61     104 kPa     65 (55)     1.60
toes 2–5    130.2      74.8       1.74     368         125 (133)   2.94
MTH1        81.9       73.4       1.12     192         149 (160)   1.28
MTH2–3      117.0      89.5       1.31     184         124 (135)   1.48
MTH4–5      102.8      76.7       1.34     257         140 (164)   1.84
midfoot     181.5      137.4      1.32     149         211 (273)   0.70
heel        410.2      155.3      2.64     578         96 (112)    6.00
total CF_z  764.2      421.9      1.81     contact 5,419 mm²  6,226 mm²
Σ p·A       1,052      624 (581)           CF/Σp·A 0.727      0.676 (0.726)
==========  =========  =========  =======  ==========  ==========  =======

The C3D4/C3D10 force ratio at equal plate rise falls with the rise: 3.5 at 2.7 mm, 2.8 at
4.7 mm, 2.2 at 6.4 mm, 1.8 at 8.4 mm (the Ogden stiffening at large stretch and the growing
contact area take over from the volumetric constraint). The heel (ν = 0.499 chambers) locks
most (2.6× force, 6× peak), the ν = 0.495 sets 1.1–1.7×; the midfoot takes *more* pressure in
C3D10 once the heel softens. So of the fast model's 7–10× deficit against the C3D4 FE at the
FE's pose (heel 8–25×, midfoot 10–19×, MTH1–3 3–9×, MTH4–5 2.4–3.2×, toes 10–13×), C3D4 locking
explains ~1.8× overall, by region heel 2.6×, midfoot 1.3×, MTH1–3 1.1–1.3×, MTH4–5 1.3×, toes
1.6–1.7×; what remains against C3D10 (~4–5.5× overall: heel 3–10×, midfoot 8–14×, MTH1–3
2.5–8×, MTH4–5 1.8–2.4×, toes 6–8×) is the physical confinement of thin bonded nearly
incompressible pads (the benchmark layer in C3D10 is 3× stiffer than its free modulus at
S = 1; the pads under the calcaneus and the metatarsal heads are wider than thick) and
whatever else differs between the two models (to be checked region by region).
C3D10 at the frame's own load: a second displacement-driven run (0.448 mm increments to
11.5 mm, stopped at 10.6 mm, ~35 s per increment) crosses 764.2 N at a plate rise of
**10.0 mm** (C3D4: 8.37 mm; interpolated between 9.71 mm / 684 N and 10.16 mm / 803 N).
There, Σ p·A per region (N, C3D4 → C3D10): first toe 28 → 25, toes 2–5 130 → 138, MTH1
82 → 136, MTH2–3 117 → 147, MTH4–5 103 → 128, midfoot 182 → 191, heel 410 → 235; peaks (kPa):
first toe 104 → 92, toes 2–5 368 → 230, MTH1 192 → 316, MTH2–3 184 → 214, MTH4–5 257 → 293,
midfoot 149 → 190, heel 578 → 148 (seed 000 Table 3: heel 253, MTH1 255); contact 5,419 →
6,952 mm²; CF/Σp·A 0.727 → 0.764 (0.806 with the midside quadrature). Without the locking
the load moves from the heel to the forefoot, as the ν = 0.45 re-run did (plate 11.0 mm).
Heel rise (frame 6) on C3D10 is not run yet; C3D10 costs ~14× the ccx time of C3D4 here.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from workers.errors import InputError, TemplateError
from workers.gait.ccx_runner import DEFAULT_MEMORY_MB, CcxResult, run_ccx
from workers.gait.fe_deck import Controls, FrameLoad, write_stance_deck
from workers.gait.fe_strain import deep_sample_nodes, deep_strain
from workers.gait.frd import read_dat, read_frd
from workers.gait.loading import PHASES, STANCE_THRESHOLD_N
from workers.gait.metrics import (PLANTAR_REGIONS, GaitMetrics, PlantarElements, gait_metrics,
                                  peak_by_phase, plantar_elements)
from workers.gait.stance_mesh import Element, StanceMesh, stance_mesh
from workers.gait.toe_hinge import toe_rotation_rad

SOLVER_NAME = "fe_calculix"
#: The retry ladder: (name, change of the nominal controls). Issue 6: "A frame that does not
#: converge is retried with documented fallbacks (smaller increments, softer contact,
#: frictionless) and flagged".
FALLBACKS: tuple[tuple[str, dict], ...] = (
    ("nominal", {}),
    ("halved_increments", {"load_increment": 0.05}),
    # A deeper displacement-driven touch and a small first load increment (fe_deck.Controls).
    ("deeper_touch", {"load_increment": 0.05, "initial_increment": 0.005, "touch_mm": 2.0}),
    # With the MTP hinge at heel rise only (skipped otherwise: the deck would be deeper_touch's):
    # the toes laid flat on the plate by an imposed hinge rotation (fe_deck.Controls.toes_flat)
    # instead of being turned up by contact at their tips. A kinematic assumption, flagged.
    ("toes_flat", {"load_increment": 0.02, "initial_increment": 0.005, "touch_mm": 2.0,
                   "toes_flat": True}),
    ("softer_contact", {"load_increment": 0.05, "initial_increment": 0.005, "touch_mm": 2.0,
                        "contact_stiffness": 1.0}),
    ("frictionless", {"load_increment": 0.05, "initial_increment": 0.005, "touch_mm": 2.0,
                      "contact_stiffness": 1.0, "friction": None}),
)
#: A frame whose vertical GRF is at most this (N) is not run: the foot is off the ground
#: (seed 001 stance threshold).
UNLOADED_N = STANCE_THRESHOLD_N


@dataclass
class FrameResult:
    """One FE frame.

    Attributes
    ----------
    frame : int
        Index into the loading.
    load : FrameLoad
    ok : bool
    fallback : str or None
        Name in :data:`FALLBACKS` of the attempt that converged (``"nominal"`` if the first).
    attempts : list of dict
        Per attempt: fallback name, ok, seconds, increments, cutbacks, message.
    pressure_mpa : (E,) float array
        Pressure on the plantar elements (zero if the frame failed or was not run).
    contact_force_n : (3,) float array
        ``*CONTACT PRINT`` CF total: force of the plate on the foot (N).
    contact_area_mm2 : float
        ccx's contact area of the pair.
    pressure_force_n : float
        Σ p·A over the plantar elements.
    seconds : float
        Wall time of all attempts (ccx plus reading).
    deep_strain : (E,) float array or None
        Deep soft-tissue von Mises strain per plantar element (``workers.gait.fe_strain``);
        None when the frame failed, was unloaded, or no sample nodes were given.
    """

    frame: int
    load: FrameLoad
    ok: bool
    fallback: str | None
    attempts: list[dict]
    pressure_mpa: np.ndarray
    contact_force_n: np.ndarray
    contact_area_mm2: float
    pressure_force_n: float
    seconds: float
    deep_strain: np.ndarray | None = None

    @property
    def pressure_scale(self) -> float:
        """CF_z / Σ p·A: how far the nodal-CPRESS quadrature is from ccx's total (module doc)."""
        if self.pressure_force_n <= 0:
            return float("nan")
        return float(self.contact_force_n[2] / self.pressure_force_n)

    @property
    def shear_error_n(self) -> float:
        """|CF_xy − GRF_xy| (N) when the AP/ML GRF was imposed, else NaN."""
        imposed = self.fallback != "frictionless" and any(self.load.horizontal_force_n)
        if not self.ok or not imposed or self.load.vertical_force_n <= UNLOADED_N:
            return float("nan")
        return float(np.hypot(*(self.contact_force_n[:2] - np.asarray(self.load.horizontal_force_n))))

    @property
    def force_balance_error(self) -> float:
        """|CF_z − GRF_z| / GRF_z (NaN for an unloaded or failed frame)."""
        if not self.ok or self.load.vertical_force_n <= UNLOADED_N:
            return float("nan")
        return abs(self.contact_force_n[2] - self.load.vertical_force_n) / self.load.vertical_force_n


@dataclass
class FeStanceResult:
    """A (partial) FE stance: the frames run and, when all ran, the metrics."""

    frames: list[FrameResult]
    elements: PlantarElements
    mesh: StanceMesh
    metrics: GaitMetrics | None = None
    warnings: list[str] = field(default_factory=list)
    seconds: float = 0.0


def plantar_pressure(elements: PlantarElements, model, node_ids: np.ndarray,
                     cpress: np.ndarray) -> np.ndarray:
    """Pressure (MPa) per plantar element: the mean CPRESS of its three nodes (module docstring).

    Parameters
    ----------
    elements : PlantarElements
        With ``face_index`` into ``model.skin_faces``.
    model : TemplateModel
    node_ids : (k,) int array
        ccx node ids of the ``CONTACT`` block (model node ``i`` is id ``i + 1``).
    cpress : (k,) float array
    """
    nodal = np.zeros(len(model.nodes))
    inside = (node_ids >= 1) & (node_ids <= len(model.nodes))
    nodal[node_ids[inside] - 1] = cpress[inside]
    faces = np.asarray(model.skin_faces)[np.asarray(elements.face_index)]
    return nodal[faces].mean(axis=1)


def region_peaks_kpa(elements: PlantarElements, pressure_mpa: np.ndarray) -> dict[str, float]:
    """Peak pressure (kPa) of each seed 000 Table 3 region in one frame."""
    return {r: float(pressure_mpa[elements.region == r].max(initial=0.0) * 1000.0)
            for r in PLANTAR_REGIONS}


def _read_frame(deck_path: Path, result: CcxResult, model, elements: PlantarElements,
                strain_nodes: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float, np.ndarray | None]:
    frd = read_frd(result.frd)
    contact = frd.block("CONTACT")  # last increment of the load step
    pressure = plantar_pressure(elements, model, contact.node_ids, contact.column("CPRESS"))
    strain = None if strain_nodes is None else deep_strain(frd.block("TOSTRAIN"), strain_nodes)
    _, totals = read_dat(result.dat)
    if not totals:
        raise TemplateError(f"{deck_path.name}: no *CONTACT PRINT totals in the .dat",
                            field="ccx")
    last = totals[-1]
    return pressure, np.asarray(last.force, dtype=float), float(last.area), strain


def run_frame(mesh: StanceMesh, load: FrameLoad, workdir: Path, *, frame: int = 0,
              elements: PlantarElements | None = None, controls: Controls = Controls(),
              fallbacks=FALLBACKS, timeout_s: float = 600.0,
              memory_mb: int = DEFAULT_MEMORY_MB, threads: int = 1,
              strain_nodes: np.ndarray | None = None) -> FrameResult:
    """Run one stance frame (seed 000 §2.2) with the retry ladder of the module docstring.

    Parameters
    ----------
    mesh : StanceMesh
    load : FrameLoad
    workdir : Path
        Each attempt runs in ``workdir/<fallback>/``.
    frame : int
        Frame index (for the record and the job names).
    elements : PlantarElements, optional
        Default :func:`workers.gait.metrics.plantar_elements` of ``mesh.model``.
    controls : Controls
        Nominal controls; each fallback replaces some of them.
    fallbacks : sequence of (name, dict)
    timeout_s, memory_mb, threads
        Per attempt, passed to :func:`workers.gait.ccx_runner.run_ccx`.
    strain_nodes : (E,) int array, optional
        Deep sample node of each plantar element (:func:`workers.gait.fe_strain.deep_sample_nodes`);
        given, the frame also reads its deep-tissue strain.

    Returns
    -------
    FrameResult
        ``ok`` False when every attempt failed (the attempts say why).
    """
    model = mesh.model
    elements = plantar_elements(model) if elements is None else elements
    start = time.perf_counter()
    empty = np.zeros(elements.n_elements)
    if load.vertical_force_n <= UNLOADED_N:
        return FrameResult(frame, load, True, None, [], empty, np.zeros(3), 0.0, 0.0, 0.0)
    attempts: list[dict] = []
    for name, change in fallbacks:
        attempt_controls = replace(controls, **change)
        if change.get("toes_flat") and not toe_rotation_rad(mesh, load, attempt_controls):
            # No hinge, or no heel rise: toes_flat changes nothing, the rung would rerun the
            # previous deck (not an attempt, so not recorded).
            continue
        deck = write_stance_deck(mesh, load, Path(workdir) / name / f"frame{frame:03d}.inp",
                                 attempt_controls,
                                 heading=f"PodoTwin FE stance frame {frame} ({name})")
        result = run_ccx(deck.path, timeout_s=timeout_s, memory_mb=memory_mb, threads=threads,
                         check=False)
        record = {"fallback": name, "ok": result.ok, "seconds": result.seconds,
                  "increments": len(result.increments), "cutbacks": result.cutbacks,
                  "message": result.message()}
        attempts.append(record)
        if not result.ok:
            continue
        try:
            pressure, force, area, strain = _read_frame(deck.path, result, model, elements, strain_nodes)
        except Exception as exc:  # a run that finished but left unreadable results
            record.update(ok=False, message=f"results unreadable: {exc}")
            continue
        return FrameResult(frame, load, True, name, attempts, pressure, force, area,
                           float(pressure @ elements.area_mm2), time.perf_counter() - start, strain)
    return FrameResult(frame, load, False, None, attempts, empty, np.zeros(3), 0.0, 0.0,
                       time.perf_counter() - start)


def simulate_fe_stance(model, loading, workdir: Path, *, frames=None,
                       max_height_mm: float | None = None, mtp_hinge: bool = False,
                       element: Element = "C3D4", controls: Controls = Controls(),
                       timeout_s: float = 600.0, memory_mb: int = DEFAULT_MEMORY_MB,
                       threads: int = 1, scale_to_contact_force: bool = False,
                       parallel_frames: int = 1, shear: bool = True) -> FeStanceResult:
    """FE stance of ``model`` under ``loading`` (a ``GaitLoading``), frame by frame.

    Parameters
    ----------
    model : TemplateModel
    loading : GaitLoading
        Foot angle and GRF per frame (seed 000 §2.2).
    workdir : Path
        ``workdir/frame<k>/<fallback>/`` per attempt.
    frames : sequence of int, optional
        Frames to run (default all). The metrics of ``workers.gait.metrics`` are computed only
        when every frame ran.
    max_height_mm : float, optional
        Sub-model height (:func:`workers.gait.stance_mesh.stance_mesh`).
    mtp_hinge : bool
        Toes as a second rigid body on an MTP hinge (experimental;
        :mod:`workers.gait.toe_hinge`).
    element : {"C3D4", "C3D10"}
        Soft-tissue element (:func:`workers.gait.stance_mesh.stance_mesh`;
        ``docs/fe_model.md``: volumetric locking).
    controls, timeout_s, memory_mb, threads
        See :func:`run_frame`.
    scale_to_contact_force : bool
        Metrics on pressures scaled per frame by ``FrameResult.pressure_scale`` (module
        docstring); a warning records it.
    shear : bool
        Force-drive the plate horizontally to the AP/ML GRF (``FrameLoad.horizontal_force_n``;
        a frictionless fallback cannot, and says so); ``False`` holds it (shear frictional only).
    parallel_frames : int
        ccx jobs run at once. Frames start from the undeformed model (module docstring), so
        they are independent; each ccx is a subprocess in its own folder, so threads suffice.

    Returns
    -------
    FeStanceResult
    """
    start = time.perf_counter()
    mesh = stance_mesh(model, max_height_mm=max_height_mm, mtp_hinge=mtp_hinge, element=element)
    elements = plantar_elements(model)
    strain_nodes = deep_sample_nodes(model, elements)
    chosen = range(loading.n_frames) if frames is None else [int(f) for f in frames]
    if parallel_frames < 1:
        raise InputError(f"parallel_frames must be at least 1, got {parallel_frames}", field="parallel_frames")

    def one_frame(t: int) -> FrameResult:
        horizontal = (float(loading.grf_n[t, 0]), float(loading.grf_n[t, 1])) if shear else (0.0, 0.0)
        load = FrameLoad(float(loading.foot_angle_deg[t]), float(loading.grf_n[t, 2]), horizontal)
        return run_frame(mesh, load, Path(workdir) / f"frame{t:03d}", frame=t, elements=elements,
                         controls=controls, timeout_s=timeout_s, memory_mb=memory_mb, threads=threads,
                         strain_nodes=strain_nodes)

    with ThreadPoolExecutor(max_workers=parallel_frames) as pool:
        results = list(pool.map(one_frame, chosen))  # in frame order, whatever finishes first
    warnings = [("FE stance: the AP/ML GRF is imposed on the plate through friction 0.6"
                 if shear else "FE stance: the AP/ML GRF is not imposed (plate held horizontally; "
                 "shear is frictional only)") + "; frames start undeformed (no slip history)",
                ("FE stance: toes on an experimental MTP hinge" if mtp_hinge else
                 "FE stance: all bones are one rigid body (no MTP hinge)") + "; no skin shell"]
    for r in results:
        if not r.ok:
            warnings.append(f"frame {r.frame}: ccx failed in every fallback "
                            f"({r.attempts[-1]['message']}); its pressure is zero")
        elif r.fallback not in (None, "nominal"):
            warnings.append(f"frame {r.frame}: converged only with fallback {r.fallback!r}"
                            + (" (MTP dorsiflexion imposed: toes laid flat on the plate, not "
                               "free on the windlass spring)" if r.fallback == "toes_flat" else "")
                            + (" (no AP/ML GRF: a frictionless contact carries no shear)"
                               if shear and r.fallback == "frictionless" else ""))
    out = FeStanceResult(frames=results, elements=elements, mesh=mesh, warnings=warnings)
    scales = [r.pressure_scale for r in results if r.ok and r.pressure_force_n > 0]
    if scales:
        warnings.append(f"FE stance: CF_z / Σ p·A per frame {min(scales):.3g}–{max(scales):.3g} "
                        "(nodal CPRESS quadrature vs ccx's contact total)"
                        + ("; pressures scaled by it" if scale_to_contact_force else ""))
    if frames is None:
        pressure = np.stack([r.pressure_mpa * (r.pressure_scale if scale_to_contact_force
                                               and r.pressure_force_n > 0 else 1.0)
                             for r in results])
        strained = [r.frame for r in results if r.deep_strain is not None]
        strain = np.zeros_like(pressure)
        for r in results:
            if r.deep_strain is not None:
                strain[r.frame] = r.deep_strain
        out.metrics = gait_metrics(loading, elements, pressure, solver=SOLVER_NAME, warnings=warnings,
                                   strain_by_phase=peak_by_phase(loading, elements, strain, frames=strained))
    out.seconds = time.perf_counter() - start
    return out


#: Columns of :func:`frame_table` (``results/fe_frames.csv`` of the command line and the job).
FRAME_COLUMNS = ["frame", "foot_angle_deg", "grf_x_n", "grf_y_n", "grf_z_n", "status", "fallback",
                 "contact_force_x_n", "contact_force_y_n", "contact_force_z_n", "force_balance_error",
                 "shear_error_n", "cf_over_sum_pa", "seconds"]


def frame_table(result: FeStanceResult) -> list[list]:
    """One row per frame run: how it converged, ccx's contact force against the GRF, wall time."""
    def blank_nan(value: float, digits: int):
        return "" if np.isnan(value) else round(float(value), digits)

    return [[r.frame, round(r.load.foot_angle_deg, 3), *(round(f, 3) for f in r.load.horizontal_force_n),
             round(r.load.vertical_force_n, 3), "ok" if r.ok else "failed", r.fallback or "",
             *(round(float(f), 3) for f in r.contact_force_n), blank_nan(r.force_balance_error, 6),
             blank_nan(r.shear_error_n, 3), blank_nan(r.pressure_scale, 4), round(r.seconds, 2)]
            for r in result.frames]


def phase_frames(loading) -> dict[str, int]:
    """The four representative frames seed 000 reports (foot strike .. pre-swing)."""
    return {ph: int(loading.phase_frames[ph]) for ph in PHASES}
