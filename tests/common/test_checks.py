"""The range checks shared by every configuration's validate()."""

import math

import numpy as np
import pytest

from rwalk_drake.common.checks import (
    finite,
    finite_vector,
    in_range,
    integer_at_least,
    interval,
    non_negative,
    one_of,
    positive,
)
from rwalk_drake.common.errors import ConfigError


def test_accepted_values_come_back_converted():
    assert positive("duration", np.float64(0.5), "s") == 0.5
    assert non_negative("kd", 0) == 0.0
    assert in_range("tilt", math.pi, 0.0, math.pi, low_open=True) == math.pi
    assert integer_at_least("calls", 3, 1) == 3
    assert isinstance(integer_at_least("calls", np.int64(3), 1), int)
    assert one_of("side", "left", ("left", "right")) == "left"
    assert finite_vector("force", [0, 1, 2.5], 3) == [0.0, 1.0, 2.5]
    assert interval("range", [1, 2], 0.0) == (1.0, 2.0)
    assert finite("start_time", -1.0) == -1.0


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: positive("duration", -1.0, "s"),
            r"^duration must be a finite number > 0 s; got -1\.0\.$",
        ),
        (lambda: positive("duration", math.inf), r"duration must be a finite number > 0; got inf"),
        (lambda: positive("duration", "ten"), r"duration must be a finite number > 0; got 'ten'"),
        (lambda: positive("duration", True), r"got True"),
        (lambda: non_negative("kd", math.nan), r"kd must be a finite number >= 0; got nan"),
        (lambda: in_range("beta", 1001, 0, 1000), r"beta must be in \[0, 1000\]; got 1001"),
        (
            lambda: in_range("eps", 1.0, 0, 1, low_open=True, high_open=True),
            r"eps must be in \(0, 1\); got 1\.0",
        ),
        (lambda: integer_at_least("calls", 2.5, 1), r"calls must be an integer >= 1; got 2\.5"),
        (lambda: integer_at_least("calls", 2.0, 1), r"calls must be an integer >= 1; got 2\.0"),
        (lambda: integer_at_least("calls", False, 0), r"calls must be an integer >= 0; got False"),
        (
            lambda: integer_at_least("n", 300, 2, 200),
            r"n must be an integer in \[2, 200\]; got 300",
        ),
        (
            lambda: one_of("cone", "disc", ["pyramid", "octagon"]),
            r"cone 'disc' is not valid\. Valid values are: \['pyramid', 'octagon'\]\.",
        ),
        (
            lambda: finite_vector("force", [1, 2], 3, "N"),
            r"force must be 3 finite numbers N; got \[1, 2\]",
        ),
        (lambda: finite_vector("force", "abc", 3), r"force must be 3 finite numbers"),
        (lambda: interval("range", [2, 1]), r"range must be \[low, high\] with low <= high"),
        (lambda: interval("range", [-1, 1], 0.0), r"within \[0, inf\]; got \[-1, 1\]"),
    ],
)
def test_a_bad_value_names_the_field_the_value_and_the_valid_range(call, message):
    with pytest.raises(ConfigError, match=message):
        call()
