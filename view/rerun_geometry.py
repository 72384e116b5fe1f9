"""Where every part of the crane is in 3D, from a run's states: the one place the Rerun view's geometry
is computed (numpy, vectorised over time).

World frame: E1, E2 horizontal, E3 up (Rerun's RIGHT_HAND_Z_UP), lengths in the paper's units.

Exact forward kinematics (mirrors `hybridlab.mechanics.substructures`, Eqs. 11-23):

- cabin on its base pose (x, y, delta): base point (x, y, l_q), centre of mass l_r above it, boom pivot
  x_a = (x + l_ax cos(alpha + delta), y + l_ax sin(alpha + delta), l_q + l_r + l_az);
- boom on its pivot pose (x_a, y_a, delta) with psi = beta + gamma and b1 = cos(psi) r1 + sin(psi) E3,
  r1 = (cos(alpha + delta), sin(alpha + delta), 0): centre of mass x_b = x_a + l_b b1, tip
  x_t = x_b + l_t b1;
- payload x_m = x_t + R e_R, e_R = (cos(theta) sin(phi), cos(phi), -sin(theta) sin(phi)), R = R_0 + dR.

Boom tip and payload are therefore exact (tests check them against the generated potential and kinetic
energies). Each substructure is drawn from its own coordinates: the cabin from the cabin's side of the
base joint ("base.downstream"), boom, cable and payload from the boom's side of the boom joint
("boom.downstream"); in a hybrid run the two sides of a cut differ by the emulator's interface error.

The support structure is a drawing, not the paper's model (which has no geometry beyond l_x, l_y and
the four two-storey frames' displacements). Chosen so that Eq. (18) is the rigid-body motion of the
frames' tops: frame 1 (u1 top, u2 middle storey) lies in the E1-E3 plane at E2 = -l_x and moves along
E1, frame 3 (u5, u6) at E2 = +l_x, frame 2 (u3, u4) lies in the E2-E3 plane at E1 = +l_y and moves
along E2, frame 4 (u7, u8) at E1 = -l_y; each frame is two columns FRAME_HALF_WIDTH either side of its
centre line with floors at l_q / 2 and l_q (the cabin base height), its feet on the ground, which moves
by (u_g1, u_g2) = (u_gx, A cos(Omega t)) (Eq. 162). The frames' elastic displacements u_i (a few
centimetres) are multiplied by `scale` to be visible; ground motion and everything above the support
are drawn at their true positions, so with scale != 1 the frames' tops sit (scale - 1) u off the cabin
base.

The camera of the 3D view (`camera_for`) frames every part of the crane over the whole run: it looks
at the centre of their bounding box from the side the boom points away from, slightly from above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridlab.analysis.monolithic import Solution
from hybridlab.errors import ConfigError
from hybridlab.mechanics.parameters import CraneParameters

#: half the width of each support frame, as a fraction of min(l_x, l_y) (not in the paper)
FRAME_HALF_WIDTH = 0.6
#: the cabin's drawn half sizes along r1, r2 (not in the paper); its height is 2 l_r
CABIN_HALF_SIZE = (0.2, 0.15)
SEGMENTS_PER_FRAME = 6  # two columns of two storeys, two floors


@dataclass(frozen=True)
class CraneGeometry:
    """The crane's parts at each sample time; every array's first axis is time (n samples)."""

    t: np.ndarray  # (n,)
    ground: np.ndarray  # (n, 5, 3): the outline of the ground plate, a closed strip
    frames: np.ndarray  # (n, 4, SEGMENTS_PER_FRAME, 2, 3): segments of frames 1..4 (scaled u)
    cabin_center: np.ndarray  # (n, 3)
    cabin_half_size: np.ndarray  # (3,)
    cabin_quaternion: np.ndarray  # (n, 4): (x, y, z, w), rotation by alpha + delta about E3
    mast: np.ndarray  # (n, 3, 3): cabin base -> cabin centre of mass -> boom pivot (cabin's side)
    boom: np.ndarray  # (n, 3, 3): boom pivot (boom's side) -> boom centre of mass -> tip
    cable: np.ndarray  # (n, 2, 3): tip -> payload
    payload: np.ndarray  # (n, 3)

    @property
    def tip(self) -> np.ndarray:
        return self.boom[:, 2]

    @property
    def pivot(self) -> np.ndarray:
        return self.boom[:, 0]


@dataclass(frozen=True)
class Camera:
    """An orbit camera of the 3D view: where the eye is and where it looks (world frame, m)."""

    position: tuple[float, float, float]
    target: tuple[float, float, float]


#: the eye's direction from the crane's centre: mostly horizontal, across the boom, a little above
CAMERA_DIRECTION = np.array([0.55, -1.0, 0.35])
#: eye distance in bounding-box diagonals: the whole box stays in view with the viewer's field of view
CAMERA_DISTANCE = 1.1


def bounds(g: CraneGeometry) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) corners (3,) of the box holding every drawn part of the crane at every sample."""
    parts = [g.ground, g.frames, g.mast, g.boom, g.cable, g.payload[:, None]]
    points = np.concatenate([np.asarray(p, dtype=float).reshape(-1, 3) for p in parts])
    points = points[np.all(np.isfinite(points), axis=1)]
    return points.min(axis=0), points.max(axis=0)


