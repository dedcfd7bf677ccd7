"""Printable markers at true size: A4 pages (PDF, or PNG at 300 dpi), each marker's id and
dictionary written under it. The black square is ``size_m`` when printed at 100 % (no "fit
to page"); a white margin of one marker cell surrounds it, as the detector needs.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from .markers import dictionary, dictionary_size

A4_M = (0.210, 0.297)
PAGE_MARGIN_M = 0.012
PNG_DPI = 300
_LABEL_M = 0.008  #: height of the line of text under a marker


def parse_ids(text: str, dictionary_name: str) -> list[int]:
    """``"0-7"``, ``"3,5,10-12"`` as ids, each within the dictionary."""
    ids: list[int] = []
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        if not lo.isdigit() or (sep and not hi.isdigit()):
            raise ConfigError(f"--ids {text!r}: expected ids and ranges such as 0-7 or 1,3,5")
        first, last = int(lo), int(hi) if sep else int(lo)
        if last < first:
            raise ConfigError(f"--ids {text!r}: the range {part.strip()} runs backwards")
        ids.extend(range(first, last + 1))
    size = dictionary_size(dictionary_name)
    bad = [i for i in ids if i >= size]
    if bad:
        raise ConfigError(f"--ids {text!r}: {dictionary_name} holds ids 0-{size - 1}, not "
                          f"{bad[0]}")
    if len(set(ids)) != len(ids):
        raise ConfigError(f"--ids {text!r}: an id is listed twice")
    return ids


def _pages(n: int, cell_m: float, cell_h_m: float) -> tuple[tuple[float, float], int, int]:
    """Page size [m] and the grid of markers (columns, rows) on each page."""
    page = A4_M
    if cell_m > page[0] - 2 * PAGE_MARGIN_M or cell_h_m > page[1] - 2 * PAGE_MARGIN_M:
        page = (cell_m + 2 * PAGE_MARGIN_M, cell_h_m + 2 * PAGE_MARGIN_M)  # one per page
    cols = max(1, int((page[0] - 2 * PAGE_MARGIN_M) // cell_m))
    rows = max(1, int((page[1] - 2 * PAGE_MARGIN_M) // cell_h_m))
    return page, min(cols, n), rows


def print_markers(dictionary_name: str, ids: list[int], size_m: float, out: str | Path
                  ) -> list[Path]:
    """Write the markers to ``out`` (``.pdf``: one file of A4 pages; ``.png``: one file per
    page, the second and later named ``NAME-2.png``, ...). Returns the files written."""
    import cv2
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".pdf", ".png"):
        raise ConfigError(f"--out {out}: expected a .pdf or .png file")
    if not 0.005 <= size_m <= 2.0:
        raise ConfigError(f"--size-m must be in [0.005, 2] m, got {size_m}")
    if not ids:
        raise ConfigError("--ids: no marker to print")
    d = dictionary(dictionary_name)
    bits = d.markerSize + 2  # the code's cells and the black border
    margin = size_m / bits  # one cell of white around the black square
    cell_w = size_m + 2 * margin
    cell_h = cell_w + _LABEL_M + margin
    page, cols, rows = _pages(len(ids), cell_w, cell_h)
    per_page = cols * rows
    inch = 0.0254
    written: list[Path] = []
    pdf = PdfPages(out) if suffix == ".pdf" else None
    try:
        for start in range(0, len(ids), per_page):
            fig = plt.figure(figsize=(page[0] / inch, page[1] / inch))
            for k, marker_id in enumerate(ids[start:start + per_page]):
                c, r = k % cols, k // cols
                x = PAGE_MARGIN_M + c * cell_w + margin
                y = page[1] - PAGE_MARGIN_M - r * cell_h - margin - size_m
                ax = fig.add_axes((x / page[0], y / page[1], size_m / page[0],
                                   size_m / page[1]))
                ax.imshow(cv2.aruco.generateImageMarker(d, marker_id, bits * 20, borderBits=1),
                          cmap="gray", vmin=0, vmax=255, interpolation="nearest")
                ax.set_axis_off()
                fig.text((x + size_m / 2) / page[0], (y - margin / 2) / page[1],
                         f"id {marker_id}   {dictionary_name}   {size_m * 1000:g} mm",
                         ha="center", va="top", fontsize=7)
            if pdf is not None:
                pdf.savefig(fig)
            else:
                page_no = start // per_page + 1
                path = out if page_no == 1 else out.with_name(f"{out.stem}-{page_no}.png")
                fig.savefig(path, dpi=PNG_DPI)
                written.append(path)
            plt.close(fig)
    finally:
        if pdf is not None:
            pdf.close()
            written.append(out)
    return written

