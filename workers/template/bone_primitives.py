"""Bone shapes as smooth unions of a few implicit primitives.

Every bone of the template is a :class:`BoneShape`: a list of :class:`Part` (ellipsoids, round
cones and rounded boxes) blended with the polynomial smooth minimum of
:func:`workers.template.implicit.smooth_union`, so heads, shafts, bases and processes merge into
one smooth surface without creases. The shape is a signed distance function (negative inside)
that :mod:`workers.template.bones` meshes with :func:`workers.template.implicit.sdf_to_mesh`.

The primitives come from :mod:`workers.template.implicit`; this module only adds the rounded box
(a box shrunk by its rounding radius and dilated back, Quilez "rounded box"), the rounded wedge (a
prism of trapezoidal cross-section: the frontal section of a cuneiform, the dorsal outline of the
cuboid) and the frames the bone modules need to orient parts along anatomical axes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from workers.errors import TemplateError
from workers.template.implicit import sdf_box, sdf_ellipsoid, sdf_round_cone, smooth_union

PartKind = Literal["ellipsoid", "cone", "box", "wedge"]


def sdf_trapezoid_2d(p: np.ndarray, bottom: float, top: float, half_height: float) -> np.ndarray:
    """Exact signed distance to the isosceles trapezoid of half-widths ``bottom`` (at ``y = -h``) and
    ``top`` (at ``y = +h``), symmetric about ``x = 0``; ``p`` is ``(n, 2)`` (Quilez, "2D distance
    functions: trapezoid")."""
    x, y = np.abs(p[:, 0]), p[:, 1]
    ca_x = x - np.minimum(x, np.where(y < 0.0, bottom, top))
    ca_y = np.abs(y) - half_height
    k1 = np.array([top, half_height])
    k2 = np.array([top - bottom, 2.0 * half_height])
    q = np.column_stack([x, y])
    t = np.clip(((k1 - q) @ k2) / (k2 @ k2), 0.0, 1.0)
    cb = q - k1 + t[:, None] * k2
    sign = np.where((cb[:, 0] < 0.0) & (ca_y < 0.0), -1.0, 1.0)
    return sign * np.sqrt(np.minimum(ca_x**2 + ca_y**2, (cb**2).sum(axis=1)))


def sdf_wedge(points: np.ndarray, center, half_length: float, bottom: float, top: float, half_height: float,
              rotation=None) -> np.ndarray:
    """Exact signed distance to a straight prism along local x whose (y, z) section is the trapezoid of
    :func:`sdf_trapezoid_2d` (half-width ``bottom`` at local ``z = -h``, ``top`` at ``z = +h``).

    The 2D distance is extruded exactly (Quilez, "extrusion"): with ``w = (d2, |x| - L)`` the
    distance is ``min(max(w), 0) + |max(w, 0)|``.
    """
    local = np.asarray(points, dtype=float) - np.asarray(center, dtype=float)
    if rotation is not None:
        local = local @ np.asarray(rotation, dtype=float)
    d2 = sdf_trapezoid_2d(local[:, 1:], bottom, top, half_height)
    w = np.column_stack([d2, np.abs(local[:, 0]) - half_length])
    return np.minimum(w.max(axis=1), 0.0) + np.linalg.norm(np.maximum(w, 0.0), axis=1)


def unit(vector) -> np.ndarray:
    """``vector`` scaled to length 1 (raises :class:`TemplateError` on a zero vector)."""
    v = np.asarray(vector, dtype=float)
    norm = float(np.linalg.norm(v))
    if norm < 1e-12:
        raise TemplateError("a bone axis has zero length; two key points of the layout coincide")
    return v / norm


def frame_from_axis(axis, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Right-handed rotation whose first column is ``axis`` and third lies closest to ``up``.

    Long bones are described in this frame: local x along the bone (proximal → distal), local z
    dorsal, local y completing the frame, which is how osteology texts give length, width and
    height of a bone (Sarrafian's Anatomy of the Foot and Ankle, 3rd ed., ch. 2).
    """
    x = unit(axis)
    up = np.asarray(up, dtype=float)
    z = up - (up @ x) * x
    if np.linalg.norm(z) < 1e-6:  # axis parallel to up: any perpendicular will do
        z = np.cross(x, [1.0, 0.0, 0.0])
    z = unit(z)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


@dataclass(frozen=True)
class Part:
    """One primitive of a bone.

    Attributes
    ----------
    kind : "ellipsoid", "cone" or "box"
    center : (3,) centre (ellipsoid, box) or first end ``a`` (cone), mm
    size : semi-axes (ellipsoid), half-extents (box), ``(ra, rb)`` radii (cone), or ``(half length,
        bottom half-width, top half-width, half height)`` (wedge), mm
    end : second end ``b`` of a cone, mm
    rotation : (3, 3) columns = local axes in the foot frame (ellipsoid, box, wedge)
    rounding : corner radius of a box or wedge, mm
    """

    kind: PartKind
    center: tuple[float, float, float]
    size: tuple[float, ...]
    end: tuple[float, float, float] | None = None
    rotation: np.ndarray | None = None
    rounding: float = 0.0

    def sdf(self, points: np.ndarray) -> np.ndarray:
        if self.kind == "ellipsoid":
            return sdf_ellipsoid(points, self.center, self.size, self.rotation)
        if self.kind == "cone":
            return sdf_round_cone(points, self.center, self.end, self.size[0], self.size[1])
        if self.kind == "box":
            inner = np.asarray(self.size, dtype=float) - self.rounding
            return sdf_box(points, self.center, inner, self.rotation) - self.rounding
        if self.kind == "wedge":
            # Shrunk by the rounding and dilated back, as the rounded box (the slanted sides move by
            # slightly less than the rounding: a fraction of a millimetre for the wedges used).
            length, bottom, top, height = (max(v - self.rounding, 0.1) for v in self.size)
            return sdf_wedge(points, self.center, length, bottom, top, height, self.rotation) - self.rounding
        raise TemplateError(f"unknown bone part kind {self.kind!r}")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box that contains the part."""
        c = np.asarray(self.center, dtype=float)
        if self.kind == "cone":
            b = np.asarray(self.end, dtype=float)
            r = max(self.size)
            return np.minimum(c, b) - r, np.maximum(c, b) + r
        size = np.asarray(self.size, dtype=float)
        rot = np.eye(3) if self.rotation is None else np.asarray(self.rotation, dtype=float)
        if self.kind == "ellipsoid":
            half = np.sqrt((rot**2) @ size**2)  # exact extent of a rotated ellipsoid
        elif self.kind == "wedge":
            half = np.abs(rot) @ np.array([size[0], max(size[1], size[2]), size[3]])
        else:
            half = np.abs(rot) @ size
        return c - half, c + half


def ellipsoid(center, radii, rotation=None) -> Part:
    return Part("ellipsoid", tuple(map(float, center)), tuple(map(float, radii)), rotation=rotation)


def cone(a, b, ra: float, rb: float) -> Part:
    return Part("cone", tuple(map(float, a)), (float(ra), float(rb)), end=tuple(map(float, b)))


def rounded_box(center, half_extents, rounding: float, rotation=None) -> Part:
    return Part("box", tuple(map(float, center)), tuple(map(float, half_extents)),
                rotation=rotation, rounding=float(rounding))


def wedge(center, half_length: float, bottom: float, top: float, half_height: float, rounding: float,
          rotation=None) -> Part:
    """Rounded prism along local x of trapezoidal (y, z) section: half-width ``bottom`` on its local
    −z face and ``top`` on its +z face (see :func:`sdf_wedge`)."""
    return Part("wedge", tuple(map(float, center)), (float(half_length), float(bottom), float(top), float(half_height)),
                rotation=rotation, rounding=float(rounding))


@dataclass
class BoneShape:
    """Implicit solid of one bone: smooth union of ``parts`` minus ``cuts``.

    Attributes
    ----------
    name : bone name from :data:`workers.template.dimensions.BONE_NAMES`
    parts : primitives united with the smooth minimum of radius ``blend_mm``
    blend_mm : width of the fillets between parts (larger = smoother transitions)
    cuts : primitives removed (sharp notches are avoided by a small smooth radius)
    cap_z : height of a flat transverse cut (tibia, fibula), or None
    """

    name: str
    parts: list[Part]
    blend_mm: float = 3.0
    cuts: list[Part] = field(default_factory=list)
    cap_z: float | None = None

    def sdf(self, points: np.ndarray) -> np.ndarray:
        d = self.parts[0].sdf(points)
        for part in self.parts[1:]:
            d = smooth_union(d, part.sdf(points), self.blend_mm)
        for cut in self.cuts:
            d = np.maximum(d, -cut.sdf(points))
        if self.cap_z is not None:
            d = np.maximum(d, np.asarray(points)[:, 2] - self.cap_z)
        return d

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lows, highs = zip(*(p.bounds() for p in self.parts))
        lower, upper = np.min(lows, axis=0), np.max(highs, axis=0)
        if self.cap_z is not None:
            upper[2] = min(upper[2], self.cap_z)
        return lower, upper
