"""The scene nodes of one session (the paper's Fig. 10 in 3D): the reference path coloured by
phase, the docking station and its signal-range sphere, the sea surface, and the vehicles with
their trails (one for a run, one per controller for a comparison), and the legend of the colours."""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache

import numpy as np
from numpy.typing import NDArray
from viser import ClientHandle, FrameHandle, IcosphereHandle

from app.config.schema import RunConfig
from app.scene.camera import View
from app.scene.geometry import (
    REMUS_LENGTH,
    Dock,
    TailFin,
    dock,
    dock_mesh,
    end_tangent,
    euler_to_wxyz,
    funnel_mesh,
    polyline_segments,
    radial_extent,
    reach,
    split_path,
    tail_fins,
    thin,
    torpedo,
    tube,
    turned,
)
from app.scene.labels import FONT_SCALE, label_positions
from app.sim.dock import Station
from app.sim.dock import station as docking_station
from app.sim.trajectory import desired_positions

SEARCH = (46, 158, 91)  # green
TRANSITION = (240, 190, 20)  # yellow
DOCKING = (42, 111, 219)  # blue
ACTUAL = (214, 48, 49)  # red, as the paper's actual path
ESTIMATE = (141, 90, 201)  # violet: the path the acoustic navigation estimated (eta_hat)
HULL = (250, 200, 40)  # REMUS yellow
FINS = (40, 40, 48)
SEA = (120, 180, 230)
STATION = (60, 60, 70)
# one colour per controller of a comparison, in the comparison's order: the dashboard's palette
# (web/js/charts.js PALETTE), so a controller has the same colour on the compare page and here
PALETTE = ("#1f5fbf", "#d1495b", "#2e9e5b", "#8d5ac9", "#e8a317", "#00a3a3")
TUBE_RADIUS = 0.12  # m
MOST_TRAIL = 4000  # trail points kept on screen
VEHICLE_SCALE = 3.0  # the 1.6 m vehicle is drawn this much larger, to be seen beside a 20 m path
STATION_LABEL = "docking station"
SIGNAL_OPACITY = 0.12  # the signal-range sphere's wireframe stays faint (and hides in the follow view)
SIGNAL_LIT = 0.4  # its opacity once the vehicle is inside the signal range
DOCKED, MISSED = (46, 158, 91), (209, 73, 91)  # the entry-plane crossing, green or red by the verdict


def reference_path(cfg: RunConfig) -> NDArray[np.float64]:
    """``p_d(t_k)`` at every sample of ``cfg`` (steps + 1, 3)."""
    return desired_positions(cfg.trajectory, np.arange(cfg.steps + 1, dtype=np.float64) * cfg.T)


def hex_rgb(color: str) -> tuple[int, int, int]:
    return int(color[1:3], 16), int(color[3:5], 16), int(color[5:7], 16)


def _swatch(color: tuple[int, int, int], text: str, shape: str = "bar") -> str:
    height = "4px" if shape == "bar" else "10px"
    return (
        f'<div style="display:flex;align-items:center;gap:6px;margin:2px 0">'
        f'<span style="display:inline-block;width:18px;height:{height};border-radius:2px;'
        f'background:rgb{color}"></span><span>{text}</span></div>'
    )


def legend_html(vehicles: list[tuple[str, tuple[int, int, int]]] | None = None) -> str:
    """What the scene's colours mean; ``vehicles`` lists (label, colour) when several are shown."""
    rows = [
        _swatch(SEARCH, "reference, search phase"),
        _swatch(TRANSITION, "reference, transition (from where it started: k_T1, or the range trigger)"),
        _swatch(DOCKING, "reference, docking phase"),
    ]
    if vehicles:
        rows += [_swatch(color, f"<b>{label}</b>: vehicle and its path", "box") for label, color in vehicles]
    else:
        rows += [_swatch(ACTUAL, "the vehicle's path (trail)"), _swatch(HULL, "the vehicle (nose = body x)", "box")]
    rows.append(_swatch(ESTIMATE, "the path the navigation estimated (acoustic runs)"))
    rows.append(_swatch(STATION, "docking station and funnel; faint sphere: its signal range (lit inside)", "box"))
    rows.append(_swatch(DOCKED, "entry-plane crossing: green docked, red not", "box"))
    return '<div style="font-size:12px;line-height:1.3">' + "".join(rows) + "</div>"


def _point(p: NDArray[np.float64]) -> tuple[float, float, float]:
    return float(p[0]), float(p[1]), float(p[2])


