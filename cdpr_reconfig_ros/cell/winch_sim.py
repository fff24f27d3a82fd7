"""Winches and platform of a cable cell, simulated: the state that :mod:`.execution` drives.

m_max winches, each free or attached to a connection (frame anchor : platform anchor) with an
unstretched length l0 [m]. The platform pose is always the static equilibrium of
:mod:`.plant` for the attached cables, re-solved (warm-started) after every change; pose and
tensions come out of that physics only. Faults: a broken cable leaves its connection and
carries nothing; a jammed winch keeps its l0 whatever it is commanded. A winch keeps the code of
its cable break (a jam on it is refused).

Model error (:mod:`.model_error`): the physics uses the true cell (perturbed anchors, mass, E*A)
while ``robot`` stays the robot file. Each winch's encoder reads l + offset for its free length and
its l0; commands are in those encoder units (true l0 = commanded - offset). Tensions are measured
exactly (load cells). With no model error the true cell is ``robot`` and every offset 0.0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import configuration as cfg
from ..errors import InputError
from ..kinematics import Pose, cables_at, quaternion_to_matrix
from ..robot import RobotModel
from ..stability.criterion import check
from ..vocabulary import Fault
from .model_error import EXACT, ModelError, TrueCell, start_pose, true_cell
from .plant import LOST, CableSet, Equilibrium, Load, solve_equilibrium, unstretched_at

NO_FAULT, CABLE_BREAK, WINCH_JAM = (f.label for f in (Fault.NONE, Fault.CABLE_BREAK, Fault.WINCH_JAM))
LOST_MARGIN = 1.0  # m: the platform is lost when its equilibrium leaves frame.bounds by more


@dataclass
class Winch:
    """One winch: its cable's connection (None: free) and unstretched length l0 [m]."""

    winch_id: int
    connection: cfg.Cable | None = None
    unstretched: float = 0.0
    fault: str = NO_FAULT


@dataclass(frozen=True)
class WinchReading:
    """What a winch reports: free length l [m] and l0 [m] as its encoder reads them, the rate [m/s], tension [N]."""

    winch_id: int
    connection: cfg.Cable | None
    length: float
    velocity: float
    tension: float
    unstretched: float
    fault: str


