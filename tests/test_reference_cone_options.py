"""The cone law's options: which effects need which, and where a scenario runs."""

import pytest

from ddxval.errors import ParameterError
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.robot import GraphStructure, uses_cone_law


def test_the_cone_effects_come_last_in_budget_order() -> None:
    assert SOFT_EFFECTS[-2:] == ("friction_cone", "normal_dynamics")


@pytest.mark.parametrize(
    "effects, missing",
    [
        (("rolling_radius", "side_slip", "friction_cone"), "contact_inertia"),
        (("rolling_radius", "side_slip", "contact_inertia", "normal_dynamics"), "friction_cone"),
    ],
)
def test_an_effect_without_what_it_needs_is_refused(effects: tuple, missing: str) -> None:
    with pytest.raises(ParameterError, match=missing):
        ReferenceOptions(contact_law="soft", soft_effects=effects)


def test_the_cone_law_runs_outside_the_graph() -> None:
    full = ReferenceOptions(contact_law="soft")
    assert uses_cone_law(full)
    effects = ("rolling_radius", "side_slip", "contact_inertia")
    # the default structure: no roll, CM on the axle, no lag, the lever rate, no load-following,
    # no pitch, no lateral force, no heave
    assert GraphStructure.of(full) == GraphStructure("soft", effects)
    assert not uses_cone_law(ReferenceOptions(contact_law="soft", soft_effects=SOFT_EFFECTS[:3]))
    assert not uses_cone_law(ReferenceOptions(contact_law="coulomb"))


def test_bounce_speed_must_be_positive() -> None:
    with pytest.raises(ParameterError, match="bounce_speed_m_s"):
        ReferenceOptions(bounce_speed_m_s=0.0)