class Vehicle:
    """One drawn vehicle (hull, fins, body axes) under ``name``, and its trail; with a ``label``,
    its name, joined to it by a leader line, placed by :meth:`place_label`."""

    def __init__(
        self,
        client: ClientHandle,
        name: str,
        hull_color: tuple[int, int, int],
        trail_color: tuple[int, int, int],
        label: str | None = None,
    ) -> None:
        scene = client.scene
        self.client = client
        self.name = name
        self.text = label
        hull, _ = torpedo()
        self.frame = scene.add_frame(name, show_axes=False)
        scene.add_mesh_simple(f"{name}/hull", *hull, color=hull_color, scale=VEHICLE_SCALE)
        self.fins: dict[
            str, tuple[FrameHandle, TailFin]
        ] = {}  # each fin's hinge frame, turned by its angle (vehicle.actuation; straight otherwise)
        for fin in tail_fins():
            hinge = _point(VEHICLE_SCALE * fin.hinge)
            self.fins[fin.name] = (scene.add_frame(f"{name}/fin_{fin.name}", show_axes=False, position=hinge), fin)
            scene.add_mesh_simple(
                f"{name}/fin_{fin.name}/mesh", *fin.mesh, color=FINS, flat_shading=True, scale=VEHICLE_SCALE
            )
        scene.add_frame(f"{name}/body_frame", axes_length=0.6, axes_radius=0.015, origin_radius=0.03)
        self.label = (
            scene.add_label(f"{name}_label", label, anchor="bottom-left", font_screen_scale=FONT_SCALE)
            if label
            else None
        )
        self.leader = (
            scene.add_line_segments(
                f"{name}_leader", np.zeros((1, 2, 3), np.float32), hull_color, thickness=3.0, thickness_units="screen"
            )
            if label
            else None
        )
        self.trail = scene.add_line_segments(
            f"{name}_trail", np.zeros((0, 2, 3), np.float32), trail_color, thickness=0.09
        )
        self.estimate = scene.add_line_segments(  # thin, beside the trail: empty unless the run navigates acoustically
            f"{name}_estimate", np.zeros((0, 2, 3), np.float32), ESTIMATE, thickness=0.04
        )
        self.points: list[NDArray[np.float64]] = []
        self.estimated: list[NDArray[np.float64]] = []  # the navigation's estimate of each trail point
        self.estimate_drawn = False  # whether the estimate node holds points (else nothing is sent for it)
        self.eta = np.zeros(6)  # the pose drawn now
        self.shown = True

    @property
    def position(self) -> NDArray[np.float64]:
        return self.eta[:3]

    def pose(self, eta: NDArray[np.float64], act: Mapping[str, float | None] | None = None) -> None:
        """Place the vehicle at ``eta`` = [x, y, z, phi, theta, psi]: its nose (body x) along J1 e_x;
        each fin named in ``act`` (a frame's actuator states: app.sim.actuators) at its angle (rad)."""
        self.eta = np.asarray(eta, dtype=np.float64)
        with self.client.atomic():
            self.frame.position = _point(eta[:3])
            self.frame.wxyz = tuple(euler_to_wxyz(float(eta[3]), float(eta[4]), float(eta[5])))
            for name, angle in (act or {}).items():
                if name in self.fins and angle is not None:
                    node, fin = self.fins[name]
                    node.wxyz = tuple(turned(fin.axis, angle))

    def place_label(self, corner: NDArray[np.float64]) -> None:
        """The label's lower left corner at ``corner`` (3,), the leader line from the vehicle to it."""
        if self.label is None or self.leader is None:
            return
        with self.client.atomic():
            self.label.position = _point(corner)
            self.leader.points = np.array([[self.position, corner]], dtype=np.float32)

    def set_shown(self, on: bool) -> None:
        """Show or hide the vehicle with its trail, label and leader line."""
        self.shown = on
        for node in (self.frame, self.trail, self.estimate, self.label, self.leader):
            if node is not None:
                node.visible = on

    def show_trail(self, most: int = MOST_TRAIL) -> None:
        self.trail.points = polyline_segments(thin(np.asarray(self.points), most))
        if self.estimated or self.estimate_drawn:
            self.estimate.points = polyline_segments(thin(np.asarray(self.estimated).reshape(-1, 3), most))
            self.estimate_drawn = bool(self.estimated)

    def set_trail(
        self, points: NDArray[np.float64], most: int = MOST_TRAIL, estimated: NDArray[np.float64] | None = None
    ) -> None:
        """The trail through ``points`` (N, 3), and the navigation's estimate of them (N, 3; None: none)."""
        self.points = list(points)
        self.estimated = [] if estimated is None else list(estimated)
        self.show_trail(most)

    def remove(self) -> None:
        for node in (self.frame, self.trail, self.estimate, self.label, self.leader):
            if node is not None:
                node.remove()