def camera_for(g: CraneGeometry) -> Camera:
    """A camera a person would choose: the whole crane over the whole run in view (`bounds`), seen
    across the boom's mean direction from slightly above."""
    lower, upper = bounds(g)
    centre = 0.5 * (lower + upper)
    diagonal = float(np.linalg.norm(upper - lower))
    reach = np.mean(g.tip[:, :2] - g.pivot[:, :2], axis=0)  # the boom's mean horizontal direction
    heading = np.arctan2(reach[1], reach[0]) if np.linalg.norm(reach) > 0 else 0.0
    c, s = np.cos(heading), np.sin(heading)
    d = CAMERA_DIRECTION / np.linalg.norm(CAMERA_DIRECTION)
    eye = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]])  # turned with the boom
    position = centre + CAMERA_DISTANCE * diagonal * eye
    return Camera(tuple(float(v) for v in position), tuple(float(v) for v in centre))  # type: ignore[arg-type]


def ground_motion(t: np.ndarray, params: CraneParameters) -> np.ndarray:
    """(n, 2): (u_g1, u_g2) = (u_gx, A cos(Omega t)), Eq. (162) and paper-notes N4."""
    t = np.asarray(t, dtype=float)
    ex = params.excitation
    return np.column_stack([np.full(t.shape, params.initial.u_gx), ex.A * np.cos(ex.Omega * t)])


