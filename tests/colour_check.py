"""Colour references for render tests: the sRGB transfer functions (IEC 61966-2-1), vectorised."""

from __future__ import annotations

import numpy as np


def srgb_encode(linear):
    """Linear values (clipped to [0, 1]) -> sRGB-encoded values in [0, 1]."""
    linear = np.clip(np.asarray(linear, float), 0.0, 1.0)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1.0 / 2.4) - 0.055)


def srgb_decode(encoded):
    """sRGB-encoded values in [0, 1] -> linear values."""
    encoded = np.asarray(encoded, float)
    return np.where(encoded <= 0.04045, encoded / 12.92, ((encoded + 0.055) / 1.055) ** 2.4)
