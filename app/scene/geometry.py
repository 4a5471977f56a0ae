"""Meshes and poses of the 3D scene, from numpy only: the REMUS-like torpedo, tubes, rings, and
the attitude of ``eta`` as a quaternion. Metres and radians; z is up (the vehicle dives as z < 0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.decimation import spread

Mesh = tuple[NDArray[np.float32], NDArray[np.uint32]]  # vertices (V, 3), triangles (F, 3)

REMUS_LENGTH = 1.6  # overall length (m), REMUS 100
REMUS_DIAMETER = 0.19  # hull diameter (m)


def body_radius(s: NDArray[np.float64], diameter: float = REMUS_DIAMETER) -> NDArray[np.float64]:
    """Hull radius at the fraction ``s`` of the length from the nose (0) to the tail (1): an
    elliptical nose over the first 12 %, a cylinder, and a tail cone over the last 30 % (Myring-like)."""
    r = diameter / 2
    nose, tail = 0.12, 0.30
    radius = np.full_like(s, r)
    front = s < nose
    radius[front] = r * np.sqrt(np.clip(1 - ((nose - s[front]) / nose) ** 2, 0.0, 1.0))
    back = s > 1 - tail
    u = (s[back] - (1 - tail)) / tail
    radius[back] = r * (1 - u**1.6 * 0.92)  # tapers to a small flat end (the propeller hub)
    return radius


def revolution(length: float, stations: int = 40, sides: int = 24) -> Mesh:
    """A closed body of revolution about +x (nose at +length/2), with end caps."""
    s = np.linspace(0.0, 1.0, stations)
    x = length / 2 - s * length
    r = body_radius(s, REMUS_DIAMETER)
    a = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    ring = np.stack([np.zeros_like(a), np.cos(a), np.sin(a)], axis=1)  # (sides, 3)
    rings = ring[None, :, :] * r[:, None, None]
    rings[:, :, 0] = x[:, None]
    vertices = [rings.reshape(-1, 3), np.array([[x[0], 0.0, 0.0]]), np.array([[x[-1], 0.0, 0.0]])]
    faces = []
    for i in range(stations - 1):
        for j in range(sides):
            a0, a1 = i * sides + j, i * sides + (j + 1) % sides
            b0, b1 = a0 + sides, a1 + sides
            faces += [[a0, b0, a1], [a1, b0, b1]]
    nose_tip, tail_tip = stations * sides, stations * sides + 1
    last = (stations - 1) * sides
    for j in range(sides):
        faces.append([nose_tip, j, (j + 1) % sides])
        faces.append([tail_tip, last + (j + 1) % sides, last + j])
    return np.concatenate(vertices).astype(np.float32), np.asarray(faces, dtype=np.uint32)


def fin(root: float, tip: float, span: float, thickness: float, x_root: float, hub: float, angle: float) -> Mesh:
    """One trapezoidal fin plate (a closed 8-vertex prism) leaving the hull at roll ``angle`` about +x."""
    outline = np.array(
        [
            [x_root, hub],
            [x_root - root, hub],
            [x_root - root + (root - tip) * 0.2, hub + span],
            [x_root - (root - tip) * 0.8, hub + span],
        ]
    )
    half = thickness / 2
    local = np.array([[px, py, sz] for sz in (-half, half) for px, py in outline])  # x, radial, across
    c, s = np.cos(angle), np.sin(angle)
    radial, across = np.array([0.0, c, s]), np.array([0.0, -s, c])
    vertices = local[:, :1] * np.array([1.0, 0.0, 0.0]) + local[:, 1:2] * radial + local[:, 2:3] * across
    quads = [(0, 1, 2, 3), (7, 6, 5, 4), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0)]
    faces = [tri for a, b, c_, d in quads for tri in ((a, b, c_), (a, c_, d))]
    return vertices.astype(np.float32), np.asarray(faces, dtype=np.uint32)


def merge(meshes: list[Mesh]) -> Mesh:
    """One mesh of several (indices shifted)."""
    offset, verts, faces = 0, [], []
    for v, f in meshes:
        verts.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.concatenate(verts).astype(np.float32), np.concatenate(faces).astype(np.uint32)


@dataclass(frozen=True)
class TailFin:
    """One tail fin, turning about its hinge: the radial line through ``hinge`` (3,; body frame, m);
    a positive angle turns it right-handedly about body ``axis`` (3,) (app.sim.actuators' sign: a
    rudder's trailing edge to port, a stern plane's down). ``mesh`` is in the hinge's frame."""

    name: str
    hinge: NDArray[np.float64]
    axis: NDArray[np.float64]
    mesh: Mesh


# Each fin by its roll about +x from body +y (app.sim.actuators' names), and the body axis it turns about
_FINS = (
    ("stern_starboard", 0, (0.0, 1.0, 0.0)),
    ("rudder_lower", 1, (0.0, 0.0, 1.0)),
    ("stern_port", 2, (0.0, 1.0, 0.0)),
    ("rudder_upper", 3, (0.0, 0.0, 1.0)),
)


