r"""The target's position in the world, estimated from eye-in-hand fixes and the robot's kinematics.

The target of orbit mode is static in the world, while each fiducial fix is measured in the
camera frame, noisy and now and then an outlier. :class:`TargetEstimator` maps each fix into the
world with the camera pose that the robot's own kinematics give at the fix's capture time,
``p_w = world_T_camera p_c``, and fuses the fixes in a constant-position Kalman filter:

.. math::
   P^- = P + Q\,\Delta t, \qquad S = P^- + R_w, \qquad
   d^2 = (p_w - \hat x)^\top S^{-1} (p_w - \hat x),

   K = P^- S^{-1}, \qquad \hat x \leftarrow \hat x + K (p_w - \hat x), \qquad
   P \leftarrow (I - K) P^-,

with ``R_w = R_c \Sigma R_c^T`` the fix covariance rotated into the world and ``Q`` a small
random walk that lets the estimate follow a target that was misplaced. A fix whose squared
Mahalanobis distance ``d^2`` exceeds the gate (the chi-square quantile of 3 degrees of freedom,
16.27 for 99.9 %) is an outlier and leaves the estimate alone; after
``max_consecutive_rejections`` rejected fixes in a row the filter restarts from the newest one
(the target did move). The estimate's latency is that of its newest accepted fix: the time from
the fix's capture to now, which the estimate carries so a controller can state it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NoReturn

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.teleop._robust_additions_kernel import (
    MATRIX_INNOVATION,
    MATRIX_NOISE,
    MATRIX_ROWS,
    UPDATE_FUSED,
    UPDATE_NOT_FINITE,
    VECTOR_FIX,
    VECTOR_ROWS,
    lapack_agrees,
    robust_kernels,
)
from carote.validation import FloatArray

__all__ = ["CHI2_3DOF_999", "TargetEstimate", "TargetEstimator"]

#: The 99.9 % quantile of the chi-square distribution with 3 degrees of freedom.
CHI2_3DOF_999 = 16.266


def _compiled_layout(fix_camera: npt.ArrayLike, world_T_camera: npt.ArrayLike) -> bool:
    """Whether the fix and the pose are C-ordered float64 arrays of shapes ``(3,)`` and ``(4, 4)``.

    The compiled fix-in-world (BLAS on a contiguous rotation) gives NumPy's bits for these,
    the layout :func:`carote.kinematics.frame_pose` returns; for a column-major or strided
    pose NumPy's ``@`` runs other kernels, so :func:`_fix_in_world_numpy` does it there.
    """
    return (
        isinstance(fix_camera, np.ndarray)
        and isinstance(world_T_camera, np.ndarray)
        and fix_camera.dtype == np.float64
        and world_T_camera.dtype == np.float64
        and fix_camera.shape == (3,)
        and world_T_camera.shape == (4, 4)
        and fix_camera.flags.c_contiguous
        and world_T_camera.flags.c_contiguous
    )


def _fix_in_world_numpy(
    fix_camera: npt.ArrayLike,
    world_T_camera: npt.ArrayLike,
    sigma_sq: float,
    vectors: FloatArray,
    matrices: FloatArray,
) -> None:
    """The fix and its covariance in the world, in NumPy, written to the work space."""
    fix = check.vector("fix_camera", fix_camera, 3)
    pose = check.matrix("world_T_camera", world_T_camera, 4, 4)
    rotation = pose[:3, :3]
    vectors[VECTOR_FIX] = rotation @ fix + pose[:3, 3]
    matrices[MATRIX_NOISE] = rotation @ (sigma_sq * np.eye(3)) @ rotation.T


def _refuse(fix_camera: npt.ArrayLike, world_T_camera: npt.ArrayLike) -> NoReturn:
    """Raise the error :mod:`carote.validation` gives for a non-finite fix or pose."""
    check.vector("fix_camera", fix_camera, 3)
    check.matrix("world_T_camera", world_T_camera, 4, 4)
    raise AssertionError("unreachable: the kernel found a non-finite value")  # pragma: no cover


@dataclass(frozen=True)
class TargetEstimate:
    """The estimated target and the filter's diagnostics.

    Attributes:
        position: Estimated target position in the world ``(3,)`` [m].
        covariance: Its covariance ``(3, 3)`` [m^2].
        latency_s: Time from the capture of the newest accepted fix to now [s].
        accepted: Whether the latest fix was fused.
        mahalanobis_sq: Squared Mahalanobis distance of the latest fix (0 for the first).
        rejected: Fixes rejected so far.
        restarts: Times the filter restarted after a run of rejections.
    """

    position: FloatArray
    covariance: FloatArray
    latency_s: float
    accepted: bool
    mahalanobis_sq: float
    rejected: int
    restarts: int


@dataclass
class TargetEstimator:
    """Constant-position Kalman filter of a static target, with Mahalanobis gating.

    Attributes:
        fix_sigma_m: Standard deviation of each fix coordinate in the camera frame [m].
        process_noise_m2ps: Random-walk intensity ``Q`` of the target position [m^2/s].
        gate: Squared Mahalanobis distance beyond which a fix is an outlier.
        max_consecutive_rejections: Rejections in a row after which the filter restarts.
    """

    fix_sigma_m: float
    process_noise_m2ps: float = 1e-6
    gate: float = CHI2_3DOF_999
    max_consecutive_rejections: int = 25
    _x: FloatArray | None = field(init=False, repr=False, default=None)
    _P: FloatArray = field(init=False, repr=False)
    _time: float = field(init=False, repr=False, default=0.0)
    _fix_time: float = field(init=False, repr=False, default=0.0)
    _in_a_row: int = field(init=False, repr=False, default=0)
    _rejected: int = field(init=False, repr=False, default=0)
    _restarts: int = field(init=False, repr=False, default=0)
    _last: tuple[bool, float] = field(init=False, repr=False, default=(True, 0.0))
    _vectors: FloatArray = field(init=False, repr=False)
    _matrices: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Check the noise levels and the gate.

        Raises:
            InputError: A non-positive ``fix_sigma_m`` or gate, a negative process noise, or
                fewer than one rejection before a restart.
        """
        check.scalar("fix_sigma_m", self.fix_sigma_m, minimum=0.0, strict=True)
        check.scalar("process_noise_m2ps", self.process_noise_m2ps, minimum=0.0)
        check.scalar("gate", self.gate, minimum=0.0, strict=True)
        check.scalar("max_consecutive_rejections", self.max_consecutive_rejections, minimum=1)
        self._P = np.zeros((3, 3))
        self._vectors = np.zeros((VECTOR_ROWS, 3))
        self._matrices = np.zeros((MATRIX_ROWS, 3, 3))

    @property
    def initialized(self) -> bool:
        """Whether a fix has been fused."""
        return self._x is not None

    def update(
        self, time_s: float, fix_camera: npt.ArrayLike, world_T_camera: npt.ArrayLike
    ) -> TargetEstimate:
        """Fuse one fix, captured at ``time_s`` [s] (times must not decrease).

        Args:
            time_s: Capture time of the fix [s].
            fix_camera: The target's position in the camera frame ``(3,)`` [m].
            world_T_camera: Camera pose in the world at capture ``(4, 4)``.

        Returns:
            The estimate after the fix (at ``time_s``, so with zero latency).
        """
        # The arithmetic of the module docstring, compiled (carote.teleop._robust_additions_kernel:
        # the same bits as NumPy's): in one call where numba's LAPACK gives NumPy's inverse,
        # else in two parts with NumPy's inverse between them.
        parts = robust_kernels()
        sigma_sq = float(self.fix_sigma_m**2)
        vectors, matrices = self._vectors, self._matrices
        compiled = _compiled_layout(fix_camera, world_T_camera)
        if self._x is None:
            if not compiled:
                _fix_in_world_numpy(fix_camera, world_T_camera, sigma_sq, vectors, matrices)
            elif not parts["_fix_in_world"](
                world_T_camera, fix_camera, sigma_sq, vectors, matrices
            ):
                _refuse(fix_camera, world_T_camera)
            self._restart(time_s)
            return self.estimate(time_s)
        random_walk = float(self.process_noise_m2ps * max(float(time_s) - self._time, 0.0))
        if compiled and lapack_agrees():  # the whole fix in one compiled call
            previous, self._time = self._time, float(time_s)
            status, distance = parts["_update"](
                world_T_camera,
                fix_camera,
                sigma_sq,
                self._x,
                self._P,
                random_walk,
                float(self.gate),
                vectors,
                matrices,
            )
            if status == UPDATE_NOT_FINITE:
                self._time = previous
                _refuse(fix_camera, world_T_camera)
            return self._after(time_s, float(distance), status == UPDATE_FUSED)
        if not compiled:
            _fix_in_world_numpy(fix_camera, world_T_camera, sigma_sq, vectors, matrices)
            parts["_prior"](self._x, self._P, random_walk, vectors, matrices)
        elif not parts["_innovation"](
            world_T_camera, fix_camera, sigma_sq, self._x, self._P, random_walk, vectors, matrices
        ):
            _refuse(fix_camera, world_T_camera)
        self._time = float(time_s)
        inverse = np.linalg.inv(matrices[MATRIX_INNOVATION])  # S^-1 (3, 3)
        distance, accepted = parts["_fuse"](
            self._x, self._P, inverse, vectors, matrices, float(self.gate)
        )
        return self._after(time_s, float(distance), bool(accepted))

    def _after(self, time_s: float, distance_sq: float, accepted: bool) -> TargetEstimate:
        """Count a gated fix (restarting after too many in a row), or take a fused one."""
        if not accepted:  # P = P^- (set by the kernel); x stays
            self._rejected += 1
            self._in_a_row += 1
            self._last = (False, distance_sq)
            if self._in_a_row >= self.max_consecutive_rejections:
                self._restarts += 1
                self._restart(time_s)
                self._last = (True, distance_sq)
            return self.estimate(time_s)
        self._fix_time = float(time_s)
        self._in_a_row = 0
        self._last = (True, distance_sq)
        return self.estimate(time_s)

    def _restart(self, time_s: float) -> None:
        """Start again from the fix and its covariance in the work space."""
        self._x = self._vectors[VECTOR_FIX].copy()
        self._P = self._matrices[MATRIX_NOISE].copy()
        self._time = self._fix_time = float(time_s)
        self._in_a_row = 0
        self._last = (True, 0.0)

    def estimate(self, time_s: float) -> TargetEstimate:
        """The estimate at ``time_s`` [s] (the target is static: only the latency grows).

        Raises:
            ConfigurationError: No fix has been fused yet.
        """
        if self._x is None:
            from carote.errors import ConfigurationError

            raise ConfigurationError("TargetEstimator.estimate: no fix has been fused yet")
        accepted, distance_sq = self._last
        return TargetEstimate(
            self._x.copy(),
            self._P.copy(),
            max(float(time_s) - self._fix_time, 0.0),
            accepted,
            distance_sq,
            self._rejected,
            self._restarts,
        )