class SceneNodes:
    """Owns the nodes under ``root`` in one client's scene (other tabs are not touched)."""

    def __init__(self, client: ClientHandle, root: str = "/uuv") -> None:
        self.client = client
        self.scene = client.scene
        self.root = root
        self.reference: NDArray[np.float64] = np.zeros((2, 3))
        self.scene.set_up_direction("+z")
        self.vehicle = Vehicle(client, f"{root}/vehicle", HULL, ACTUAL)
        self.fleet: list[Vehicle] = []  # one vehicle per controller of a comparison replay
        self.following = False
        self.signal_range: IcosphereHandle | None = None
        self.station: Station | None = None  # the docking station of a search-dock run (app.sim.dock)
        self.signal_radius: float | None = None  # the range trigger's signal range (m); None: by k_T1
        self.signal_lit = False
        self.station_label = np.zeros(3)  # where the docking station's label has its lower left corner

    def draw_world(self, cfg: RunConfig) -> None:
        """The reference path, the sea surface and the floor of ``cfg``, the vehicle at its initial pose."""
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
        self.station = docking_station(cfg)
        self.signal_radius = cfg.allocator.signal_range if cfg.allocator.trigger == "range" else None
        if self.station is not None:
            mesh = funnel_mesh(self.station.position, self.station.axis, cfg.dock.funnel_radius)
            self.scene.add_mesh_simple(f"{self.root}/station/funnel", *mesh, color=STATION)
        self.set_switching(*planned_switching(cfg, self.reference, self.station))
        self.pose(np.asarray(cfg.initial.pose))
        self.clear_trail()

    def set_switching(self, k_T1: int, k_T2: int) -> float:
        """Redraw the phases of the path for ``k_T1``, ``k_T2``; returns the signal-range radius (m):
        the range trigger's, else the distance from the station to the reference at ``k_T1``."""
        path = split_path(self.reference, k_T1, k_T2)
        if self.station is None:  # no station (the spiral): the path's end
            centre, radius = path.station, path.signal_radius
        else:
            centre = self.station.position
            radius = float(np.linalg.norm(centre - path.transition[0]))  # the reference at k_T1
        radius = self.signal_radius or radius
        self.signal_lit = False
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
        station = station_dock(self.reference)
        self.scene.add_mesh_simple(f"{r}/station/cage", *dock_mesh(station), color=STATION)
        self.scene.add_icosphere(f"{r}/station/core", radius=0.12, color=DOCKING, position=tuple(station.back))
        self.signal_range = self.scene.add_icosphere(
            f"{r}/station/signal_range",
            radius=max(radius, 0.05),
            color=DOCKING,
            opacity=SIGNAL_OPACITY,
            wireframe=True,
            subdivisions=2,
            position=tuple(centre),
            cast_shadow=False,
            receive_shadow=False,
            visible=not self.following,
        )
        self.station_label = station.back + [0.0, 0.0, station.radius + 0.4]
        self.scene.add_label(
            f"{r}/station/label",
            STATION_LABEL,
            position=self.station_label,
            anchor="bottom-left",
            font_screen_scale=FONT_SCALE,
        )
        self.light_signal(self.vehicles()[0].position)  # the new sphere lit if the vehicle is inside it already
        return radius

    def light_signal(self, position: NDArray[np.float64]) -> None:
        """The signal-range sphere lit while the vehicle at ``position`` (3,) is inside it, faint outside."""
        sphere = self.signal_range
        if sphere is None or self.station is None:
            return
        inside = float(np.linalg.norm(np.asarray(position) - self.station.position)) <= sphere.radius
        if inside != self.signal_lit:
            self.signal_lit = inside
            sphere.opacity, sphere.color = (SIGNAL_LIT, TRANSITION) if inside else (SIGNAL_OPACITY, DOCKING)

    def mark_crossing(self, metrics: dict[str, object]) -> None:
        """Mark where the vehicle crossed the entry plane, green if it docked, red if not (none: nothing)."""
        point = metrics.get("dock_crossing")
        if not isinstance(point, list):
            return
        color = DOCKED if metrics.get("docked") else MISSED
        self.scene.add_icosphere(
            f"{self.root}/station/crossing", radius=0.15, color=color, position=(point[0], point[1], point[2])
        )

    def set_follow(self, on: bool) -> None:
        """In the follow view the camera is inside the signal-range sphere: hide its wireframe there."""
        self.following = on
        if self.signal_range is not None:
            self.signal_range.visible = not on

    def pose(self, eta: NDArray[np.float64], act: Mapping[str, float | None] | None = None) -> None:
        self.vehicle.pose(eta, act)

    def add_trail(self, position: NDArray[np.float64], estimate: NDArray[np.float64] | None = None) -> None:
        """One more trail point (3,), and the navigation's estimate of it (3,) for an acoustic run."""
        self.vehicle.points.append(np.asarray(position, dtype=np.float64))
        if estimate is not None:
            self.vehicle.estimated.append(np.asarray(estimate, dtype=np.float64))

    def show_trail(self) -> None:
        self.vehicle.show_trail()

    def set_trail(self, points: NDArray[np.float64]) -> None:
        self.vehicle.set_trail(points)

    def clear_trail(self) -> None:
        self.vehicle.set_trail(np.zeros((0, 3)))

    def show_fleet(self, vehicles: list[tuple[str, tuple[int, int, int]]]) -> list[Vehicle]:
        """One vehicle per (label, colour), in place of the single vehicle; an empty list brings it back."""
        for vehicle in self.fleet:
            vehicle.remove()
        self.fleet = [
            Vehicle(self.client, f"{self.root}/fleet/{i}", color, color, label)
            for i, (label, color) in enumerate(vehicles)
        ]
        self.vehicle.set_shown(not self.fleet)
        return self.fleet

    def vehicles(self) -> list[Vehicle]:
        """The vehicles in the scene: the fleet of a comparison, else the single vehicle."""
        return list(self.fleet) or [self.vehicle]

    def place_labels(self, view: View) -> None:
        """The labels of the shown vehicles of the fleet, laid out for ``view`` so that none covers another."""
        shown = [v for v in self.fleet if v.shown and v.text]
        if not shown:
            return
        corners = label_positions(
            view,
            np.array([v.position for v in shown]),
            [v.text or "" for v in shown],
            [(self.station_label, STATION_LABEL)],
        )
        for vehicle, corner in zip(shown, corners, strict=True):
            vehicle.place_label(corner)