def tail_fins(length: float = REMUS_LENGTH) -> list[TailFin]:
    """The four tail fins (cruciform) of a REMUS-like vehicle, each hinged at 40 % of its root chord."""
    root = 0.16 * length
    x_root = -length / 2 + 0.20 * length
    hub = float(body_radius(np.array([0.84]))[0])
    hinge = np.array([x_root - 0.4 * root, 0.0, 0.0])
    out = []
    for name, k, axis in _FINS:
        vertices, faces = fin(root, 0.08 * length, 0.11, 0.012, x_root, hub * 0.9, k * np.pi / 2)
        out.append(TailFin(name, hinge, np.asarray(axis), ((vertices - hinge).astype(np.float32), faces)))
    return out


def turned(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """The quaternion (w, x, y, z) of a turn by ``angle`` (rad) about the unit ``axis`` (3,)."""
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * np.asarray(axis, dtype=np.float64)])


def torpedo(length: float = REMUS_LENGTH) -> tuple[Mesh, Mesh]:
    """The hull and the four tail fins (cruciform, straight) of a REMUS-like vehicle, body frame x forward."""
    fins = [(v + f.hinge.astype(np.float32), faces) for f in tail_fins(length) for v, faces in [f.mesh]]
    return revolution(length), merge(fins)


