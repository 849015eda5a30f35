"""The composite law wired as an option of the object layer
(``controller.kawasaki.composite``, docs/identification.md): off, the object
layer is the paper's (no wrench read); on, its reference model reads every
arm's wrist wrench (the information structure the docs state), its scenario
checks, and a short closed-loop run whose estimate moves faster than K 15's
towards the truth while V_c = V + eps^T R eps / (4 lambda) does not grow."""

import numpy as np
import pytest
from test_decentralization import OBJECT_STATE, foreign_reads, station_reads

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.controllers.kawasaki.report import true_object_parameters
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run

COMPOSITE = "{controller: {kawasaki: {composite: {enabled: true}}}}"
SHORT_S = 1.0
# The filter's start transient (the first reading is zero: a discrete
# plant's) decays as exp(-lambda t), lambda = 20 1/s: judged from here.
AFTER_STARTUP_S = 0.3


def test_off_the_object_layer_reads_no_wrench_and_on_every_arms():
    off = MakeCooperativeDiagram(load_scenario())
    model = off.controllers["object.reference_model"]
    assert model.composite() is None
    assert set(station_reads(off.diagram, model)) == {"desired_state", "desired_acceleration", "object.estimated_state"}
    scenario = load_scenario(text=COMPOSITE)
    on = MakeCooperativeDiagram(scenario)
    model = on.controllers["object.reference_model"]
    reads = station_reads(on.diagram, model)
    for arm in scenario.arm_names():
        assert set(reads[f"{arm}.wrench_measured"]) == {f"{arm}.wrench_measured"}
    assert set(reads["object.estimated_state"]) == {OBJECT_STATE}
    # The arms' desired wrenches now carry every arm's reading: this is the
    # change of information structure, and the decentralization walk sees it.
    violations = foreign_reads(on.diagram, scenario.arm_names())
    assert sorted(v.split(" <- ")[0] for v in violations) == ["arm_a.controller.wrench_desired",
                                                              "arm_b.controller.wrench_desired"]
    assert all(v.split(" <- ")[-1] in ("station.arm_a.wrench_measured", "station.arm_b.wrench_measured")
               for v in violations)


@pytest.mark.parametrize("text, field", [
    ("{controller: {kawasaki: {variant: known, composite: {enabled: true}}}}", "controller.kawasaki.composite.enabled"),
    ("{controller: {kawasaki: {composite: {enabled: true, cutoff: 5000}}}}", "controller.kawasaki.composite.cutoff"),
    ("{controller: {kawasaki: {composite: {enabled: true, cutoff: -1}}}}", "controller.kawasaki.composite.cutoff"),
    ("{controller: {kawasaki: {composite: {enabled: true, weight: [1, 1]}}}}", "controller.kawasaki.composite.weight"),
    ("{controller: {kawasaki: {composite: {enabled: true, weight: [1, -1, 1]}}}}",
     "controller.kawasaki.composite.weight"),
    ("{controller: {kawasaki: {composite: {enabled: true}}}, faults: {detection: {pose_check: true}}}",
     "controller.kawasaki.composite.enabled"),
])
def test_bad_composite_fields_are_one_line(text, field):
    with pytest.raises(ScenarioError) as e:
        load_scenario(text=text)
    assert e.value.field == field


@pytest.fixture(scope="module")
def short_runs():
    """1 s of the paper's experiment (adaptive) with K 15 alone and with the composite law."""
    return {name: run(load_scenario(text=[f"{{duration: {SHORT_S}}}", text]))
            for name, text in (("k15", ""), ("composite", COMPOSITE))}


@pytest.mark.slow
def test_the_composite_estimate_moves_towards_the_truth_and_v_c_does_not_grow(short_runs):
    log_k, summary_k, _ = short_runs["k15"]
    log_c, summary_c, _ = short_runs["composite"]
    truth = true_object_parameters(load_scenario())
    m_k, m_c = summary_k["object_mass_estimate_kg"], summary_c["object_mass_estimate_kg"]
    assert summary_c["complete"] and 0.0 < m_k < m_c < truth[0] * 1.05, (m_k, m_c)
    assert abs(m_c - truth[0]) < 0.5 * abs(m_k - truth[0]), (m_k, m_c)
    lyapunov = summary_c["lyapunov"]
    t = log_c["time"]
    V_c = log_c["lyapunov.V_c"]
    after = t >= AFTER_STARTUP_S
    # V_c = V from a start at rest, up to the filter's start transient.
    assert lyapunov["V_c_start"] == pytest.approx(lyapunov["V_start"], rel=1e-3)
    growth = np.max(np.diff(V_c[after]))
    explained = 0.5 * np.max(np.abs(np.diff(V_c[after], 2)))
    assert growth <= explained, (growth, explained)
    assert V_c[-1] < V_c[np.searchsorted(t, AFTER_STARTUP_S)]
    # Without the law there is no V_c.
    assert "lyapunov.V_c" not in log_k and "V_c_end" not in summary_k["lyapunov"]


# The planar turn that excites the block's inertia (docs/identification.md):
# theta^d = theta_0 + 0.1 sin(phi), |theta''| up to 1.5 rad/s^2.
TURN = "{trajectory: {turn_amplitude: [0.1]}}"


@pytest.mark.slow
def test_on_a_turning_path_the_composite_law_identifies_the_blocks_inertia():
    """15 s of the paper's experiment on the turning path with the composite
    law: measured m = 49.9725 g (-0.055 %), I = 7.5238e-6 kg m^2 (+0.32 %),
    swinging by up to 10 % within the last revolution (K 15's pull)."""
    scenario = load_scenario(text=[COMPOSITE, TURN])
    log, summary, _ = run(scenario)
    truth = true_object_parameters(scenario)
    np.testing.assert_allclose(log["object.reference_model.parameter_estimate"][-1], truth, rtol=0.05)
    t, V_c = log["time"], log["lyapunov.V_c"]
    after = t >= AFTER_STARTUP_S
    assert np.max(np.diff(V_c[after])) <= 0.5 * np.max(np.abs(np.diff(V_c[after], 2)))
    assert summary["max_grasp_violation_m"] < 1e-5  # measured 1.6 um
