"""The robot-kind interface and its registry (paper section III.A and IV.A.1).

A robot pays out one cable. Its *decision variables* (``variables``: a gantry's carriage
travel, a mobile base's position, an arm's angle, nothing for a fixed winch) are what a
planner or policy chooses; its *joints* ``q_i`` end with the cable angle ``theta2`` and the
cable length ``l3``, which follow from closing the loop with the payload (inverse
kinematics). A kind is one class: its file syntax (:meth:`Robot.from_table`), its bounds,
its speed limit, its winch as a function of its variables with the Jacobian, the compiled
form of that function (:class:`WinchForm`), the checks of its geometry and its drawing.
:func:`register_robot_kind` makes a kind known to scenario files by its ``kind`` name;
nothing else in the project asks which kind a robot is.

Spatial Jacobians ``J^s`` map joint rates to the spatial twist ``(v_x, v_y, w)`` of the
cable-end frame ``{e_i}`` in the world frame ``{F}`` (paper eq. 1, eq. 9 for a gantry).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from ..fields import Fields

__all__ = ["ROBOT_KINDS", "Robot", "WinchForm", "prismatic_twist", "register_robot_kind",
           "revolute_twist"]


def prismatic_twist(angle: float) -> NDArray[np.float64]:
    """Spatial twist of a unit slide along the world angle ``angle``."""
    return np.array([np.cos(angle), np.sin(angle), 0.0])


def revolute_twist(px: float, py: float) -> NDArray[np.float64]:
    """Spatial twist of a unit rotation about the point ``(px, py)``: ``v = -w x p``."""
    return np.array([py, -px, 1.0])


@dataclass(frozen=True)
class WinchForm:
    """The compiled kernels' form of a robot's winch, in its own variables ``b``:
    ``origin + coef @ b + radius * (cos b[turn], sin b[turn])`` (``turn = -1``: no turning
    term). A gantry's rail, a mobile base's position and a fixed point are affine
    (``turn = -1``); a revolute arm's tip turns (``coef = 0``, ``radius`` its link)."""

    origin: NDArray[np.float64]  # (2,)
    coef: NDArray[np.float64]  # (2, dof)
    turn: int = -1
    radius: float = 0.0