@cache
def vehicle_radius() -> float:
    """The drawn vehicle's widest radius (m), fins included."""
    return VEHICLE_SCALE * radial_extent(list(torpedo()))


@cache
def vehicle_reach() -> float:
    """The drawn vehicle's reach from its centre (m): its nose."""
    return VEHICLE_SCALE * reach(list(torpedo()))


def planned_switching(cfg: RunConfig, reference: NDArray[np.float64], station: Station | None) -> tuple[int, int]:
    """The ``(k_T1, k_T2)`` to colour the path by before a run shows its own: the configured ones;
    under ``allocator.trigger = range``, where the reference first comes within the signal range of
    the station (the vehicle, if on its path, enters there), the prescribed ``k_T2 - k_T1`` after."""
    a = cfg.allocator
    if a.trigger != "range" or station is None:
        return a.k_T1, a.k_T2
    inside = np.flatnonzero(np.linalg.norm(reference - station.position, axis=1) <= a.signal_range)
    k_T1 = int(inside[0]) if inside.size else len(reference) - 1
    return k_T1, k_T1 + a.k_T2 - a.k_T1


def run_switching(cfg: RunConfig, k_T1_used: int | None, steps: int) -> tuple[int, int]:
    """The ``(k_T1, k_T2)`` a run of ``steps`` samples used, ``cfg`` being the config in force at its
    end: its transition started at ``k_T1_used`` (metrics; the sample the range trigger fired at) and
    lasted the prescribed ``k_T2 - k_T1`` under the range trigger, until ``k_T2`` under the time
    trigger; a run that never left the search phase is search all along."""
    a = cfg.allocator
    if k_T1_used is None:
        return steps, steps
    return k_T1_used, k_T1_used + a.k_T2 - a.k_T1 if a.trigger == "range" else max(a.k_T2, k_T1_used)


def station_dock(reference: NDArray[np.float64]) -> Dock:
    """The dock at the end of ``reference`` (N, 3), along its last direction, sized for the drawn vehicle."""
    return dock(
        reference[-1], end_tangent(reference), vehicle_reach(), vehicle_radius(), VEHICLE_SCALE * REMUS_LENGTH / 2
    )
