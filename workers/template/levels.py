"""Mesh refinement levels of the reference template.

Issue 3 asks for three levels: ``coarse`` (at most 10k tetrahedra, for tests), ``default``
(40k–80k, built in at most 2 min on 2 cores) and ``fine`` (~150k–200k, close to the 183,076
elements of the generic model of seed 000 §2.1). Element counts follow mostly from the target
edge lengths below, tuned on the real skin and 26 bones (gmsh 4.15, one thread, on a shared
2-core machine):

=========  ========  =======  =================  ==========================  ============
level      tets      nodes    min dihedral (p1)  radius ratio min / p5 / p50  mesh / total
=========  ========  =======  =================  ==========================  ============
coarse     ~22,100   ~4,400   0.3° (17.0°)       0.004 / 0.42 / 0.71         56 s / 68 s
default    ~68,400   ~14,300  1.1° (20.4°)       0.020 / 0.49 / 0.74         21 s / 32 s
fine       ~183,200  ~37,300  8.8° (21.8°)       0.07 / 0.51 / 0.75          33 s / 50 s
=========  ========  =======  =================  ==========================  ============

(coarse and default measured 15 Dec 2026 with the reshaped tarsus, whose wedge edges brought the
smallest angles down from 2.1° / 4.0°; fine 14 Dec 2026, before the volume-fidelity refinement
and the reshape. The counts move by a few per cent when the bone or skin shapes change.)
``coarse`` misses the issue's 10k: each of the ~35 joint gaps (1.8 mm, ``bone_layout``) needs
its own layer of tetrahedra, and sizes above ~10 mm make re-meshed facing surfaces cross (gmsh
"segment and facet intersect"), so ~17k is the floor with 26 separate bones; on top, the bones
whose re-meshed volume falls below ``volume.MIN_VOLUME_RATIO`` of the input (the metatarsal heads
and phalanges at 9 mm) are refined and re-meshed, which costs coarse three extra gmsh passes.

Sizes are target edge lengths in mm. Bones and toes get smaller elements than the bulk of the
soft tissue because the joint gaps and the thin toes need a few elements across, and the
plantar pads are where contact pressure is read (seed 000 Table 3).
"""

from __future__ import annotations

from dataclasses import dataclass

from workers.errors import TemplateError


@dataclass(frozen=True)
class Level:
    """Target element sizes and mesher switches of one refinement level.

    Attributes
    ----------
    name : str
        ``coarse``, ``default`` or ``fine``.
    skin_size_mm : float
        Target edge length on the skin surface away from the toes.
    bone_size_mm : float
        Target edge length on the bone surfaces.
    toe_size_mm : float
        Target edge length in the toe region (skin and bones distal to the metatarsal heads).
    interior_size_mm : float
        Largest edge length deep inside the soft tissue and the bones.
    bone_transition_mm : float
        Distance from a bone surface over which the size grows from ``bone_size_mm`` to the
        soft-tissue size.
    gap_size_mm : float
        Target edge length on a surface where another surface is ``gap_distance_mm`` away
        (joint gaps, thin tissue over the toes), growing to the nominal size 4 gaps away.
    gap_distance_mm : float
        Distance to the nearest other surface below which ``gap_size_mm`` applies.
    curvature_elements : int
        Elements per 2π of surface curvature (gmsh ``Mesh.MeshSizeFromCurvature``); 0 disables.
    feature_angle_deg : float
        Dihedral angle above which ``classifySurfaces`` splits the input triangulation into
        separate patches (a sharp edge, such as the rim of the skin's cut cap).
    optimize_netgen : bool
        Run the Netgen optimiser after gmsh's own tetrahedral optimisation.
    """

    name: str
    skin_size_mm: float
    bone_size_mm: float
    toe_size_mm: float
    interior_size_mm: float
    bone_transition_mm: float
    gap_size_mm: float
    gap_distance_mm: float
    curvature_elements: int
    feature_angle_deg: float = 80.0
    optimize_netgen: bool = True


LEVELS: dict[str, Level] = {
    "coarse": Level("coarse", skin_size_mm=16.0, bone_size_mm=9.0, toe_size_mm=10.0,
                    interior_size_mm=24.0, bone_transition_mm=6.0, gap_size_mm=4.5,
                    gap_distance_mm=2.0, curvature_elements=0, feature_angle_deg=80.0),
    "default": Level("default", skin_size_mm=6.8, bone_size_mm=4.4, toe_size_mm=4.2,
                     interior_size_mm=12.0, bone_transition_mm=10.0, gap_size_mm=2.6,
                     gap_distance_mm=2.0, curvature_elements=0, feature_angle_deg=80.0),
    "fine": Level("fine", skin_size_mm=4.2, bone_size_mm=2.8, toe_size_mm=2.6,
                  interior_size_mm=8.0, bone_transition_mm=8.0, gap_size_mm=1.8,
                  gap_distance_mm=2.0, curvature_elements=0, feature_angle_deg=80.0),
}


def get_level(level: str | Level) -> Level:
    """Return the :class:`Level` called ``level`` (a :class:`Level` is passed through).

    Raises
    ------
    TemplateError
        If ``level`` is not one of :data:`LEVELS`.
    """
    if isinstance(level, Level):
        return level
    try:
        return LEVELS[level]
    except KeyError:
        raise TemplateError(
            f"unknown template level {level!r}; expected one of {sorted(LEVELS)}",
            field="level",
        ) from None
