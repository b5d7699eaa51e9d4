"""The value checks configs run when they are built: good values pass, bad ones are named in the message."""

import math
import re

import numpy as np
import pytest

from lerobot_fold.utils.validation import (
    require_at_least,
    require_choice,
    require_finite,
    require_in_range,
    require_non_negative,
    require_nonempty,
    require_positive,
    require_range,
    require_vector,
)


def test_good_values_pass():
    require_finite("Cfg", a=-1.5, b=0, c=np.float32(2.0))
    require_positive("Cfg", a=1e-9, b=3, c=np.int64(1))
    require_non_negative("Cfg", a=0.0, b=0, c=2.5)
    require_at_least("Cfg", 1, count=1, more=10)
    require_in_range("Cfg", "p", 0.0, 0.0, 1.0)
    require_in_range("Cfg", "p", 1.0, 0.0, 1.0)
    require_range("Cfg", "r", (0.5, 0.5), low=0.0)
    require_range("Cfg", "r", [-2.0, 3.0])
    require_vector("Cfg", "v", (1.0, 2.0, 3.0), 3)
    require_nonempty("Cfg", seeds=[0])
    require_choice("Cfg.mode", "a", ("a", "b"))


@pytest.mark.parametrize(
    "check, value, says",
    [
        (require_finite, math.nan, "must be finite"),
        (require_finite, math.inf, "must be finite"),
        (require_finite, "1.0", "must be finite"),
        (require_positive, 0.0, "must be finite and > 0"),
        (require_positive, -1.0, "must be finite and > 0"),
        (require_positive, math.inf, "must be finite and > 0"),
        (require_positive, math.nan, "must be finite and > 0"),
        (require_non_negative, -1e-12, "must be finite and >= 0"),
        (require_non_negative, math.nan, "must be finite and >= 0"),
        (require_non_negative, -math.inf, "must be finite and >= 0"),
    ],
)
def test_bad_values_are_refused_with_the_field_named(check, value, says):
    with pytest.raises(ValueError, match=rf"^BoardTrackerConfig\.harris_k={re.escape(repr(value))} {says}$"):
        check("BoardTrackerConfig", harris_k=value)


def test_the_first_bad_field_among_several_is_named():
    with pytest.raises(ValueError, match=r"^Cfg\.b=-1\.0 must be finite and > 0$"):
        require_positive("Cfg", a=1.0, b=-1.0, c=2.0)


def test_the_message_reads_as_documented():
    with pytest.raises(ValueError) as err:
        require_positive("BoardTrackerConfig", harris_k=-1.0)
    assert str(err.value) == "BoardTrackerConfig.harris_k=-1.0 must be finite and > 0"


@pytest.mark.parametrize("value", [0, 0.5, math.nan, -math.inf])
def test_counts_below_the_minimum_are_refused(value):
    with pytest.raises(ValueError, match=r"^Cfg\.episodes=.* must be finite and >= 1$"):
        require_at_least("Cfg", 1, episodes=value)


@pytest.mark.parametrize("value", [-0.1, 1.1, math.nan, math.inf])
def test_values_outside_a_closed_range_are_refused(value):
    with pytest.raises(ValueError, match=r"^Cfg\.cross_scene=.* must be finite and in \[0\.0, 1\.0\]$"):
        require_in_range("Cfg", "cross_scene", value, 0.0, 1.0)


@pytest.mark.parametrize("value", [(0.8, 0.45), (0.45,), (0.1, 0.2, 0.3), (math.nan, 1.0), (-0.1, 0.5)])
def test_ranges_must_be_ordered_finite_pairs_above_their_floor(value):
    with pytest.raises(
        ValueError,
        match=r"^Cfg\.distance_m=.* must be a finite \(min, max\) pair "
        r"with 0\.0 <= min",
    ):
        require_range("Cfg", "distance_m", value, low=0.0)


def test_a_range_above_its_ceiling_is_refused():
    require_range("Cfg", "elevation_deg", (45.0, 90.0), 0.0, 90.0)
    with pytest.raises(ValueError, match=r"min <= max <= 90\.0$"):
        require_range("Cfg", "elevation_deg", (45.0, 95.0), 0.0, 90.0)


@pytest.mark.parametrize("value", [(0.0, 1.0), (0.0, 1.0, math.inf), (0.0, 1.0, 2.0, 3.0)])
def test_vectors_need_their_size_and_finite_entries(value):
    with pytest.raises(ValueError, match=r"^Cfg\.workspace_low=.* must be 3 finite numbers$"):
        require_vector("Cfg", "workspace_low", value, 3)


def test_empty_lists_and_unknown_choices_are_refused():
    with pytest.raises(ValueError, match=r"^Cfg\.seeds=\[\] must not be empty$"):
        require_nonempty("Cfg", seeds=[])
    with pytest.raises(ValueError, match=r"^Cfg\.precision='fp16' is not one of fp32, bf16$"):
        require_choice("Cfg.precision", "fp16", ("fp32", "bf16"))


def test_configs_refuse_bad_values_when_built_and_keep_their_defaults():
    from lerobot_fold.geometry.action import ActionLimits
    from lerobot_fold.perception.board_vertices import BoardTrackerConfig
    from lerobot_fold.pilqr.step_size import ResidualStepRule

    assert BoardTrackerConfig().harris_k == 0.04 and ActionLimits().max_linear_step == 0.05
    with pytest.raises(ValueError, match=r"BoardTrackerConfig\.harris_k=-1\.0 must be finite and > 0"):
        BoardTrackerConfig(harris_k=-1.0)
    with pytest.raises(ValueError, match="workspace_low"):
        ActionLimits(workspace_low=(1.2, -0.4, 0.0))
    with pytest.raises(ValueError, match=r"ResidualStepRule\.low=0\.3 must be below high=0\.2"):
        ResidualStepRule(low=0.3)
