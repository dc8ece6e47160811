"""Kinematics of the double-wishbone corner: the planar four-bar loop, solved in closed form.

The linkage has one degree of freedom relative to the body, the lower-arm angle
``theta`` (rotation about the longitudinal x axis; every hinge is parallel to it, so the
linkage moves in the y-z plane of the chassis). :func:`solve_linkage` closes the loop
for one angle; :class:`LinkageTable` solves it once on a fine grid and gives the wheel
travel ``z_def(theta)``, the strut length ``L(theta)``, hence the motion ratio
``MR = dL/dz_def``, and the camber and track changes, by fast scalar lookup. Pure
geometry (numpy), no MuJoCo: the same for every corner of a car.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from quarter_car_sim.models.corner_geometry import CornerGeometry

#: Lower-arm angle range of the kinematic tables, beyond the end stops [rad].
TABLE_HALF_RANGE_RAD = 0.6
#: Grid points of the kinematic tables.
TABLE_POINTS = 6001


def _rotate(angle_rad: float, y: float, z: float) -> tuple[float, float]:
    """Rotate (y, z) about the x axis (positive turns y towards z)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return c * y - s * z, s * y + c * z


@dataclass(frozen=True)
class LinkagePose:
    """Linkage position for one lower-arm angle (chassis frame, (y, z) in metres).

    Attributes
    ----------
    lower_arm_rad, upright_rad, upper_arm_rad : float
        Absolute rotations about x from the design position (the upright's is the
        camber change with the opposite sign: positive tilts its top inwards).
    wheel_centre_m, upper_ball_joint_m : tuple[float, float]
        Wheel centre and upper ball joint.
    deflection_m : float
        ``z_def`` = minus the wheel-centre rise relative to the body.
    strut_length_m : float
        Distance between the strut mounts.
    """

    lower_arm_rad: float
    upright_rad: float
    upper_arm_rad: float
    wheel_centre_m: tuple[float, float]
    upper_ball_joint_m: tuple[float, float]
    deflection_m: float
    strut_length_m: float


def solve_linkage(geometry: CornerGeometry, lower_arm_rad: float) -> LinkagePose:
    """Close the four-bar loop for a lower-arm angle (the branch of the design position).

    Parameters
    ----------
    geometry : CornerGeometry
        The corner (only its ``points`` are used).
    lower_arm_rad : float
        Lower-arm rotation about x from the design position [rad].

    Returns
    -------
    LinkagePose
        The position of every part.

    Raises
    ------
    ValueError
        The loop cannot be closed at that angle.
    """
    p = geometry.points
    a_l, b_l0, a_u, b_u0 = p["lower_arm_inner_m"], p["lower_arm_outer_m"], p["upper_arm_inner_m"], p["upper_arm_outer_m"]
    dy, dz = _rotate(lower_arm_rad, b_l0[0] - a_l[0], b_l0[1] - a_l[1])
    b_l = (a_l[0] + dy, a_l[1] + dz)
    r_upper = math.dist(a_u, b_u0)
    r_upright = math.dist(b_l0, b_u0)
    # Upper ball joint: intersection of the circle about A_u and the circle about B_l.
    d = math.dist(a_u, b_l)
    if d <= 1e-9 or d > r_upper + r_upright or d < abs(r_upper - r_upright):
        raise ValueError(f"linkage cannot close at lower-arm angle {lower_arm_rad:.4f} rad")
    a = (r_upper ** 2 - r_upright ** 2 + d ** 2) / (2.0 * d)
    h = math.sqrt(max(r_upper ** 2 - a ** 2, 0.0))
    ey, ez = (b_l[0] - a_u[0]) / d, (b_l[1] - a_u[1]) / d
    my, mz = a_u[0] + a * ey, a_u[1] + a * ez
    candidates = [(my - h * ez, mz + h * ey), (my + h * ez, mz - h * ey)]
    # The design branch: same side of the line A_u-B_l as at the design position.
    def side(q: tuple[float, float], base: tuple[float, float]) -> float:
        return (base[0] - a_u[0]) * (q[1] - a_u[1]) - (base[1] - a_u[1]) * (q[0] - a_u[0])
    design_side = math.copysign(1.0, side(b_u0, b_l0))
    b_u = next((c for c in candidates if math.copysign(1.0, side(c, b_l)) == design_side), candidates[0])
    upright = (math.atan2(b_u[1] - b_l[1], b_u[0] - b_l[0]) - math.atan2(b_u0[1] - b_l0[1], b_u0[0] - b_l0[0]))
    upper = (math.atan2(b_u[1] - a_u[1], b_u[0] - a_u[0]) - math.atan2(b_u0[1] - a_u[1], b_u0[0] - a_u[0]))
    w0 = p["wheel_centre_m"]
    wy, wz = _rotate(upright, w0[0] - b_l0[0], w0[1] - b_l0[1])
    wheel = (b_l[0] + wy, b_l[1] + wz)
    s_t, s_b0 = p["strut_top_m"], p["strut_bottom_m"]
    sy, sz = _rotate(lower_arm_rad, s_b0[0] - a_l[0], s_b0[1] - a_l[1])
    strut = math.dist(s_t, (a_l[0] + sy, a_l[1] + sz))
    return LinkagePose(lower_arm_rad=lower_arm_rad, upright_rad=upright, upper_arm_rad=upper, wheel_centre_m=wheel,
                       upper_ball_joint_m=b_u, deflection_m=-(wheel[1] - w0[1]), strut_length_m=strut)


