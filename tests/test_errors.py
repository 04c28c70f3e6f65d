"""The one error template: check_number and check_integer say what a field must be."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hfsim.errors import ConfigError, check_integer, check_number


@pytest.mark.parametrize(
    "value, message",
    [
        (0, "x must be a finite number > 0 and < 1; got 0"),
        (1, "x must be a finite number > 0 and < 1; got 1"),
        (math.nan, "x must be a finite number > 0 and < 1; got nan"),
        ("0.5", "x must be a finite number > 0 and < 1; got '0.5'"),
        (True, "x must be a finite number > 0 and < 1; got True"),
        (None, "x must be given; got None"),
    ],
)
def test_check_number_refuses_with_the_template(value, message):
    with pytest.raises(ConfigError) as error:
        check_number("x", value, low=0, high=1, low_open=True, high_open=True)
    assert str(error.value) == message


def test_check_number_takes_numpy_numbers_and_reports_units():
    assert check_number("x", np.float32(0.25), low=0) == 0.25
    with pytest.raises(ConfigError, match=r"^fpm_m must be a finite number >= 0 \[m\]; got -1$"):
        check_number("fpm_m", -1, low=0, unit="m")
    assert check_number("limit", math.inf, finite=False) == math.inf


def test_check_integer_takes_whole_floats_only():
    assert check_integer("runs", 3.0, minimum=1) == 3
    assert isinstance(check_integer("runs", np.int64(3), minimum=1), int)
    with pytest.raises(ConfigError, match=r"^runs must be an integer >= 1 and <= 10000000; got 2.5$"):
        check_integer("runs", 2.5, minimum=1, maximum=10_000_000)


def test_output_file_is_checked_before_any_work(tmp_path):
    from hfsim.cli_args import output_file

    output_file("--check", tmp_path / "new" / "baseline.json")  # a folder hfsim can make
    (tmp_path / "afile").write_text("x")
    with pytest.raises(ConfigError, match=r"^--check must be a file hfsim can write, not under the file "):
        output_file("--check", tmp_path / "afile" / "baseline.json")
    with pytest.raises(ConfigError, match=r"^--check must be a file, not a folder; got "):
        output_file("--check", tmp_path)


def test_an_output_folder_inside_the_dataset_it_reads_is_refused(tmp_path):
    from hfsim.cli_args import refuse_inside

    ds = tmp_path / "ds"
    ds.mkdir()
    refuse_inside("--out", ds, ds)  # not a dataset: the reader's own error says so
    (ds / "manifest.json").write_text("{}")
    for out in (ds, ds / "report", ds / "a" / ".." / "b"):
        with pytest.raises(ConfigError, match=rf"^--out must be a folder outside the dataset '{ds}', which is read, "
                           "never written; got "):
            refuse_inside("--out", out, ds)
    refuse_inside("--out", tmp_path / "report", ds)
    refuse_inside("--out", tmp_path, ds)  # a parent holds the dataset, but a report there does not touch it