def euler_to_wxyz(phi: float, theta: float, psi: float) -> NDArray[np.float64]:
    """The quaternion (w, x, y, z) of ``R = Rz(psi) Ry(theta) Rx(phi)`` (the J1 of Eq. 3)."""
    cr, sr = np.cos(phi / 2), np.sin(phi / 2)
    cp, sp = np.cos(theta / 2), np.sin(theta / 2)
    cy, sy = np.cos(psi / 2), np.sin(psi / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def tube(points: NDArray[np.float64], radius: float, sides: int = 12, closed: bool = False) -> Mesh:
    """A pipe of ``radius`` along the polyline ``points`` (N, 3), with rotation-minimising rings."""
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    if n < 2:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    tangent = np.gradient(points, axis=0)
    if closed:
        tangent = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    seed = np.array([0.0, 0.0, 1.0]) if abs(tangent[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    normal = np.cross(tangent[0], seed)
    normal /= np.linalg.norm(normal)
    normals = np.empty_like(points)
    for i in range(n):  # parallel transport of the normal along the curve
        normal = normal - tangent[i] * (normal @ tangent[i])
        normal /= max(np.linalg.norm(normal), 1e-12)
        normals[i] = normal
    binormals = np.cross(tangent, normals)
    a = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    rings = points[:, None, :] + radius * (
        np.cos(a)[None, :, None] * normals[:, None, :] + np.sin(a)[None, :, None] * binormals[:, None, :]
    )
    faces = []
    segments = n if closed else n - 1
    for i in range(segments):
        i1 = (i + 1) % n
        for j in range(sides):
            j1 = (j + 1) % sides
            a0, a1, b0, b1 = i * sides + j, i * sides + j1, i1 * sides + j, i1 * sides + j1
            faces += [[a0, b0, a1], [a1, b0, b1]]
    return rings.reshape(-1, 3).astype(np.float32), np.asarray(faces, dtype=np.uint32)


def ring(center: NDArray[np.float64], axis: NDArray[np.float64], radius: float, thickness: float) -> Mesh:
    """A torus of ``radius`` around ``center`` in the plane normal to ``axis`` (the docking station's mouth)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    seed = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(axis, seed)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    a = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    circle = np.asarray(center)[None, :] + radius * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v)
    return tube(circle, thickness, sides=10, closed=True)


@dataclass(frozen=True)
class PhasedPath:
    """The reference path split at ``k_T1`` and ``k_T2``: search, transition and docking parts, (N_i, 3)."""

    search: NDArray[np.float64]
    transition: NDArray[np.float64]
    docking: NDArray[np.float64]
    station: NDArray[np.float64]  # the docking station: the last reference point (3,)
    signal_radius: float  # distance from the station to the reference at k_T1 (m)


def split_path(reference: NDArray[np.float64], k_T1: int, k_T2: int) -> PhasedPath:
    """Split the reference ``p_d(t_k)`` (N, 3) by phase; neighbouring parts share their end points."""
    n = len(reference)
    k1 = int(np.clip(k_T1, 0, n - 1))
    k2 = int(np.clip(k_T2, k1, n - 1))
    station = reference[-1]
    return PhasedPath(
        search=reference[: k1 + 1],
        transition=reference[k1 : k2 + 1],
        docking=reference[k2:],
        station=station,
        signal_radius=float(np.linalg.norm(station - reference[k1])),
    )


def thin(points: NDArray[np.float64], most: int) -> NDArray[np.float64]:
    """At most ``most`` points evenly spread over ``points``, the first and the last one kept."""
    return points[spread(len(points), most)]


def polyline_segments(points: NDArray[np.float64]) -> NDArray[np.float32]:
    """Consecutive point pairs (N-1, 2, 3) of a polyline, for a line-segments node."""
    points = np.asarray(points, dtype=np.float32)
    if len(points) < 2:
        return np.zeros((0, 2, 3), np.float32)
    return np.stack([points[:-1], points[1:]], axis=1)


DOCK_CLEARANCE = 0.2  # m between the drawn vehicle's widest point (its fins) and the dock's rings
DOCK_THICKNESS = 0.05  # m, radius of the dock's ring and rod tubes


@dataclass(frozen=True)
class Dock:
    """The docking station as an open cage along the approach, just ahead of ``station`` (the path's
    end, where the vehicle's centre stops): a mouth ring, a back ring and rails between them."""

    station: NDArray[np.float64]  # (3,)
    axis: NDArray[np.float64]  # unit approach direction (3,)
    mouth: NDArray[np.float64]  # centre of the entry ring (3,)
    back: NDArray[np.float64]  # centre of the closing ring (3,)
    radius: float  # ring radius (m)


def end_tangent(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The unit direction of the last move along ``points`` (N, 3); +y if they never move."""
    steps = np.diff(np.asarray(points, dtype=np.float64), axis=0)
    moving = np.nonzero(np.linalg.norm(steps, axis=1) > 1e-9)[0]
    if not len(moving):
        return np.array([0.0, 1.0, 0.0])
    last = steps[moving[-1]]
    return last / np.linalg.norm(last)


def dock(station: NDArray[np.float64], axis: NDArray[np.float64], reach: float, radius: float, length: float) -> Dock:
    """A cage of ``length`` (m) along ``axis`` for a vehicle whose centre stops at ``station``: its mouth
    lies beyond the vehicle's ``reach`` (the farthest point of its mesh from its centre), so the vehicle
    touches it in no attitude, even one that ends crabbing (the frozen-J presets); heading along
    ``axis``, its nose stops :data:`DOCK_CLEARANCE` in front of the mouth. The rings are wide enough
    for the vehicle's widest ``radius`` (its fins) with the same clearance."""
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    station = np.asarray(station, dtype=np.float64)
    mouth = station + (reach + DOCK_CLEARANCE + DOCK_THICKNESS) * axis
    return Dock(station, axis, mouth, mouth + length * axis, radius + DOCK_CLEARANCE + DOCK_THICKNESS)


def dock_mesh(d: Dock, rods: int = 4) -> Mesh:
    """The two rings of ``d`` and ``rods`` straight rails between them."""
    parts = [ring(d.mouth, d.axis, d.radius, DOCK_THICKNESS), ring(d.back, d.axis, d.radius, DOCK_THICKNESS)]
    seed = np.array([0.0, 0.0, 1.0]) if abs(d.axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(d.axis, seed)
    u /= np.linalg.norm(u)
    v = np.cross(d.axis, u)
    for a in np.linspace(0.0, 2 * np.pi, rods, endpoint=False) + np.pi / rods:
        offset = d.radius * (np.cos(a) * u + np.sin(a) * v)
        parts.append(tube(np.stack([d.mouth + offset, d.back + offset]), DOCK_THICKNESS, sides=8))
    return merge(parts)


FUNNEL_LENGTH = 0.8  # m from the funnel's wide end to its mouth at the entry plane
FUNNEL_FLARE = 2.5  # the wide end's radius over the mouth's


def funnel_mesh(mouth: NDArray[np.float64], axis: NDArray[np.float64], radius: float, rods: int = 8) -> Mesh:
    """The docking funnel: its mouth ring of ``radius`` at the entry plane (centre ``mouth``, normal
    ``axis``), a wider ring :data:`FUNNEL_LENGTH` before it, and ``rods`` straight staves between them."""
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    mouth = np.asarray(mouth, dtype=np.float64)
    wide_centre, wide = mouth - FUNNEL_LENGTH * axis, FUNNEL_FLARE * radius
    thickness = max(0.01, radius / 25)
    parts = [ring(mouth, axis, radius, thickness), ring(wide_centre, axis, wide, thickness)]
    seed = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(axis, seed)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    for a in np.linspace(0.0, 2 * np.pi, rods, endpoint=False):
        direction = np.cos(a) * u + np.sin(a) * v
        parts.append(tube(np.stack([wide_centre + wide * direction, mouth + radius * direction]), thickness, sides=6))
    return merge(parts)


def radial_extent(meshes: list[Mesh]) -> float:
    """The largest distance of any vertex from the body x axis (m): hull and fins together."""
    return float(max(np.hypot(v[:, 1], v[:, 2]).max() for v, _ in meshes))


def reach(meshes: list[Mesh]) -> float:
    """The largest distance of any vertex from the body origin (m): a sphere that holds the vehicle in any attitude."""
    return float(max(np.linalg.norm(v, axis=1).max() for v, _ in meshes))