@dataclass
class WinchSimulation:
    """The simulated cell: winches plus the platform's equilibrium (see module doc)."""

    robot: RobotModel  # the robot file
    winches: list[Winch]
    equilibrium: Equilibrium
    truth: TrueCell  # the cell the physics uses
    _previous_lengths: dict = field(default_factory=dict)
    _settled: tuple | None = None  # the winches when settle() last solved (see settle)

    @classmethod
    def start(cls, robot: RobotModel, n_winches: int, cables, pose: Pose, error: ModelError = EXACT) -> WinchSimulation:
        """Winches 1..m hold ``cables`` at ``pose`` with l0 set so that the tensions are the
        library's force distribution there; raises InputError if that state is not minimal-stable
        or does not fit the winches. With model ``error``, the true platform rests where forward
        kinematics of the encoders reads ``pose``, with the true cell's force distribution there."""
        cables = cfg.validate(robot, cables, "initial_configuration")
        cfg.require_one_cable_per_frame_anchor(robot, cables, "initial_configuration")
        if len(cables) > n_winches:
            raise InputError("initial_configuration", f"{len(cables)} cables but only {n_winches} winches")
        robot.require_inside(pose.position, "initial_position")
        state = check(robot, cables, pose.position, pose.orientation)
        if not state.minimal_stable:
            raise InputError(
                "initial_configuration",
                f"{cfg.format_cables(cables)} is not minimal-stable at {list(pose.position)}: {state.reason}",
            )
        winches = [Winch(i + 1) for i in range(n_winches)]
        truth = true_cell(robot, n_winches, error)
        position, rot = start_pose(
            robot, truth, cables, range(1, len(cables) + 1), pose.position, quaternion_to_matrix(pose.orientation)
        )
        if truth.robot is not robot:
            state = check(truth.robot, cables, position, Pose.of_matrix(position, rot).orientation)
            if not state.minimal_stable:
                raise InputError("model_error", f"the true cell is not minimal-stable at the start: {state.reason}")
        a, b = cfg.anchor_arrays(truth.robot, cables)
        l0 = unstretched_at(a, b, position, rot, state.tensions, truth.robot.axial_stiffness)
        for winch, cable, length in zip(winches, cables, l0 + truth.offsets[: len(cables)], strict=False):
            winch.connection, winch.unstretched = cable, float(length)
        sim = cls(robot, winches, equilibrium=None, truth=truth)  # type: ignore[arg-type]
        sim.equilibrium = sim.solve(position, rot)
        sim._previous_lengths = sim._lengths()
        return sim

    # -- state ------------------------------------------------------------------------------
    def attached(self) -> list[Winch]:
        return [w for w in self.winches if w.connection is not None]

    def _connections(self) -> list[cfg.Cable]:
        """The cables of :meth:`attached`, in winch order (the order of the equilibrium's tensions)."""
        return [w.connection for w in self.winches if w.connection is not None]

    def configuration(self) -> cfg.Configuration:
        """The attached set, canonical order."""
        return cfg.canonical(self._connections())

    def winch_of(self, cable: cfg.Cable) -> Winch:
        """The winch holding ``cable``; KeyError when none does."""
        winch = next((w for w in self.winches if w.connection == tuple(cable)), None)
        if winch is None:
            raise KeyError(f"no winch holds cable {cable[0]}:{cable[1]}")
        return winch

    def tension(self, cable: cfg.Cable) -> float:
        return float(self.tensions([cable])[0])

    def tensions(self, cables) -> np.ndarray:
        """Measured tensions [N] of ``cables`` (order given); KeyError for a cable no winch holds."""
        by_cable = dict(zip(self._connections(), self.equilibrium.tensions, strict=False))
        return np.array([by_cable[tuple(c)] for c in cables], dtype=float)

    def _offsets(self, winches) -> np.ndarray:
        return self.truth.offsets[[w.winch_id - 1 for w in winches]]

    def cable_set(self, unstretched: dict | None = None) -> CableSet:
        """The attached cables of the true cell, with l0 overridden per winch id by ``unstretched``
        (encoder units, as commanded)."""
        att, cables, true = self.attached(), self._connections(), self.truth.robot
        a, b = cfg.anchor_arrays(true, cables) if cables else (np.zeros((0, 3)),) * 2
        l0 = [(unstretched or {}).get(w.winch_id, w.unstretched) for w in att]
        return CableSet(a, b, np.array(l0, dtype=float) - self._offsets(att), true.axial_stiffness)

    def load(self) -> Load:
        """The true platform's weight."""
        return Load(self.truth.robot.gravity_wrench(), self.truth.robot.center_of_mass)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.robot.bounds_min - LOST_MARGIN, self.robot.bounds_max + LOST_MARGIN

    def solve(self, position=None, rotation=None, unstretched: dict | None = None) -> Equilibrium:
        """Equilibrium of the attached cables (warm start: the current pose), not committed."""
        position = self.equilibrium.position if position is None else position
        rotation = self.equilibrium.rotation if rotation is None else rotation
        return solve_equilibrium(self.cable_set(unstretched), self.load(), position, rotation, self.bounds())

    # -- commands (each re-solves the equilibrium) ---------------------------------------------
    def command(self, unstretched: dict[int, float]) -> Equilibrium:
        """Pay cables in/out to the given l0 [m] per winch id (jammed winches do not move)."""
        for winch in self.attached():
            if winch.winch_id in unstretched and winch.fault != WINCH_JAM:
                winch.unstretched = float(unstretched[winch.winch_id])
        return self.settle()

    def connect(self, cable: cfg.Cable) -> Winch:
        """Attach ``cable`` to the lowest free healthy winch at zero tension (l0 = l)."""
        winch = next((w for w in self.winches if w.connection is None and w.fault == NO_FAULT), None)
        if winch is None:
            raise InputError("cable", f"no free winch for {cable[0]}:{cable[1]}")
        pair = (cable[0], cable[1])
        a, b = cfg.anchor_arrays(self.truth.robot, [pair])
        eq = self.equilibrium
        winch.connection = pair
        winch.unstretched = float(cables_at(a, b, eq.position, eq.rotation)[0][0] + self._offsets([winch])[0])
        self.settle()
        return winch

    def release(self, cable: cfg.Cable) -> Equilibrium:
        winch = self.winch_of(cable)
        winch.connection, winch.unstretched = None, 0.0
        return self.settle()

    def inject(self, winch_id: int, fault: str) -> Equilibrium:
        """Break the cable of, or jam, winch ``winch_id``; the physics decides what follows."""
        winch = next((w for w in self.winches if w.winch_id == winch_id), None)
        if winch is None:
            raise InputError("winch_id", f"no winch {winch_id} (winches 1..{len(self.winches)})")
        if fault not in (CABLE_BREAK, WINCH_JAM):
            raise InputError("fault", f"unknown fault {fault!r}")
        if fault == CABLE_BREAK and winch.connection is None:
            raise InputError("winch_id", f"winch {winch_id} has no attached cable to break")
        if fault == WINCH_JAM and winch.fault == CABLE_BREAK:
            raise InputError("winch_id", f"winch {winch_id} has a broken cable; a jam would hide that fault")
        winch.fault = fault
        if fault == CABLE_BREAK:
            winch.connection, winch.unstretched = None, 0.0
        return self.settle()

    def settle(self) -> Equilibrium:
        """Re-solve and commit the equilibrium (a lost platform keeps its last pose). With the
        winches as at the last settle and that solve converged, the committed equilibrium is kept:
        a solve warm-started there returns that pose at once (the idle cell's every tick)."""
        winches = tuple((w.connection, w.unstretched, w.fault) for w in self.winches)
        if winches != self._settled or self.equilibrium.status == LOST:
            self.equilibrium, self._settled = self.solve(), winches
        return self.equilibrium

    # -- readings -----------------------------------------------------------------------------
    def _lengths(self) -> dict[int, float]:
        """Free length [m] per attached winch id, as its encoder reads it."""
        att = self.attached()
        read = self.equilibrium.lengths + self._offsets(att)
        return {w.winch_id: float(length) for w, length in zip(att, read, strict=False)}

    def lengths(self, cables) -> np.ndarray:
        """Measured (encoder) free lengths [m] of ``cables`` (order given)."""
        read = self._lengths()
        return np.array([read[self.winch_of(c).winch_id] for c in cables])

    def readings(self, dt: float) -> list[WinchReading]:
        """Every winch's reading; velocities are differences over the last ``dt`` [s]."""
        lengths = self._lengths()
        tensions = {w.winch_id: float(f) for w, f in zip(self.attached(), self.equilibrium.tensions, strict=False)}
        out = []
        for w in self.winches:
            length = lengths.get(w.winch_id, 0.0)
            before = self._previous_lengths.get(w.winch_id, length)
            velocity = (length - before) / dt if dt > 0 and w.winch_id in lengths else 0.0
            out.append(
                WinchReading(
                    w.winch_id, w.connection, length, velocity, tensions.get(w.winch_id, 0.0), w.unstretched, w.fault
                )
            )
        self._previous_lengths = lengths
        return out

    @property
    def pose(self) -> Pose:
        """The simulated platform pose (the truth)."""
        return Pose.of_matrix(self.equilibrium.position, self.equilibrium.rotation)
