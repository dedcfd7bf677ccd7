"""Printed markers at true size, readable by the detector."""

import numpy as np
import pytest

from coloc_fg.aruco.detect import detect_markers, make_detector, read_image
from coloc_fg.aruco.printing import PNG_DPI, parse_ids, print_markers
from coloc_fg.errors import ConfigError


def _largest_dark_square_px(image: np.ndarray) -> float:
    import cv2

    _, binary = cv2.threshold(image, 128, 255, cv2.THRESH_BINARY_INV)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    return float(max(cv2.boundingRect(c)[2] for c in contours))


def test_png_pages_hold_the_markers_at_true_size(tmp_path):
    written = print_markers("DICT_4X4_50", list(range(8)), 0.05, tmp_path / "m.png")
    assert [p.name for p in written] == ["m.png", "m-2.png"]
    first = read_image(written[0])
    a4_px = np.array([0.297, 0.210]) / 0.0254 * PNG_DPI  # the page: A4 at 300 dpi
    assert np.all(np.abs(np.array(first.shape) - a4_px) <= 1)
    side_px = _largest_dark_square_px(first)
    assert side_px == pytest.approx(0.05 / 0.0254 * PNG_DPI, abs=2)  # 5 cm at 300 dpi
    found = [*detect_markers(first, make_detector("DICT_4X4_50")).ids,
             *detect_markers(read_image(written[1]), make_detector("DICT_4X4_50")).ids]
    assert sorted(found) == list(range(8))


def test_a_pdf_is_one_file(tmp_path):
    written = print_markers("DICT_6X6_250", [3, 7], 0.1, tmp_path / "m.pdf")
    assert written == [tmp_path / "m.pdf"]
    assert (tmp_path / "m.pdf").read_bytes().startswith(b"%PDF")


def test_a_marker_larger_than_a4_gets_a_page_of_its_own(tmp_path):
    (page,) = print_markers("DICT_4X4_50", [1], 0.25, tmp_path / "big.png")
    assert _largest_dark_square_px(read_image(page)) == pytest.approx(
        0.25 / 0.0254 * PNG_DPI, abs=3)


def test_ids():
    assert parse_ids("0-3,7,9-10", "DICT_4X4_50") == [0, 1, 2, 3, 7, 9, 10]
    for text, message in (("0-", "expected ids"), ("5-2", "backwards"),
                          ("48-52", "holds ids 0-49"), ("1,1", "twice")):
        with pytest.raises(ConfigError, match=message):
            parse_ids(text, "DICT_4X4_50")


def test_bad_outputs(tmp_path):
    with pytest.raises(ConfigError, match=".pdf or .png"):
        print_markers("DICT_4X4_50", [1], 0.1, tmp_path / "m.svg")
