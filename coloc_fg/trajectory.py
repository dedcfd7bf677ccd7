"""The immutable timed trajectory, its interpolation, and time association of two of them.

A :class:`Trajectory` is ``parent_T_child(t)``: stamps (N,) float64 seconds, poses (N, 4, 4)
mapping child coordinates into the parent frame, and the two frame names. It is validated
when made and never changes; every operation returns a new one.

Stamps must be sorted (non-decreasing). Real files contain repeated stamps (EuRoC's
``V102.txt`` has four), and they are kept as read so that evaluation equals evo's, which keeps
them too. Operations that need a function of time (:meth:`Trajectory.interpolate`,
:meth:`Trajectory.resample`) first call :meth:`Trajectory.deduplicated`, keeping the last pose
of each repeated stamp.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from . import geometry as geo
from .errors import AssociationError, FrameError, TrajectoryError

FloatArray = geo.FloatArray
IntArray = np.ndarray


_VALIDATION_BLOCK = 8192  # poses checked per block: the temporaries stay in cache


def _first_invalid_pose(poses: FloatArray) -> tuple[int, str] | None:
    """Index and fault of the first pose that is not finite, rigid (last row 0 0 0 1) with a
    proper rotation; None if all are."""
    for start in range(0, len(poses), _VALIDATION_BLOCK):
        block = poses[start:start + _VALIDATION_BLOCK]
        last = block[:, 3]
        # NaN and inf fail every comparison, so the cheap checks below also catch them
        ok = geo.is_rotation(block[:, :3, :3], atol=1e-6)
        for j in range(3):
            ok &= np.abs(last[:, j]) <= 1e-9
            ok &= np.isfinite(block[:, j, 3])
        ok &= np.abs(last[:, 3] - 1.0) <= 1e-9
        if not ok.all():
            k = int(np.argmin(ok))
            pose = block[k]
            if not np.all(np.isfinite(pose)):
                what = "is not finite"
            elif np.any(np.abs(pose[3] - [0.0, 0.0, 0.0, 1.0]) > 1e-9):
                what = "has a last row other than (0, 0, 0, 1)"
            else:
                what = "is not a proper rotation (orthonormal with determinant +1)"
            return start + k, what
    return None


@dataclass(frozen=True, eq=False)
class Trajectory:
    """``parent_T_child`` sampled at ``stamps`` [s]."""

    stamps: FloatArray
    poses: FloatArray
    parent: str = "world"
    child: str = "body"

    def __post_init__(self) -> None:
        self._validate_and_freeze(copy=True)

    @classmethod
    def adopt(cls, stamps: FloatArray, poses: FloatArray, parent: str = "world",
              child: str = "body") -> Trajectory:
        """A trajectory that takes over arrays its caller has just made and will not write
        again: validated like any other, but not copied (they become read-only). Stamps of
        another trajectory may be shared: they are read-only already."""
        traj = object.__new__(cls)
        for name, value in (("stamps", stamps), ("poses", poses), ("parent", parent),
                            ("child", child)):
            object.__setattr__(traj, name, value)
        traj._validate_and_freeze(copy=False)
        return traj

    def _validate_and_freeze(self, copy: bool) -> None:
        stamps = np.array(self.stamps, dtype=np.float64, copy=True if copy else None)
        poses = np.array(self.poses, dtype=np.float64, copy=True if copy else None)
        if stamps.ndim != 1:
            raise TrajectoryError(f"stamps must have shape (N,), got {stamps.shape}")
        if poses.shape != (len(stamps), 4, 4):
            raise TrajectoryError(
                f"poses must have shape ({len(stamps)}, 4, 4) to match the stamps, "
                f"got {poses.shape}"
            )
        if not np.all(np.isfinite(stamps)):
            bad = int(np.flatnonzero(~np.isfinite(stamps))[0])
            raise TrajectoryError(f"stamp {bad} is not finite ({stamps[bad]})")
        if len(stamps) > 1 and np.any(np.diff(stamps) < 0):
            bad = int(np.flatnonzero(np.diff(stamps) < 0)[0])
            raise TrajectoryError(
                f"stamps must be sorted: stamp {bad + 1} ({stamps[bad + 1]:.6f} s) comes "
                f"before stamp {bad} ({stamps[bad]:.6f} s)"
            )
        problem = _first_invalid_pose(poses)
        if problem is not None:
            bad, what = problem
            raise TrajectoryError(f"pose {bad} (t = {stamps[bad]:.6f} s) {what}")
        if not self.parent or not self.child:
            raise TrajectoryError("frame names must be non-empty")
        stamps.flags.writeable = False
        poses.flags.writeable = False
        object.__setattr__(self, "stamps", stamps)
        object.__setattr__(self, "poses", poses)

    # --- construction --------------------------------------------------------------------

    @classmethod
    def from_pos_quat_xyzw(
        cls,
        stamps: ArrayLike,
        positions: ArrayLike,
        quat_xyzw: ArrayLike,
        parent: str = "world",
        child: str = "body",
    ) -> Trajectory:
        """From positions (N, 3) [m] and quaternions (N, 4) x, y, z, w (normalised here)."""
        quat = np.asarray(quat_xyzw, dtype=float)
        norms = np.linalg.norm(quat, axis=-1) if quat.size else np.zeros(0)
        if quat.ndim != 2 or quat.shape[-1] != 4:
            raise TrajectoryError(f"quaternions must have shape (N, 4), got {quat.shape}")
        bad = ~np.isfinite(norms) | (norms < 1e-9)
        if np.any(bad):
            raise TrajectoryError(f"quaternion {int(np.argmax(bad))} has zero or non-finite "
                                  "norm")
        return cls(np.asarray(stamps, float), geo.from_pos_quat_xyzw(positions, quat),
                   parent, child)

    def replace(self, **changes: object) -> Trajectory:
        """A copy with some fields changed (validated again)."""
        fields = {"stamps": self.stamps, "poses": self.poses, "parent": self.parent,
                  "child": self.child}
        fields.update(changes)
        return Trajectory(**fields)  # type: ignore[arg-type]

    # --- views ---------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.stamps)

    def __getitem__(self, index: slice | ArrayLike) -> Trajectory:
        """Select samples by slice, integer array or boolean mask (a single int keeps 1)."""
        if isinstance(index, (int, np.integer)):
            index = np.array([int(index)])
        return self.replace(stamps=self.stamps[index], poses=self.poses[index])

    def __repr__(self) -> str:
        span = f"{self.stamps[0]:.3f}..{self.stamps[-1]:.3f} s" if len(self) else "empty"
        return f"Trajectory({self.parent}_T_{self.child}, {len(self)} poses, {span})"

    @property
    def name(self) -> str:
        """``parent_T_child``."""
        return f"{self.parent}_T_{self.child}"

    @property
    def positions(self) -> FloatArray:
        """(N, 3) [m]: the child origin in the parent frame."""
        return self.poses[:, :3, 3]

    @property
    def rotations(self) -> FloatArray:
        """(N, 3, 3)."""
        return self.poses[:, :3, :3]

    @property
    def quat_xyzw(self) -> FloatArray:
        """(N, 4) unit quaternions, scalar last, w >= 0."""
        return geo.to_pos_quat_xyzw(self.poses)[1]

    @property
    def duration(self) -> float:
        """[s]"""
        return float(self.stamps[-1] - self.stamps[0]) if len(self) else 0.0

    @property
    def yaw(self) -> FloatArray:
        """(N,) [rad] heading of the child's x axis about the parent's +Z."""
        return geo.yaw_of(self.poses)

    @property
    def roll_pitch(self) -> tuple[FloatArray, FloatArray]:
        """(N,), (N,) [rad]."""
        return geo.roll_pitch_of(self.poses)

    def path_length(self) -> float:
        """Total distance travelled [m]."""
        return float(np.sum(np.linalg.norm(np.diff(self.positions, axis=0), axis=1)))

    def distances(self) -> FloatArray:
        """(N,) cumulative distance travelled [m] from the first sample."""
        steps = np.linalg.norm(np.diff(self.positions, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(steps)])

    def rate_hz(self) -> float:
        """Median sample rate [Hz]."""
        dt = np.diff(self.stamps)
        dt = dt[dt > 0]
        if not len(dt):
            raise TrajectoryError(f"{self.name}: needs two distinct stamps for a rate")
        return float(1.0 / np.median(dt))

    def has_duplicate_stamps(self) -> bool:
        return bool(len(self) > 1 and np.any(np.diff(self.stamps) == 0))

    # --- operations ----------------------------------------------------------------------

    def between(self, t_start: float, t_end: float) -> Trajectory:
        """Samples with ``t_start <= stamp <= t_end``."""
        return self[(self.stamps >= t_start) & (self.stamps <= t_end)]

    def shifted(self, offset_s: float) -> Trajectory:
        """Same poses, stamps + ``offset_s``."""
        return self.replace(stamps=self.stamps + offset_s)

    def deduplicated(self, keep: Literal["first", "last"] = "last") -> Trajectory:
        """Drop samples whose stamp repeats, keeping the first or last of each run."""
        if not self.has_duplicate_stamps():
            return self
        d = np.diff(self.stamps) > 0
        mask = np.r_[d, True] if keep == "last" else np.r_[True, d]
        return self[mask]

    def inverse(self) -> Trajectory:
        """``child_T_parent``."""
        return Trajectory.adopt(self.stamps, geo.inverse(self.poses), self.child, self.parent)

    def compose(self, other: Trajectory | np.ndarray, child: str | None = None) -> Trajectory:
        """``parent_T_child @ child_T_x``.

        ``other`` is a trajectory (its ``parent`` must be this ``child``, its stamps equal to
        these, else interpolate it first) or one constant (4, 4) transform, whose far frame is
        named by ``child``.
        """
        if isinstance(other, Trajectory):
            if other.parent != self.child:
                raise FrameError(
                    f"cannot compose {self.name} with {other.name}: "
                    f"'{self.child}' != '{other.parent}'"
                )
            if len(other) != len(self) or not np.array_equal(other.stamps, self.stamps):
                raise TrajectoryError(
                    f"cannot compose {self.name} with {other.name}: stamps differ "
                    "(interpolate one at the other's stamps first)"
                )
            return Trajectory.adopt(self.stamps, self.poses @ other.poses, self.parent,
                                    other.child)
        transform = np.asarray(other, dtype=float)
        if transform.shape != (4, 4):
            raise TrajectoryError(f"a constant transform must be (4, 4), got {transform.shape}")
        return Trajectory.adopt(self.stamps, self.poses @ transform, self.parent,
                                child or self.child)

    def premultiply(self, transform: ArrayLike, parent: str) -> Trajectory:
        """``new_parent_T_parent @ parent_T_child`` for one constant (4, 4) transform."""
        transform = np.asarray(transform, dtype=float)
        if transform.shape != (4, 4):
            raise TrajectoryError(f"a constant transform must be (4, 4), got {transform.shape}")
        return Trajectory.adopt(self.stamps, transform @ self.poses, parent, self.child)

    def leveled(self) -> Trajectory:
        """Position and yaw only (roll = pitch = 0)."""
        return self.replace(poses=geo.level(self.poses))

    def interpolate(self, stamps: ArrayLike, extrapolate: bool = False) -> Trajectory:
        """Poses at ``stamps`` [s]: linear in position, SLERP in rotation.

        Stamps outside the covered span raise unless ``extrapolate`` (then the end poses are
        held). Repeated stamps are reduced to their last pose first.
        """
        src = self.deduplicated()
        query = np.asarray(stamps, dtype=float)
        if len(src) == 0:
            raise TrajectoryError(f"{self.name}: cannot interpolate an empty trajectory")
        outside = (query < src.stamps[0]) | (query > src.stamps[-1])
        if np.any(outside) and not extrapolate:
            bad = query[outside][0]
            raise TrajectoryError(
                f"{self.name}: stamp {bad:.6f} s is outside "
                f"[{src.stamps[0]:.6f}, {src.stamps[-1]:.6f}] s"
            )
        if len(src) == 1:
            return Trajectory(query, np.repeat(src.poses, len(query), axis=0), self.parent,
                              self.child)
        q = np.clip(query, src.stamps[0], src.stamps[-1])
        idx = np.clip(np.searchsorted(src.stamps, q, side="right") - 1, 0, len(src) - 2)
        t0, t1 = src.stamps[idx], src.stamps[idx + 1]
        alpha = (q - t0) / (t1 - t0)
        poses = geo.interpolate_pairs(src.poses[idx], src.poses[idx + 1], alpha)
        return Trajectory.adopt(query.copy(), poses, self.parent, self.child)

    def resample(self, rate_hz: float, t_start: float | None = None) -> Trajectory:
        """Samples every ``1 / rate_hz`` [s] over the covered span."""
        if not rate_hz > 0:
            raise TrajectoryError(f"rate must be positive, got {rate_hz} Hz")
        start = self.stamps[0] if t_start is None else t_start
        n = int(np.floor((self.stamps[-1] - start) * rate_hz + 1e-9)) + 1
        return self.interpolate(start + np.arange(n) / rate_hz)


# --- association --------------------------------------------------------------------------


def matching_indices(
    stamps_1: FloatArray, stamps_2: FloatArray, max_diff: float, offset_2: float = 0.0
) -> tuple[IntArray, IntArray]:
    """For each stamp of ``stamps_1``, the nearest of ``stamps_2 + offset_2`` within ``max_diff``.

    Vectorised, and the same choice as evo's ``matching_time_indices`` on sorted stamps: on
    an exact tie between two neighbours the earlier one wins, and among repeated stamps in
    ``stamps_2`` the last one is taken.
    """
    s2 = np.asarray(stamps_2, dtype=float) + offset_2
    s1 = np.asarray(stamps_1, dtype=float)
    if len(s2) == 0 or len(s1) == 0:
        return np.zeros(0, int), np.zeros(0, int)
    in_range = (s1 >= s2[0] - max_diff) & (s1 <= s2[-1] + max_diff)
    ub = np.minimum(np.searchsorted(s2, s1, side="right"), len(s2) - 1)
    diff_ub = s2[ub] - s1
    lb = ub - 1
    diff_lb = np.where(ub > 0, s1 - s2[np.maximum(lb, 0)], np.inf)
    take_ub = (diff_ub <= max_diff) & (diff_ub < diff_lb)
    take_lb = ~take_ub & (diff_lb <= max_diff) & (diff_lb <= diff_ub)
    ok = in_range & (take_ub | take_lb)
    best = np.where(take_ub, ub, lb)
    i1 = np.flatnonzero(ok)
    return i1, best[ok]


def associate(
    ref: Trajectory,
    est: Trajectory,
    max_diff: float = 0.01,
    offset: float = 0.0,
    method: Literal["nearest", "interpolate"] = "nearest",
) -> tuple[Trajectory, Trajectory]:
    """Pairs of ``ref`` and ``est`` samples at (approximately) the same time.

    ``offset`` [s] is added to the stamps of ``est`` before matching (evo's ``--t_offset``).
    ``nearest`` is evo's association: it starts from the trajectory with fewer poses and
    takes the nearest stamp of the other within ``max_diff`` [s]. ``interpolate`` instead
    evaluates ``est`` at every ``ref`` stamp inside its span (``max_diff`` then bounds the gap
    between the two ``est`` samples used, so interpolation never bridges a dropout).
    Both returned trajectories keep their own stamps.
    """
    if method == "nearest":
        est_longer = len(est) > len(ref)
        short, long_ = (ref, est) if est_longer else (est, ref)
        i_short, i_long = matching_indices(
            short.stamps, long_.stamps, max_diff, offset if est_longer else -offset
        )
        if est_longer:
            i_ref, i_est = i_short, i_long
        else:
            i_ref, i_est = i_long, i_short
        if not len(i_ref):
            raise AssociationError(
                f"no matching timestamps between {ref.name} and {est.name} with max. time "
                f"diff {max_diff} (s) and time offset {offset} (s)"
            )
        return ref[i_ref], est[i_est]
    if method == "interpolate":
        src = est.deduplicated()
        query = ref.stamps - offset
        inside = (query >= src.stamps[0]) & (query <= src.stamps[-1])
        idx = np.clip(np.searchsorted(src.stamps, query, side="right") - 1, 0,
                      max(len(src) - 2, 0))
        if len(src) > 1:
            gap = src.stamps[idx + 1] - src.stamps[idx]
            inside &= gap <= max_diff
        if not np.any(inside):
            raise AssociationError(
                f"no stamps of {ref.name} fall inside {est.name} (with time offset "
                f"{offset} s and gaps of at most {max_diff} s)"
            )
        est_i = src.interpolate(query[inside])
        return ref[inside], est_i
    raise AssociationError(f"unknown association method {method!r}: use 'nearest' or "
                           "'interpolate'")
