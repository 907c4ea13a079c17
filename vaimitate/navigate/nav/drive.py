"""The lattice drive on the exploration's metric map (``execute=map``).

The graph's plan follows the exploration's segments, a random walk: on the tuning files its
successful trials took 2.1x the shortest path's actions. The metric map (posegraph.py: the
recorded actions placed by the loop closures; no pose read) says where every frame was, so the
frames' map positions give the free space the robot has been in (``FreeSpace``: grid cells
within ``FREE_M`` of a frame), the robot's own moves on it give a lattice of (cell, heading)
states (``Lattice``), and Dijkstra on it gives every state's fewest actions to the goal's
place: the drive takes the move that lowers them most. Where the robot is on the map comes
from localise.py's ``MapFixes``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from vaimitate.config import FORWARD, LEFT, RIGHT, NavConfig
from vaimitate.navigate.nav.goal import goal_place
from vaimitate.navigate.nav.localise import MapFixes
from vaimitate.navigate.nav.pose import wrap

CELL_M = 0.05
"""the free-space grid's cell (half a forward step)"""
FREE_M = 0.1
"""the free space is the cells within this of a frame's map position"""
CLEAR_M = 0.15
"""a step nearer than this to the free space's edge costs up to one action more"""


def unit(yaw: float) -> np.ndarray:
    """(2,) the unit vector of a heading."""
    return np.array([math.cos(yaw), math.sin(yaw)])