class LinkageTable:
    """The linkage solved on a uniform grid of lower-arm angles, for fast scalar lookup.

    Attributes
    ----------
    angle_rad, deflection_m, strut_length_m, camber_rad, track_change_m : numpy.ndarray
        Grid of lower-arm angles and, at each, z_def, the strut length, the camber change
        and the wheel-centre lateral displacement.
    deflection_per_rad : numpy.ndarray
        dz_def/dtheta.
    inverse_motion_ratio : numpy.ndarray
        dz_def/dL (1 / motion ratio).
    """

    def __init__(self, geometry: CornerGeometry, half_range_rad: float = TABLE_HALF_RANGE_RAD,
                 points: int = TABLE_POINTS) -> None:
        angles = np.linspace(-half_range_rad, half_range_rad, points)
        poses = []
        for angle in angles:
            try:
                poses.append(solve_linkage(geometry, float(angle)))
            except ValueError:
                poses.append(None)
        valid = np.array([pose is not None for pose in poses])
        # Keep the contiguous stretch around the design position.
        centre = points // 2
        lo, hi = centre, centre
        while lo > 0 and valid[lo - 1]:
            lo -= 1
        while hi < points - 1 and valid[hi + 1]:
            hi += 1
        poses = poses[lo:hi + 1]
        self.angle_rad = angles[lo:hi + 1]
        self.deflection_m = np.array([pose.deflection_m for pose in poses])
        self.strut_length_m = np.array([pose.strut_length_m for pose in poses])
        self.camber_rad = -np.array([pose.upright_rad for pose in poses])
        w0 = geometry.points["wheel_centre_m"]
        self.track_change_m = np.array([pose.wheel_centre_m[0] - w0[0] for pose in poses])
        self.deflection_per_rad = np.gradient(self.deflection_m, self.angle_rad)
        length_per_rad = np.gradient(self.strut_length_m, self.angle_rad)
        if np.any(self.deflection_per_rad >= 0.0) or np.any(length_per_rad >= 0.0):
            # Restrict to the monotonic stretch around the design position.
            ok = (self.deflection_per_rad < 0.0) & (length_per_rad < 0.0)
            lo, hi = centre - lo, centre - lo
            while lo > 0 and ok[lo - 1]:
                lo -= 1
            while hi < len(ok) - 1 and ok[hi + 1]:
                hi += 1
            for name in ("angle_rad", "deflection_m", "strut_length_m", "camber_rad", "track_change_m",
                         "deflection_per_rad"):
                setattr(self, name, getattr(self, name)[lo:hi + 1])
            length_per_rad = length_per_rad[lo:hi + 1]
        if not (len(self.angle_rad) > 10 and np.all(self.deflection_per_rad < 0.0) and np.all(length_per_rad < 0.0)):
            raise ValueError("the wheel must rise and the strut shorten as the lower arm turns up "
                             "(check the linkage points)")
        self.inverse_motion_ratio = self.deflection_per_rad / length_per_rad
        self._a0 = float(self.angle_rad[0])
        self._inv_h = 1.0 / float(self.angle_rad[1] - self.angle_rad[0])
        self._last = len(self.angle_rad) - 2
        self._defl = self.deflection_m.tolist()
        self._dpr = self.deflection_per_rad.tolist()
        self._imr = self.inverse_motion_ratio.tolist()

    def angle_for_deflection(self, deflection_m: float) -> float:
        """Lower-arm angle at a deflection (inverse lookup).

        Raises
        ------
        ValueError
            The deflection is outside the linkage's range.
        """
        if not self.deflection_m[-1] <= deflection_m <= self.deflection_m[0]:
            raise ValueError(f"deflection {deflection_m} m outside the linkage range "
                             f"[{self.deflection_m[-1]:.4f}, {self.deflection_m[0]:.4f}] m")
        return float(np.interp(deflection_m, self.deflection_m[::-1], self.angle_rad[::-1]))

    def lookup(self, angle_rad: float) -> tuple[float, float, float]:
        """``(z_def, dz_def/dtheta, dz_def/dL)`` at a lower-arm angle (linear interpolation, plain floats)."""
        x = (angle_rad - self._a0) * self._inv_h
        i = int(x)
        if i < 0:
            i = 0
        elif i > self._last:
            i = self._last
        f = x - i
        d, g, r = self._defl, self._dpr, self._imr
        return (d[i] + f * (d[i + 1] - d[i]), g[i] + f * (g[i + 1] - g[i]), r[i] + f * (r[i + 1] - r[i]))