class Robot(ABC):
    """A cable-paying robot of some kind (subclasses are the kinds; see the module)."""

    name: str
    kind: str
    #: names of the decision variables, in order (``l1`` for a gantry's travel)
    variables: ClassVar[tuple[str, ...]] = ()
    #: whether the two variables are one point in the plane, moving at a planar speed
    #: (inside a disc of radius ``v_max dt``, in a box or polygon region); otherwise each
    #: variable moves on its own within its bounds
    planar: ClassVar[bool] = False
    #: the drawing's mark of the winch: (matplotlib marker, colour, size)
    marker: ClassVar[tuple[str, str, float]] = ("s", "tab:red", 8)
    #: what the winch sits on, for messages ("rail", "winch point", ...)
    place: ClassVar[str] = "winch"
    #: the fields of its ``[[robots]]`` table, for the scenario file's documentation
    file_fields: ClassVar[str] = ""
    #: the dimension of the winch's position: 2 for a planar kind, 3 for a spatial one
    #: (``robots/spatial.py``); a scenario's robots all share it
    space: ClassVar[int] = 2
    #: this robot's own speed limit (m/s of its winch); None: the problem's ``v_max``
    v_max: float | None = None

    # ------------------------------------------------------------ variables
    @property
    def dof(self) -> int:
        """Number of decision variables of this robot."""
        return len(self.variables)

    @abstractmethod
    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper bounds ``(dof,)`` of the decision variables."""

    def mid_base(self) -> NDArray[np.float64]:
        """The default configuration: the middle of its range."""
        lo, hi = self.base_bounds()
        return 0.5 * (lo + hi)

    def region_vertices(self) -> NDArray[np.float64] | None:
        """A planar robot's convex region ``(k, 2)`` (counter-clockwise), or None where its
        bounds' box is its region."""
        return None

    def rate_limits(self, v_max: float) -> NDArray[np.float64]:
        """Each variable's largest rate ``(dof,)`` when the winch may move at ``v_max``
        (a planar robot's: its planar speed). Distance variables: ``v_max`` itself."""
        return np.full(self.dof, float(v_max))

    # ---------------------------------------------------------------- winch
    @abstractmethod
    def winch_form(self) -> WinchForm:
        """The winch as the compiled kernels compute it (see :class:`WinchForm`)."""

    def winch(self, base: ArrayLike = ()) -> NDArray[np.float64]:
        """World position ``(2,)`` of the cable exit point for the decision variables."""
        b = np.asarray(base, dtype=float).reshape(self.dof)
        f = self.winch_form()
        w = f.origin + f.coef @ b
        if f.turn >= 0:
            w = w + f.radius * np.array([np.cos(b[f.turn]), np.sin(b[f.turn])])
        return w

    def winch_jacobian(self, base: ArrayLike = ()) -> NDArray[np.float64]:
        """``d winch / d base`` ``(2, dof)``."""
        b = np.asarray(base, dtype=float).reshape(self.dof)
        f = self.winch_form()
        J = np.array(f.coef, dtype=float).reshape(2, self.dof)
        if f.turn >= 0:
            J[:, f.turn] += f.radius * np.array([-np.sin(b[f.turn]), np.cos(b[f.turn])])
        return J

    def rail(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """``(origin, direction)`` when ``winch(s) = origin + s * direction`` for a single
        variable ``s`` (the rail kernels' fast path); None otherwise."""
        return None

    # ------------------------------------------------------------- geometry
    def reach(self) -> NDArray[np.float64]:
        """Points ``(k, 2)`` that outline where the winch can be, for the arena check
        (none for a robot whose region is where it may go)."""
        return np.zeros((0, 2))

    def winch_segment(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The segment (a point for a fixed winch) the winch moves on, for the check that
        two winches never share a place; None where that check does not apply."""
        return None

    def draw(self, ax: Any, base: ArrayLike) -> None:  # noqa: B027 (optional: a winch alone)
        """Draw what the robot stands on (a rail, a region, an arm's link) under its cable."""

    # ---------------------------------------------------------------- joints
    def cable_base_angle(self, base: ArrayLike = ()) -> float:
        """World angle that ``theta2`` is measured from (a gantry's rail, an arm's link)."""
        return 0.0

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the entries of the joint vector ``q_i``."""
        return (*self.variables, "theta2", "l3")

    def joints_from_base(self, base: ArrayLike, theta2: float, l3: float) -> NDArray[np.float64]:
        """Full joint vector ``q_i`` from the decision variables and the cable joints."""
        return np.array([*np.asarray(base, dtype=float).reshape(self.dof), theta2, l3])

    def base_of(self, q: ArrayLike) -> NDArray[np.float64]:
        """The decision variables contained in the joint vector ``q_i``."""
        return np.asarray(q, dtype=float)[: self.dof]

    @abstractmethod
    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Spatial Jacobian ``J^s (3, len(q))`` of the cable-end frame."""

    def inverse_kinematics(self, base: ArrayLike, attachment: ArrayLike) -> NDArray[np.float64]:
        """Joints ``q_i`` that put the cable end on the world point ``attachment``
        (``theta2`` from :meth:`cable_base_angle`, ``l3`` the cable length)."""
        e = self.winch(base)
        d = np.asarray(attachment, dtype=float) - e
        l3 = float(np.hypot(d[0], d[1]))
        theta2 = float(np.arctan2(d[1], d[0]) - self.cable_base_angle(base))
        theta2 = (theta2 + np.pi) % (2 * np.pi) - np.pi
        return self.joints_from_base(base, theta2, l3)

    def cable_end(self, q: ArrayLike) -> NDArray[np.float64]:
        """Forward kinematics: world position of the cable's free end for joints ``q_i``."""
        q = np.asarray(q, dtype=float)
        base = self.base_of(q)
        a = self.cable_base_angle(base) + q[-2]
        return self.winch(base) + q[-1] * np.array([np.cos(a), np.sin(a)])

    # ------------------------------------------------------------------ file
    @classmethod
    @abstractmethod
    def from_table(cls, f: Fields, name: str, v_max: float | None) -> Robot:
        """The robot of a ``[[robots]]`` table (``f`` reads its fields; ``name`` and
        ``v_max`` are read already; ``v_max`` only for a kind with variables)."""


#: every robot kind a scenario file may name, by its ``kind``
ROBOT_KINDS: dict[str, type[Robot]] = {}


def register_robot_kind(cls: type[Robot]) -> type[Robot]:
    """Make ``cls`` known to scenario files as ``kind = "<cls.kind>"`` (a class decorator).
    A name already taken by another class is refused."""
    kind = cls.__dict__.get("kind", getattr(cls, "kind", None))
    if not isinstance(kind, str) or not kind:
        raise TypeError(f"{cls.__name__}: a robot kind needs a non-empty class attribute 'kind'")
    old = ROBOT_KINDS.get(kind)
    if old is not None and old is not cls and old.__qualname__ != cls.__qualname__:
        raise ValueError(f"robot kind {kind!r} is taken by {old.__name__}")
    ROBOT_KINDS[kind] = cls
    return cls
