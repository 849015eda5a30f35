"""The planar circle's turn theta^d = theta_0 + A sin(phi) (trajectory.turn_amplitude):
its rates against central differences, the paper's path unchanged without it,
the field's validation."""

import numpy as np
import pytest

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.station.desired_motion import make_reference
from coopmanip.systems.common.desired_trajectory import CircleReference


def test_turn_rates_are_the_derivatives_of_the_turn():
    ref = CircleReference(start=(0.0, 0.1, 0.3), radius=0.02, period=3.0, revolutions=2, turn_amplitude=0.1)
    h = 1e-5
    worst_rate = worst_acceleration = 0.0
    for t in np.linspace(0.05, 5.95, 40):
        _, rd, rdd = ref(t)
        (r_plus, rd_plus, _), (r_minus, rd_minus, _) = ref(t + h), ref(t - h)
        worst_rate = max(worst_rate, np.abs((r_plus - r_minus) / (2 * h) - rd).max())
        worst_acceleration = max(worst_acceleration, np.abs((rd_plus - rd_minus) / (2 * h) - rdd).max())
    # Central differences of a C^2 quintic-phase path at h = 1e-5 s: O(h^2 r''') ~ 1e-8.
    assert worst_rate < 1e-7 and worst_acceleration < 1e-5
    # theta^d swings by A about theta_0 and comes back at the rest.
    thetas = np.array([ref(t)[0][2] for t in np.linspace(0.0, 3.0, 301)])
    assert thetas.max() == pytest.approx(0.4, abs=1e-4) and thetas.min() == pytest.approx(0.2, abs=1e-4)
    assert ref(3.0)[0][2] == pytest.approx(0.3, abs=1e-12) and ref(7.0)[1][2] == 0.0


def test_no_turn_is_the_papers_path():
    scenario = load_scenario()
    ref, turned = make_reference(scenario), make_reference(load_scenario(text="{trajectory: {turn_amplitude: [0.1]}}"))
    for t in (0.4, 1.0, 2.2):
        r, rd, rdd = ref(t)
        assert rd[2] == 0.0 and rdd[2] == 0.0 and r[2] == scenario.object.initial_pose[2]
        r_t, _, rdd_t = turned(t)
        assert np.array_equal(r_t[:2], r[:2]) and abs(r_t[2] - r[2]) > 1e-3 and abs(rdd_t[2]) > 0.0


def test_spatial_turn_is_its_yaw_amplitude():
    base = make_reference(load_scenario(name="spatial_kawasaki"))
    doubled = make_reference(load_scenario(name="spatial_kawasaki", text="{trajectory: {turn_amplitude: [0.4]}}"))
    _, twist, _ = base(1.0)
    _, twist_doubled, _ = doubled(1.0)
    assert twist[5] != 0.0 and twist_doubled[5] == pytest.approx(2.0 * twist[5], rel=1e-12)


@pytest.mark.parametrize("value", ["[2.0]", "[0.1, 0.2]", "[.nan]"])
def test_bad_turn_is_one_line(value):
    with pytest.raises(ScenarioError, match=r"trajectory\.turn_amplitude"):
        load_scenario(text=f"{{trajectory: {{turn_amplitude: {value}}}}}")
