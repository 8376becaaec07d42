"""The calibration target: a ChArUco board, its printable image, and its pose in a camera
image (OpenCV ``aruco``: detection, sub-pixel ChArUco corners, ``solvePnP``).

Board frame: origin at the board's outer corner of square (0, 0), x along the squares'
columns, y along the rows, z out of the printed face's back (OpenCV's convention, so a
camera looking at the board sees its z axis pointing away). Metres.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.frame import Intrinsics

#: A view needs at least this many ChArUco corners to give a pose.
MIN_CORNERS = 6
#: Resolution (pixels per metre of board) and white margin (pixels) of the texture a
#: simulated cell renders the board from.
TEXTURE_PX_PER_M = 2000.0
TEXTURE_MARGIN_PX = 60


@dataclass(frozen=True)
class CharucoTarget:
    """A ChArUco board.

    Attributes:
        squares_x, squares_y: squares along x (columns) and y (rows).
        square_m: side of a chessboard square (m).
        marker_m: side of an ArUco marker inside a white square (m).
        dictionary: the ArUco dictionary's name in ``cv2.aruco`` (``DICT_5X5_100``).
    """

    squares_x: int = 7
    squares_y: int = 5
    square_m: float = 0.04
    marker_m: float = 0.03
    dictionary: str = "DICT_5X5_100"

    def board(self) -> "cv2.aruco.CharucoBoard":
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard((self.squares_x, self.squares_y), self.square_m,
                                      self.marker_m, d)

    @property
    def size_m(self) -> tuple[float, float]:
        """``(width, height)`` of the squares' area (m)."""
        return self.squares_x * self.square_m, self.squares_y * self.square_m

    def image(self, pixels_per_m: float, margin_px: int) -> np.ndarray:
        """The printable board, ``uint8`` grey, with a white margin of ``margin_px``.

        Pixel ``(u, v)`` of the image shows board point
        ``((u + 0.5 - margin_px) / pixels_per_m, (v + 0.5 - margin_px) / pixels_per_m)``.
        """
        w, h = (int(round(s * pixels_per_m)) for s in self.size_m)
        return self.board().generateImage((w + 2 * margin_px, h + 2 * margin_px),
                                          marginSize=margin_px)

    def texture(self, pixels_per_m: float = TEXTURE_PX_PER_M,
                margin_px: int = TEXTURE_MARGIN_PX) -> "BoardTexture":
        """The printed board as a picture to lay in a simulated cell: :meth:`image` and
        where the board frame's origin falls on it."""
        return BoardTexture(self.image(pixels_per_m, margin_px), float(pixels_per_m),
                            (float(margin_px), float(margin_px)))


@dataclass(frozen=True)
class BoardTexture:
    """A board's printable image and its scale (the arguments of a textured quad,
    :meth:`robot.sim.backend.SimRobot.add_textured_quad`).

    Attributes:
        image: ``(h, w)`` ``uint8`` grey.
        px_per_m: image pixels per metre of board.
        origin_px: ``(u0, v0)``, the pixel corner at the board frame's origin.
    """

    image: np.ndarray
    px_per_m: float
    origin_px: tuple[float, float]


@dataclass(frozen=True)
class TargetView:
    """The target's pose in one image.

    Attributes:
        T_camera_target: ``(4, 4)`` board pose in the camera (OpenCV) frame (m).
        corners: ChArUco corners used.
        rms_px: reprojection RMS of those corners (pixels).
        object_points: ``(corners, 3)`` the corners in the board frame (m), or ``None``
            (a view given by its pose alone).
        image_points: ``(corners, 2)`` where they were found (pixels), or ``None``.
        camera_matrix: ``(3, 3)`` the intrinsics they were found with, or ``None``.
        distortion: ``(5,)`` the distortion coefficients used, or ``None``.
    """

    T_camera_target: np.ndarray
    corners: int
    rms_px: float
    object_points: np.ndarray | None = None
    image_points: np.ndarray | None = None
    camera_matrix: np.ndarray | None = None
    distortion: np.ndarray | None = None


def detect_target(image: np.ndarray, intrinsics: Intrinsics,
                  target: CharucoTarget = CharucoTarget(),
                  distortion: np.ndarray | None = None) -> TargetView | None:
    """The board's pose in ``image`` (``(H, W, 3)`` RGB or ``(H, W)`` grey uint8), or
    ``None`` when fewer than ``MIN_CORNERS`` corners are found or PnP fails."""
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
    board = target.board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(grey)
    if corners is None or ids is None or len(corners) < MIN_CORNERS:
        return None
    obj, img = board.matchImagePoints(corners, ids)
    K = intrinsics.matrix
    dist = np.zeros(5) if distortion is None else np.asarray(distortion, dtype=float)
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        return None
    projected, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    rms = float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - img.reshape(-1, 2)) ** 2,
                                       axis=1))))
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    return TargetView(T, int(len(corners)), rms, object_points=obj.reshape(-1, 3).astype(float),
                      image_points=img.reshape(-1, 2).astype(float),
                      camera_matrix=np.asarray(K, dtype=float), distortion=dist.astype(float))


def render_view(target: CharucoTarget, T_camera_target: np.ndarray, intrinsics: Intrinsics,
                pixels_per_m: float = 4000.0, margin_px: int = 60,
                background: int = 128) -> np.ndarray:
    """The exact pinhole image ``(H, W)`` uint8 of the flat board at ``T_camera_target``
    (a homography of :meth:`CharucoTarget.image`; no lens distortion): what a camera
    sees of the printed board, for tests and for planning calibration poses."""
    board = target.image(pixels_per_m, margin_px)
    s, m = float(pixels_per_m), float(margin_px)
    # board image pixel -> board metres (homogeneous)
    A = np.array([[1.0 / s, 0.0, (0.5 - m) / s], [0.0, 1.0 / s, (0.5 - m) / s],
                  [0.0, 0.0, 1.0]])
    T = np.asarray(T_camera_target, dtype=float)
    H = intrinsics.matrix @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
    return cv2.warpPerspective(board, H, (intrinsics.width, intrinsics.height),
                               flags=cv2.INTER_AREA, borderMode=cv2.BORDER_CONSTANT,
                               borderValue=background)
