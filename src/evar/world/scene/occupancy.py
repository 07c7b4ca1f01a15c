"""2-D occupancy grid of an apartment: collision and navigability.

Cell ``[i, j]`` covers ``x in [j * res, (j + 1) * res)``, ``y in [i * res, (i + 1) * res)``.
"""

from __future__ import annotations

import numpy as np

from evar.world.scene.layout import WALL_THICKNESS, FloorPlan

GRID_RESOLUTION = 0.05


class OccupancyGrid:
    """Obstacles (walls, furniture footprints) on a regular grid, plus a room-index map."""

    def __init__(self, plan: FloorPlan, resolution: float = GRID_RESOLUTION) -> None:
        self.resolution = resolution
        self.shape = (int(np.ceil(plan.depth / resolution)) + 1,
                      int(np.ceil(plan.width / resolution)) + 1)
        self.walls = np.zeros(self.shape, dtype=bool)
        self.furniture = np.zeros(self.shape, dtype=bool)
        self.room_index = np.full(self.shape, -1, dtype=np.int16)
        centers_x = (np.arange(self.shape[1]) + 0.5) * resolution
        centers_y = (np.arange(self.shape[0]) + 0.5) * resolution
        for room in plan.rooms:
            rows = (centers_y >= room.y0) & (centers_y < room.y1)
            cols = (centers_x >= room.x0) & (centers_x < room.x1)
            self.room_index[np.ix_(rows, cols)] = room.index
        self.walls[self.room_index < 0] = True
        half = WALL_THICKNESS / 2
        for wall in plan.walls:
            if wall.vertical:
                self.mark_rect(self.walls, wall.line - half, wall.start - half, wall.line + half,
                               wall.end + half)
            else:
                self.mark_rect(self.walls, wall.start - half, wall.line - half, wall.end + half,
                               wall.line + half)
        self._navigable: dict[float, np.ndarray] = {}

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """Grid cell ``(row, col)`` of a floor point, clipped into the grid."""
        row = int(np.clip(y // self.resolution, 0, self.shape[0] - 1))
        col = int(np.clip(x // self.resolution, 0, self.shape[1] - 1))
        return row, col

    def mark_rect(self, layer: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> None:
        """Mark an axis-aligned rectangle on ``layer``."""
        r = self.resolution
        rows = slice(max(int(np.floor(y0 / r)), 0), max(int(np.ceil(y1 / r)), 0))
        cols = slice(max(int(np.floor(x0 / r)), 0), max(int(np.ceil(x1 / r)), 0))
        layer[rows, cols] = True
        self._navigable = {}

    def footprint_mask(self, center: tuple[float, float], half: tuple[float, float],
                       yaw: float) -> tuple[np.ndarray, slice, slice]:
        """Cells covered by a rectangle of half-extents ``half`` rotated by ``yaw``.

        Returns ``(mask, rows, cols)``: a boolean mask over the grid window ``[rows, cols]``.
        """
        c, s = abs(np.cos(yaw)), abs(np.sin(yaw))
        reach_x, reach_y = c * half[0] + s * half[1], s * half[0] + c * half[1]
        r = self.resolution
        rows = slice(max(int((center[1] - reach_y) // r), 0),
                     min(int((center[1] + reach_y) // r) + 1, self.shape[0]))
        cols = slice(max(int((center[0] - reach_x) // r), 0),
                     min(int((center[0] + reach_x) // r) + 1, self.shape[1]))
        grid_r, grid_c = np.mgrid[rows, cols]
        px = (grid_c + 0.5) * r - center[0]
        py = (grid_r + 0.5) * r - center[1]
        local_x = np.cos(yaw) * px + np.sin(yaw) * py
        local_y = -np.sin(yaw) * px + np.cos(yaw) * py
        mask = (np.abs(local_x) <= half[0] + r / 2) & (np.abs(local_y) <= half[1] + r / 2)
        return mask, rows, cols

    def mark_footprint(self, center: tuple[float, float], half: tuple[float, float],
                       yaw: float) -> None:
        """Mark a furniture footprint: a rectangle of half-extents ``half`` rotated by ``yaw``."""
        mask, rows, cols = self.footprint_mask(center, half, yaw)
        self.furniture[rows, cols] |= mask
        self._navigable = {}

    @property
    def blocked(self) -> np.ndarray:
        """Cells covered by a wall or furniture."""
        return self.walls | self.furniture

    def navigable(self, radius: float) -> np.ndarray:
        """Cells where a disc of ``radius`` metres touches nothing (cached per radius)."""
        if radius not in self._navigable:
            cells = int(np.ceil(radius / self.resolution))
            blocked = self.blocked
            grown = blocked.copy()
            padded = np.pad(blocked, cells, constant_values=True)
            for dr in range(-cells, cells + 1):
                for dc in range(-cells, cells + 1):
                    if dr * dr + dc * dc <= cells * cells:
                        grown |= padded[cells + dr:cells + dr + self.shape[0],
                                        cells + dc:cells + dc + self.shape[1]]
            self._navigable[radius] = ~grown
        return self._navigable[radius]

    def is_navigable(self, x: float, y: float, radius: float) -> bool:
        """Whether a disc of ``radius`` centred at ``(x, y)`` is free."""
        if not (0 <= x < self.shape[1] * self.resolution and 0 <= y < self.shape[0]
                * self.resolution):
            return False
        return bool(self.navigable(radius)[self.cell(x, y)])