def cabin_points(base: np.ndarray, params: CraneParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Base point, centre of mass and boom pivot (each (n, 3)) of a cabin on base poses (n, 3)."""
    base = np.atleast_2d(np.asarray(base, dtype=float))
    L = params.lengths
    x, y, d = base[:, 0], base[:, 1], base[:, 2]
    a = params.initial.alpha + d
    one = np.ones_like(x)
    foot = np.column_stack([x, y, L.l_q * one])
    com = np.column_stack([x, y, (L.l_q + L.l_r) * one])
    pivot = np.column_stack([x + L.l_ax * np.cos(a), y + L.l_ax * np.sin(a), (L.l_q + L.l_r + L.l_az) * one])
    return foot, com, pivot


def boom_points(
    pivot: np.ndarray,
    gamma: np.ndarray,
    R: np.ndarray,
    phi: np.ndarray,
    theta: np.ndarray,
    params: CraneParameters,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pivot, boom centre of mass, tip and payload (each (n, 3)) from pivot poses (n, 3) = (x_a, y_a,
    delta) and the boom's gamma and the cable's R, phi, theta (each (n,))."""
    pivot = np.atleast_2d(np.asarray(pivot, dtype=float))
    L = params.lengths
    a = params.initial.alpha + pivot[:, 2]
    psi = params.initial.beta + np.asarray(gamma, dtype=float)
    b1 = np.column_stack([np.cos(psi) * np.cos(a), np.cos(psi) * np.sin(a), np.sin(psi)])
    phi, theta = np.asarray(phi, dtype=float), np.asarray(theta, dtype=float)
    e_R = np.column_stack([np.cos(theta) * np.sin(phi), np.cos(phi), -np.sin(theta) * np.sin(phi)])
    x_a = np.column_stack([pivot[:, 0], pivot[:, 1], np.full(len(a), L.l_q + L.l_r + L.l_az)])
    x_b = x_a + L.l_b * b1
    x_t = x_b + L.l_t * b1
    x_m = x_t + np.asarray(R, dtype=float)[:, None] * e_R
    return x_a, x_b, x_t, x_m


def frame_layout(params: CraneParameters) -> tuple[np.ndarray, np.ndarray]:
    """(centres (4, 2), directions (4, 2)): each frame's centre line at rest and its direction of motion."""
    lx, ly = params.lengths.l_x, params.lengths.l_y
    centres = np.array([[0.0, -lx], [ly, 0.0], [0.0, lx], [-ly, 0.0]])
    directions = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    return centres, directions


def support_segments(u: np.ndarray, ug: np.ndarray, params: CraneParameters, scale: float) -> np.ndarray:
    """(n, 4, SEGMENTS_PER_FRAME, 2, 3): the four frames' line segments from u (n, 8) and ground (n, 2).

    Frame j's top floor moves by scale * u_{2j-1}, its middle floor by scale * u_{2j}, along its
    direction, on top of the ground displacement.
    """
    u = np.atleast_2d(np.asarray(u, dtype=float))
    ug = np.atleast_2d(np.asarray(ug, dtype=float))
    n = len(u)
    centres, directions = frame_layout(params)
    half = FRAME_HALF_WIDTH * min(params.lengths.l_x, params.lengths.l_y)
    h = params.lengths.l_q
    out = np.empty((n, 4, SEGMENTS_PER_FRAME, 2, 3))
    for j in range(4):
        c, e = centres[j], directions[j]
        storeys = [np.zeros(n), scale * u[:, 2 * j + 1], scale * u[:, 2 * j]]  # ground, middle, top
        heights = (0.0, h / 2, h)
        nodes = {}
        for side, sign in (("L", -1.0), ("R", 1.0)):
            for level, (disp, z) in enumerate(zip(storeys, heights, strict=True)):
                xy = ug + c + sign * half * e + disp[:, None] * e
                nodes[side, level] = np.column_stack([xy, np.full(n, z)])
        pairs = [
            (("L", 0), ("L", 1)),
            (("L", 1), ("L", 2)),
            (("R", 0), ("R", 1)),
            (("R", 1), ("R", 2)),
            (("L", 1), ("R", 1)),
            (("L", 2), ("R", 2)),
        ]
        for s, (p, q) in enumerate(pairs):
            out[:, j, s, 0] = nodes[p]
            out[:, j, s, 1] = nodes[q]
    return out


def ground_outline(ug: np.ndarray, params: CraneParameters, margin: float = 0.2) -> np.ndarray:
    """(n, 5, 3): a closed square at z = 0 around the support, moving with the ground."""
    ug = np.atleast_2d(np.asarray(ug, dtype=float))
    r = max(params.lengths.l_x, params.lengths.l_y) + margin
    corners = np.array([[-r, -r], [r, -r], [r, r], [-r, r], [-r, -r]])
    xy = ug[:, None, :] + corners[None, :, :]
    return np.concatenate([xy, np.zeros((*xy.shape[:2], 1))], axis=2)


def _pose(sol: Solution, joint: str, side: str) -> np.ndarray:
    return np.column_stack([sol.observable(f"{joint}.{side}.{c}") for c in ("x", "y", "delta")])


def crane_geometry(sol: Solution, scale: float = 1.0) -> CraneGeometry:
    """Every part of the crane at each sample of a solved (or recorded) run; support displacements
    multiplied by `scale` (> 0). ConfigError for a bad scale."""
    if not (isinstance(scale, int | float) and np.isfinite(scale) and scale > 0):
        raise ConfigError(f"scale = {scale!r} must be a positive finite number")
    params = sol.params
    t = np.asarray(sol.t, dtype=float)
    ug = ground_motion(t, params)
    u = np.column_stack([sol.coordinate(f"u{i}") for i in range(1, 9)])
    foot, com, cabin_pivot = cabin_points(_pose(sol, "base", "downstream"), params)
    base = _pose(sol, "base", "downstream")
    pivot, boom_com, tip, payload = boom_points(
        _pose(sol, "boom", "downstream"),
        sol.coordinate("gamma"),
        sol.coordinate("R"),
        sol.coordinate("phi"),
        sol.coordinate("theta"),
        params,
    )
    half_angle = 0.5 * (params.initial.alpha + base[:, 2])
    zeros = np.zeros_like(half_angle)
    quaternion = np.column_stack([zeros, zeros, np.sin(half_angle), np.cos(half_angle)])
    L = params.lengths
    return CraneGeometry(
        t=t,
        ground=ground_outline(ug, params),
        frames=support_segments(u, ug, params, float(scale)),
        cabin_center=com,
        cabin_half_size=np.array([*CABIN_HALF_SIZE, L.l_r]),
        cabin_quaternion=quaternion,
        mast=np.stack([foot, com, cabin_pivot], axis=1),
        boom=np.stack([pivot, boom_com, tip], axis=1),
        cable=np.stack([tip, payload], axis=1),
        payload=payload,
    )


__all__ = [
    "CABIN_HALF_SIZE",
    "FRAME_HALF_WIDTH",
    "Camera",
    "CraneGeometry",
    "boom_points",
    "bounds",
    "cabin_points",
    "camera_for",
    "crane_geometry",
    "frame_layout",
    "ground_motion",
    "ground_outline",
    "support_segments",
]
