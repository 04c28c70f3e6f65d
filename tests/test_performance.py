"""FPI and FPL (Eqs 11-12), known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hfsim.errors import ConfigError
from hfsim.performance import flight_performance_index, flight_performance_level


def test_fpi_rmse_and_as_printed():
    h = np.array([1.0, -1.0, 3.0, -3.0])
    ref = np.zeros(4)
    assert flight_performance_index(h, ref) == pytest.approx(math.sqrt(5.0))
    assert flight_performance_index(h, ref, "as_printed") == pytest.approx(math.sqrt(20.0) / 4)
    # as printed it is RMSE / sqrt(N)
    assert flight_performance_index(h, ref, "as_printed") == pytest.approx(math.sqrt(5.0) / 2)


def test_fpi_errors():
    with pytest.raises(ConfigError, match="unknown FPI formula 'rms'; did you mean 'rmse'"):
        flight_performance_index([1.0], [0.0], "rms")
    with pytest.raises(ConfigError):
        flight_performance_index([], [])


def test_fpl_good_poor_and_nan_is_poor():
    fpi = np.array([0.0, 5.0, 5.0001, np.nan])
    assert flight_performance_level(fpi, 5.0).tolist() == [True, True, False, False]
    with pytest.raises(ConfigError, match="fpm_m must be a finite number >= 0; got -1"):
        flight_performance_level(fpi, -1)
