"""The one table of unit conversions.

JSBSim speaks feet, knots and degrees in its property names; hfsim speaks SI with the unit in
every name. Conversions happen here and nowhere else.
"""

from __future__ import annotations

import math

FT_PER_M = 1.0 / 0.3048
M_PER_FT = 0.3048
KT_PER_MPS = 3600.0 / 1852.0
MPS_PER_KT = 1852.0 / 3600.0
DEG_PER_RAD = 180.0 / math.pi
RAD_PER_DEG = math.pi / 180.0


def m_to_ft(x_m: float) -> float:
    return x_m * FT_PER_M


def ft_to_m(x_ft: float) -> float:
    return x_ft * M_PER_FT


def deg_to_rad(x_deg: float) -> float:
    return x_deg * RAD_PER_DEG


def rad_to_deg(x_rad: float) -> float:
    return x_rad * DEG_PER_RAD
