"""The scene nodes of one session (the paper's Fig. 10 in 3D): the reference path coloured by
phase, the docking station and its signal-range sphere, the sea surface, the vehicle and its trail."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from viser import ClientHandle

from app.config.schema import RunConfig
from app.scene.geometry import euler_to_wxyz, polyline_segments, ring, split_path, thin, torpedo, tube
from app.sim.trajectory import desired_positions

SEARCH = (46, 158, 91)  # green
TRANSITION = (240, 190, 20)  # yellow
DOCKING = (42, 111, 219)  # blue
ACTUAL = (214, 48, 49)  # red, as the paper's actual path
HULL = (250, 200, 40)  # REMUS yellow
FINS = (40, 40, 48)
SEA = (120, 180, 230)
TUBE_RADIUS = 0.12  # m
MOST_TRAIL = 4000  # trail points kept on screen
VEHICLE_SCALE = 3.0  # the 1.6 m vehicle is drawn this much larger, to be seen beside a 20 m path


def reference_path(cfg: RunConfig) -> NDArray[np.float64]:
    """``p_d(t_k)`` at every sample of ``cfg`` (steps + 1, 3)."""
    return desired_positions(cfg.trajectory, np.arange(cfg.steps + 1) * cfg.T)


class SceneNodes:
    """Owns the nodes under ``root`` in one client's scene (other tabs are not touched)."""

    def __init__(self, client: ClientHandle, root: str = "/uuv") -> None:
        self.client = client
        self.scene = scene = client.scene
        self.root = root
        self.reference: NDArray[np.float64] = np.zeros((2, 3))
        self.trail_points: list[NDArray[np.float64]] = []
        self.scene.set_up_direction("+z")
        hull, fins = torpedo()
        self.vehicle = scene.add_frame(f"{root}/vehicle", show_axes=False)
        scene.add_mesh_simple(f"{root}/vehicle/hull", *hull, color=HULL, scale=VEHICLE_SCALE)
        scene.add_mesh_simple(f"{root}/vehicle/fins", *fins, color=FINS, flat_shading=True, scale=VEHICLE_SCALE)
        scene.add_frame(f"{root}/vehicle/body_frame", axes_length=0.6, axes_radius=0.015, origin_radius=0.03)
        self.trail = scene.add_line_segments(f"{root}/trail", np.zeros((0, 2, 3), np.float32), ACTUAL, thickness=0.09)

    def draw_world(self, cfg: RunConfig) -> NDArray[np.float64]:
        """The reference path and the sea surface of ``cfg``, the vehicle at its initial pose; returns
        the centre of the path (3,), where a camera should look."""
        self.reference = reference_path(cfg)
        lo, hi = self.reference.min(axis=0), self.reference.max(axis=0)
        centre, size = (lo + hi) / 2, float(max(hi[0] - lo[0], hi[1] - lo[1])) + 12.0
        self.scene.add_grid(
            f"{self.root}/sea",
            width=size,
            height=size,
            plane="xy",
            position=(centre[0], centre[1], 0.0),
            plane_color=SEA,
            plane_opacity=0.28,
            cell_color=(150, 190, 225),
            section_color=(90, 140, 200),
            cell_size=1.0,
            section_size=5.0,
            shadow_opacity=0.0,
        )
        self.scene.add_grid(
            f"{self.root}/floor",
            width=size,
            height=size,
            plane="xy",
            position=(centre[0], centre[1], lo[2] - 2.0),
            cell_color=(210, 214, 222),
            section_color=(170, 176, 190),
            cell_size=1.0,
            section_size=5.0,
        )
        self.set_switching(cfg.allocator.k_T1, cfg.allocator.k_T2)
        self.pose(np.asarray(cfg.initial.eta0))
        self.clear_trail()
        return centre

    def set_switching(self, k_T1: int, k_T2: int) -> float:
        """Redraw the phases of the path for ``k_T1``, ``k_T2``; returns the signal-range radius (m)."""
        path = split_path(self.reference, k_T1, k_T2)
        r = self.root
        self.scene.add_line_segments(
            f"{r}/path/search", polyline_segments(thin(path.search, 1500)), SEARCH, thickness=0.05
        )
        for name, part, color in (("transition", path.transition, TRANSITION), ("docking", path.docking, DOCKING)):
            verts, faces = tube(thin(part, 400), TUBE_RADIUS)
            visible = len(faces) > 0
            if not visible:  # a step switch (k_T1 = k_T2): nothing to draw, keep a hidden node
                verts, faces = np.zeros((3, 3), np.float32), np.array([[0, 1, 2]], np.uint32)
            self.scene.add_mesh_simple(f"{r}/path/{name}", verts, faces, color=color, visible=visible)
        approach = path.docking[-1] - path.docking[0] if len(path.docking) > 1 else np.array([0.0, 1.0, 0.0])
        if np.linalg.norm(approach) < 1e-9:
            approach = np.array([0.0, 1.0, 0.0])
        self.scene.add_mesh_simple(f"{r}/station/mouth", *ring(path.station, approach, 0.45, 0.06), color=(60, 60, 70))
        self.scene.add_icosphere(f"{r}/station/core", radius=0.18, color=DOCKING, position=tuple(path.station))
        self.scene.add_icosphere(
            f"{r}/station/signal_range",
            radius=max(path.signal_radius, 0.05),
            color=DOCKING,
            opacity=0.25,
            wireframe=True,
            subdivisions=3,
            position=tuple(path.station),
            cast_shadow=False,
            receive_shadow=False,
        )
        self.scene.add_label(f"{r}/station/label", "docking station", position=tuple(path.station + [0.0, 0.0, 0.8]))
        return path.signal_radius

    def pose(self, eta: NDArray[np.float64]) -> None:
        """Place the vehicle at ``eta`` = [x, y, z, phi, theta, psi]."""
        with self.client.atomic():
            self.vehicle.position = tuple(float(v) for v in eta[:3])
            self.vehicle.wxyz = tuple(euler_to_wxyz(float(eta[3]), float(eta[4]), float(eta[5])))

    def add_trail(self, position: NDArray[np.float64]) -> None:
        self.trail_points.append(np.asarray(position, dtype=np.float64))

    def show_trail(self) -> None:
        self.trail.points = polyline_segments(thin(np.asarray(self.trail_points), MOST_TRAIL))

    def set_trail(self, points: NDArray[np.float64]) -> None:
        self.trail_points = list(points)
        self.show_trail()

    def clear_trail(self) -> None:
        self.trail_points = []
        self.trail.points = np.zeros((0, 2, 3), np.float32)
