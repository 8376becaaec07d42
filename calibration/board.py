"""The printed calibration board: its measured size (the configuration's ``calibration``
section, :class:`BoardSettings`) and the printable page (:func:`write_board_pdf`,
``remp-app board``).

The page is drawn so that the same file prints on A4 and on US Letter: the board (the
:class:`~calibration.charuco.CharucoTarget` layout, 7 x 5 squares, DICT_5X5_100) lies in
landscape, ``PRINT_SQUARE_M`` squares (245 x 175 mm), centred, at least
``MIN_MARGIN_MM`` from every edge of either paper; the square and marker sizes it was
drawn at, a 100 mm ruler and what to do next are printed below it. A printer that
scales ("fit to page") changes the squares: the user measures the print and enters what
they measured as ``calibration.square_m`` and ``calibration.marker_m``, which
``remp-app calibrate`` then uses (in simulation too, where the board is rendered at
those sizes).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from planning.errors import BadInputError, SettingError

#: Square and marker sides (m) the printable board is drawn at (and the configuration's
#: defaults, for a print at 100 %).
PRINT_SQUARE_M = 0.035
PRINT_MARKER_M = 0.026
#: Paper sizes (mm, portrait width x height).
PAPERS = {"a4": (210.0, 297.0), "letter": (215.9, 279.4)}
#: The least white margin (mm) between the board and a page edge, on every paper.
MIN_MARGIN_MM = 15.0
#: Pixels per millimetre of the board image embedded in the page (a module of a marker
#: is 3.7 mm: its edges are placed to 1/20 mm).
PAGE_PX_PER_MM = 20
#: Points per inch and millimetres per inch (PDF page units).
POINTS_PER_INCH = 72.0
MM_PER_INCH = 25.4
#: Length (mm) of the ruler printed under the board.
RULER_MM = 100.0


@dataclass(frozen=True)
class BoardSettings:
    """The calibration board as printed (the configuration's ``calibration`` section).

    Attributes:
        square_m: side of a chessboard square on the print, as measured (m, > 0).
        marker_m: side of an ArUco marker on the print, as measured (m, below
            ``square_m``).
    """

    square_m: float = PRINT_SQUARE_M
    marker_m: float = PRINT_MARKER_M

    def __post_init__(self):
        for name in ("square_m", "marker_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise SettingError(name, f"expected a positive length in metres, got {value!r}")
        if not self.marker_m < self.square_m:
            raise SettingError("marker_m", f"a marker ({self.marker_m:g} m) must be smaller than "
                                           f"its square (square_m {self.square_m:g} m)")

    def target(self):
        """The :class:`~calibration.charuco.CharucoTarget` of these sizes."""
        from calibration.charuco import CharucoTarget

        return CharucoTarget(square_m=float(self.square_m), marker_m=float(self.marker_m))


def page_size_mm(paper: str) -> tuple[float, float]:
    """``(width, height)`` (mm) of ``paper`` (a key of ``PAPERS``) in landscape; a
    :class:`BadInputError` naming ``--paper`` for another name."""
    if paper not in PAPERS:
        raise BadInputError(f"unknown paper {paper!r}; choose one of {', '.join(PAPERS)}",
                            field="--paper")
    w, h = PAPERS[paper]
    return max(w, h), min(w, h)


def board_fits(square_m: float, marker_m: float) -> None:
    """Refuse (:class:`BadInputError` naming ``--square-mm``) a board that does not fit
    every paper of ``PAPERS`` in landscape with ``MIN_MARGIN_MM`` on every side, or whose
    marker is not smaller than its square (``--marker-mm``)."""
    from calibration.charuco import CharucoTarget

    if not (math.isfinite(square_m) and square_m > 0):
        raise BadInputError(f"expected a positive square side, got {1000 * square_m:g} mm",
                            field="--square-mm")
    target = CharucoTarget(square_m=square_m, marker_m=marker_m)
    if not 0 < marker_m < square_m:
        raise BadInputError(f"a marker of {1000 * marker_m:g} mm does not fit a square of "
                            f"{1000 * square_m:g} mm", field="--marker-mm")
    w, h = (1000 * s for s in target.size_m)
    for paper in PAPERS:
        pw, ph = page_size_mm(paper)
        if w > pw - 2 * MIN_MARGIN_MM or h > ph - 2 * MIN_MARGIN_MM:
            raise BadInputError(f"a board of {w:g} x {h:g} mm does not fit {paper} "
                                f"({pw:g} x {ph:g} mm landscape) with {MIN_MARGIN_MM:g} mm "
                                f"margins", field="--square-mm")


def write_board_pdf(path: str | Path, paper: str = "a4", square_m: float = PRINT_SQUARE_M,
                    marker_m: float = PRINT_MARKER_M) -> dict:
    """Write the printable board to ``path`` (PDF, one landscape page of ``paper``; the
    board image embedded unresampled, ``PAGE_PX_PER_MM``) and return what was drawn:
    ``{"paper", "page_mm": (w, h), "board_mm": (w, h), "margins_mm": (x, y),
    "square_m", "marker_m"}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from calibration.charuco import CharucoTarget

    board_fits(square_m, marker_m)
    target = CharucoTarget(square_m=square_m, marker_m=marker_m)
    pw, ph = page_size_mm(paper)
    bw, bh = (1000 * s for s in target.size_m)
    mx, my = (pw - bw) / 2, (ph - bh) / 2
    image = target.image(pixels_per_m=1000 * PAGE_PX_PER_MM, margin_px=0)
    fig = plt.figure(figsize=(pw / MM_PER_INCH, ph / MM_PER_INCH))
    ax = fig.add_axes((mx / pw, my / ph, bw / pw, bh / ph))
    ax.imshow(image, cmap="gray", vmin=0, vmax=255, interpolation="none",
              extent=(0, bw, bh, 0))
    ax.set_axis_off()
    text = fig.add_axes((0, 0, 1, 1), facecolor="none")
    text.set_xlim(0, pw)
    text.set_ylim(0, ph)
    text.set_axis_off()
    y_ruler = my - 5.0
    x0 = mx
    text.plot([x0, x0 + RULER_MM], [y_ruler, y_ruler], color="black", lw=0.6)
    for k in range(0, int(RULER_MM) + 1, 10):
        tick = 2.0 if k % 50 == 0 else 1.0
        text.plot([x0 + k, x0 + k], [y_ruler, y_ruler + tick], color="black", lw=0.4)
    text.text(x0 + RULER_MM + 2.0, y_ruler, f"{RULER_MM:g} mm", fontsize=6, va="center")
    text.text(pw / 2, my - 10.0,
              f"remp-app ChArUco board: {target.squares_x} x {target.squares_y} squares, "
              f"{target.dictionary}; drawn at squares {1000 * square_m:.1f} mm, markers "
              f"{1000 * marker_m:.1f} mm. Print at 100 % (no fit to page); measure a square "
              f"and a marker on the print", fontsize=6.5, ha="center", va="center")
    text.text(pw / 2, my - 13.5,
              "and set calibration.square_m and calibration.marker_m (metres) to what you "
              "measured. Glue it flat to a rigid plate.", fontsize=6.5, ha="center",
              va="center")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="pdf")
    plt.close(fig)
    return {"paper": paper, "page_mm": (pw, ph), "board_mm": (bw, bh), "margins_mm": (mx, my),
            "square_m": square_m, "marker_m": marker_m}
