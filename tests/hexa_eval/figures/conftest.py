"""Shared checks of what a figure shows (the figcheck fixture): data inside the axes' limits,
PNGs really written."""

from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.image import imread

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def assert_png(path, width_px, height_px=None):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 5000
    img = imread(path)
    assert img.shape[1] == width_px and (height_px is None or img.shape[0] == height_px)
    assert img[..., :3].std() > 0.01  # something is drawn


def on_screen_share(ax, artist_xy):
    """Share of an artist's finite points inside ax's x and y limits (log axes: positive only)."""
    xy = np.asarray(artist_xy, dtype=float)
    xy = xy[np.isfinite(xy).all(axis=1)]
    if ax.get_yscale() == 'log':
        xy = xy[xy[:, 1] > 0]
    if not len(xy):
        return 0.0
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    return float(inside.mean())


def data_lines(ax):
    """The axes' lines that carry data (not the tolerance, not empty)."""
    return [ln for ln in ax.get_lines() if ln.get_gid() != 'tolerance' and len(ln.get_xdata()) > 0]


def assert_data_on_screen(ax, min_lines=1):
    lines = data_lines(ax)
    assert len(lines) >= min_lines, f'{ax.get_ylabel()}: {len(lines)} data lines'
    for ln in lines:
        share = on_screen_share(ax, ln.get_xydata())
        assert share >= 0.95, f'{ax.get_ylabel()}: only {share:.0%} of a line inside the limits'
    # and the data fills the axis: its peak is in the upper part, not flat on the bottom
    top = max(np.nanmax(np.asarray(ln.get_ydata(), dtype=float)) for ln in lines)
    y0, y1 = ax.get_ylim()
    if ax.get_yscale() == 'log':
        assert np.log(top / y0) / np.log(y1 / y0) > 0.5
    else:
        assert (top - y0) / (y1 - y0) > 0.3, f'{ax.get_ylabel()}: data peak {top} in limits {y0, y1}'


@pytest.fixture
def figcheck():
    return SimpleNamespace(
        assert_png=assert_png, assert_data_on_screen=assert_data_on_screen, data_lines=data_lines, share=on_screen_share
    )