class FreeSpace:
    """The grid cells within ``radius`` metres of a visited map position (the robot stood
    there, so its centre may)."""

    def __init__(self, xy: np.ndarray, radius: float, cell: float = CELL_M):
        """xy: (N, 2) visited map positions."""
        self.cell = cell
        pad = radius + 2 * cell
        self.origin = xy.min(0) - pad
        shape = np.ceil((xy.max(0) + pad - self.origin) / cell).astype(int) + 1
        visited = np.zeros(tuple(shape), bool)
        ij = np.floor((xy - self.origin) / cell).astype(int)
        visited[ij[:, 0], ij[:, 1]] = True
        r = int(round(radius / cell))
        disk = np.hypot(*np.mgrid[-r : r + 1, -r : r + 1]) <= r + 1e-9
        self.free = ndimage.binary_dilation(visited, disk)

    def index(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) map positions -> (..., 2) their cells (may lie outside the grid)."""
        return np.floor((np.asarray(xy) - self.origin) / self.cell).astype(int)

    def inside(self, ij: np.ndarray) -> np.ndarray:
        """(..., 2) cells -> (...,) True where on the grid and free."""
        h, w = self.free.shape
        ok = (ij[..., 0] >= 0) & (ij[..., 0] < h) & (ij[..., 1] >= 0) & (ij[..., 1] < w)
        out = np.zeros(ok.shape, bool)
        out[ok] = self.free[ij[..., 0][ok], ij[..., 1][ok]]
        return out


class Lattice:
    """The robot's moves on the free cells: states (cell, heading in turn steps), a turn to
    either side, a forward step into the free cell it ends in. ``values`` is every state's
    fewest actions to the goal's cells (Dijkstra on the reversed moves), ``action`` the move
    that lowers it most from a map pose. Turns cost as much as steps, so the drive turns the
    shorter way and only as much as it must (the graph's plan followed the explorer's)."""

    def __init__(self, space: FreeSpace, step_m: float, turn_deg: float, clear_m: float = 0.0):
        """clear_m > 0: a forward step into a cell nearer than this to the free space's edge
        costs up to one action more (linearly), so the drive keeps off the furniture that an
        estimate 0.1-0.2 m off would hit (dev, seed 0: 7.9 bumps a trial without it)."""
        self.space, self.step, self.clear_m = space, step_m, clear_m
        self.turns = round(360.0 / turn_deg)
        self.turn = math.radians(turn_deg)
        self.no_forward: set[tuple[int, int, int]] = set()  # (cell i, j, heading) blocked
        self.build()

    def build(self) -> None:
        """The moves on today's free cells (again after ``block``)."""
        free, n = self.space.free, self.turns
        cells = np.argwhere(free)
        self.cid = np.full(free.shape, -1)
        self.cid[tuple(cells.T)] = np.arange(len(cells))
        state = np.arange(len(cells))[:, None] * n + np.arange(n)  # (C, n)
        self.fwd = np.full(state.shape, -1)  # each state's forward successor, -1: none
        self.centre = self.space.origin + (cells + 0.5) * self.space.cell  # (C, 2) metres
        for h in range(n):
            ij = self.space.index(self.centre + self.step * unit(h * self.turn))
            ok = self.space.inside(ij)
            self.fwd[ok, h] = self.cid[ij[ok, 0], ij[ok, 1]] * n + h
        self.fwd = self.fwd.ravel()
        for i, j, h in self.no_forward:
            if self.cid[i, j] >= 0:
                self.fwd[self.cid[i, j] * n + h] = -1
        turn = state - np.arange(n)
        src = np.concatenate([state.ravel()] * 2 + [np.flatnonzero(self.fwd >= 0)])
        dst = np.concatenate(
            [
                (turn + (np.arange(n) + 1) % n).ravel(),  # left
                (turn + (np.arange(n) - 1) % n).ravel(),  # right
                self.fwd[self.fwd >= 0],
            ]
        )
        cost = np.ones(len(src))
        forward = 2 * len(cells) * n  # the forward moves follow the turns in src and dst
        if self.clear_m > 0:
            edge = ndimage.distance_transform_edt(free) * self.space.cell  # (H, W) metres
            clear = edge[tuple(cells.T)]  # (C,)
            cost[forward:] += np.clip(1 - clear[dst[forward:] // n] / self.clear_m, 0, 1)
        size = len(cells) * n
        self.moves = csr_matrix((cost, (src, dst)), shape=(size, size))
        self.reverse = self.moves.T.tocsr()  # what ``values`` searches, once per build

    def state(self, est: np.ndarray) -> int | None:
        """(3,) a map pose -> its state, None off the free cells."""
        ij = self.space.index(est[:2])
        if not self.space.inside(ij):
            return None
        return int(self.cid[ij[0], ij[1]]) * self.turns + self._heading(est[2])

    def _heading(self, yaw: float) -> int:
        """A heading in radians -> the nearest of the lattice's headings."""
        return int(round(yaw / self.turn)) % self.turns

    def block(self, est: np.ndarray) -> None:
        """A forward move from ``est`` (3,) was blocked: the cell it would have entered is not
        free, and its state has no forward move (the lattice's step starts at the cell's
        centre and may end in another cell); the moves are rebuilt."""
        at = self.space.index(est[:2])
        if self.space.inside(at):
            self.no_forward.add((int(at[0]), int(at[1]), self._heading(est[2])))
        ij = self.space.index(est[:2] + self.step * unit(est[2]))
        if self.space.inside(ij) and ij.tolist() != at.tolist():
            self.space.free[ij[0], ij[1]] = False
        self.build()

    def values(self, goal: np.ndarray, tol: float, tol_deg: float) -> np.ndarray:
        """goal: (3,) a map pose -> (C, turns) each state's fewest actions to a free cell
        within ``tol`` of the goal's position (the nearest free cell where none is that near)
        facing within ``tol_deg`` of its heading; inf where there is no way. The heading
        matters: a drive that ends facing away sees nothing like the goal, and neither the
        stop nor arrival fires (dev, seed 0: 30 views turning on the goal's place)."""
        dist = np.hypot(*(self.centre - goal[:2]).T)  # (C,) each free cell's, as built
        near = np.flatnonzero(dist <= tol)
        if len(near) == 0:
            near = np.array([int(np.argmin(dist))])
        off = np.abs(wrap(np.arange(self.turns) * self.turn - goal[2]))
        heads = np.flatnonzero(off <= math.radians(tol_deg) + 1e-9)
        if len(heads) == 0:
            heads = np.array([int(np.argmin(off))])
        start = (near[:, None] * self.turns + heads).ravel()
        to_goal = dijkstra(self.reverse, indices=start, min_only=True)
        return to_goal.reshape(len(self.centre), self.turns)

    def action(self, values: np.ndarray, est: np.ndarray) -> int | None:
        """est: (3,) the map pose -> the move to the successor state with the fewest actions
        left (forward on a tie), None where the pose is off the free cells, has no way, or is
        at the goal already. The successors are the lattice's own, so the values fall along
        the moves and the drive cannot turn back and forth at one pose."""
        s = self.state(est)
        v = values.ravel()
        if s is None or not np.isfinite(v[s]) or v[s] <= 0:
            return None
        c, h, n = divmod(s, self.turns) + (self.turns,)
        moves = [(v[self.fwd[s]] if self.fwd[s] >= 0 else np.inf, FORWARD)]
        moves += [(v[c * n + (h + 1) % n], LEFT), (v[c * n + (h - 1) % n], RIGHT)]
        return min(moves, key=lambda m: m[0])[1]


class MapDrive:
    """One trial's drive: the lattice on the goal's part of the map, the map pose, and when
    the drive yields to the graph's plan. A bump while driving marks the cell ahead as not
    free, and the graph's plan acts for the next ``drive.yield_views`` views: a map pose that
    led into furniture is off, and the plan is relative to the views (dev: the estimate
    0.3-0.4 m off in a corner, 50 bumps a trial)."""

    def __init__(
        self,
        pose: np.ndarray,
        part: np.ndarray,
        goal_nodes: list[int],
        cfg: NavConfig,
        step_m: float,
        turn_deg: float,
    ):
        """pose: (F, 3) the metric map, part: (F,) its connected sets."""
        self.cfg, self.pose, self.map_part = cfg, pose, part
        self.fixes = MapFixes(cfg.drive.window)
        self.est: np.ndarray | None = None  # the map pose at the last view
        self.driving = False  # the drive chose the last action
        self.until = 0  # the graph's plan acts until this view (after a bump)
        self.drove = 0  # views the drive acted at (bench/bench_drive.py reads it)
        self.part = int(part[goal_nodes[0]])
        space = FreeSpace(pose[part == self.part, :2], FREE_M)
        self.lattice = Lattice(space, step_m, turn_deg, CLEAR_M)
        self.goal = goal_place(pose, part, goal_nodes)
        self.values = self._values()

    def _values(self) -> np.ndarray:
        d = self.cfg.drive
        return self.lattice.values(self.goal, d.goal_m, d.goal_deg)

    def action(
        self, view: int, odo: np.ndarray, node: int, p: float, bumped: bool, last: int
    ) -> int | None:
        """The drive's move at view number ``view`` (its best frame ``node`` at P(same place)
        ``p``; ``last``: the action before it, ``bumped``: it was blocked), None: the graph's
        plan acts."""
        if p >= self.cfg.same_p and self.map_part[node] == self.part:
            self.fixes.add(view, odo, self.pose[node])
        if bumped and self.driving and last == FORWARD and self.est is not None:
            self.lattice.block(self.est)  # the cell ahead of where the robot was
            self.values = self._values()
        if bumped and self.driving:
            self.until = view + self.cfg.drive.yield_views
        self.est = self.fixes.estimate(view, odo)
        action = None
        if self.est is not None and view >= self.until:
            action = self.lattice.action(self.values, self.est)
        self.driving = action is not None
        return action

    def pose_at(self, node: int) -> np.ndarray | None:
        """The drive's map pose where homing should start from ``node``: the vote of the
        recent fixes is nearer the robot than one frame's pose (dev: a median 0.125 m against
        0.165 m); None off the drive's part of the map or without a fix."""
        if self.est is not None and self.map_part[node] == self.part:
            return self.est
        return None
