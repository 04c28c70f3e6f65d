"""The one table of unit conversions.

JSBSim speaks feet, knots and degrees in its property names; hfsim speaks SI with the unit in
every name. Conversions happen here and nowhere else.
"""

from __future__ import annotations

import math

__all__ = ["FT_PER_M", "M_PER_FT", "KT_PER_MPS", "MPS_PER_KT", "DEG_PER_RAD", "RAD_PER_DEG", "DEG_PER_DOT"]

FT_PER_M = 1.0 / 0.3048
M_PER_FT = 0.3048
KT_PER_MPS = 3600.0 / 1852.0
MPS_PER_KT = 1852.0 / 3600.0
DEG_PER_RAD = 180.0 / math.pi
RAD_PER_DEG = math.pi / 180.0
DEG_PER_DOT = 0.35
"""Glideslope deviation: one dot (``_dots``) is 0.35 deg of angular error, a 2-dot full scale of
0.7 deg (hfsim.tasks.DOT_DEG). [deg/dot]"""
