"""Kawasaki et al. on the friction grasp (spatial_kawasaki_friction): the
squeeze f_int^d = lambda e chosen each tick from the friction cones beside the
force distributor (systems/kawasaki/squeeze.py's SqueezeSource), reading
F_o^d and the object state alone, and the box carried around the path by
friction.
"""

import numpy as np
import pytest

from coopmanip.diagrams.controllers.kawasaki.wiring import SQUEEZE_NAME
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.systems.common.object_model import STANDARD_GRAVITY

SCENARIO = "spatial_kawasaki_friction"
# The force loop settles the pads in the first ticks (the wrist readings are
# zero until the plant's first step), when the normal force overshoots the
# squeeze by up to 2.6 N; 1.1 N at most after 50 ms.
AFTER_STARTUP_S = 0.05
# lambda* = m g / (2 c mu): the static hold's squeeze at the margin c, for
# the 2 kg box, c = 0.8 and mu = 0.5 (24.525 N).
STATIC_HOLD_SQUEEZE = 2.0 * STANDARD_GRAVITY / (2 * 0.8 * 0.5)


def _sources(diagram, system):
    """{input port name: (source system name, its output port name)} of ``system`` in ``diagram``."""
    found = {}
    for (sink, i), (source, j) in diagram.connection_map().items():
        if sink is system:
            found[sink.get_input_port(i).get_name()] = (source.get_name(), source.get_output_port(j).get_name())
    return found


def test_the_squeeze_reads_the_desired_wrench_and_the_object_state_alone_and_feeds_the_distributor():
    scenario = load_scenario(name=SCENARIO)
    built = MakeCooperativeDiagram(scenario)
    squeeze = built.diagram.GetSubsystemByName(SQUEEZE_NAME)
    distributor = built.diagram.GetSubsystemByName("force_distributor")
    reads = _sources(built.diagram, squeeze)
    assert set(reads) == {"wrench_desired", "object.estimated_state"}
    assert reads["wrench_desired"][1] == "wrench_desired"
    assert "arm" not in " ".join(name for name, _ in reads.values())  # no arm's signal
    assert _sources(built.diagram, distributor)["internal_force"] == (SQUEEZE_NAME, "internal_force")
    # No weld holds the box.
    assert not built.model.weld_constraints and set(built.model.pads) == {"arm_a", "arm_b"}


@pytest.mark.slow
def test_the_box_rides_the_spatial_path_on_friction_within_the_margin():
    scenario = load_scenario(name=SCENARIO, text="duration: 2.0")
    log, summary, _ = run(scenario)
    assert summary["complete"]
    t = log["time"]
    q = log[f"{SQUEEZE_NAME}.squeeze"]
    floor, margin = scenario.controller.squeeze.floor, scenario.controller.squeeze.margin
    # lambda = max(floor, the cones' lambda); the path's loads ask for more
    # than the static hold (the cones' combined lambda 26.0 N by 2 s, measured;
    # the floor, 26 N, covers it until then).
    np.testing.assert_array_equal(q[:, 0], np.maximum(floor, q[:, 1]))
    assert q[:, 4].max() > STATIC_HOLD_SQUEEZE + 1.0
    after = t >= AFTER_STARTUP_S
    for arm in ("arm_a", "arm_b"):
        slip = log[f"{arm}.pad_slip"]
        # Measured 0.86 um at 1 s, creeping about 3 um/s after.
        assert np.max(np.hypot(slip[:, 0], slip[:, 1])) < 10e-6
        use = log[f"{arm}.friction_utilization"]
        # Under the margin from the plant's first step on (the log's first
        # sample precedes it: no normal force yet): 0.778 at 17 ms (the
        # start's largest), 0.762 after 50 ms, measured.
        assert use[t > 0, 3].max() < margin
        # N = lambda + the W+ share's normal part (1.5 N at most here).
        assert np.max(np.abs(use[after, 0] - q[after, 0])) < 2.0
    # The welded run's first revolution: 0.951 mm; 2 s is half of it.
    assert summary["object_position_error_rms_m"] < 2e-3


@pytest.mark.slow
def test_a_stuck_wrist_sensor_loses_the_squeeze_and_the_guard_stops_the_run_naming_the_pad():
    # Arm A's wrist reading frozen from 0.5 s, no detection: its force loop
    # works on the frozen reading and its pad slides (measured: 22 um at
    # 1.5 s, the guard at 2.051 s). The box is not lost silently.
    from coopmanip.diagrams.config.errors import DivergenceError

    text = ("{duration: 3.0, faults: {inject: [{signal: wrench, kind: stuck, arm: arm_a, start: 0.5, duration: 2.5}],"
            " detection: {enabled: false}}}")
    with pytest.raises(DivergenceError, match=r"arm_a\.pad slip 1\.0[0-9]* mm at t = [0-9.]+ s exceeds") as stopped:
        run(load_scenario(name=SCENARIO, text=text))
    assert 1.0 < stopped.value.time < 3.0
    log = stopped.value.log
    slip = log["arm_a.pad_slip"]
    before = log["time"] <= 0.5
    assert np.max(np.hypot(slip[before, 0], slip[before, 1])) < 1e-6  # it held until the fault


def test_a_fixed_squeeze_below_the_paths_bound_lets_the_moving_box_slip():
    # The cones' least fixed squeeze along the path is 20.36 N over the 12 s
    # and 19.82 N over its first second (the summary's squeeze_predicted_n,
    # over the run's duration; the static hold's 19.62 N); at 18.32 N (0.9 of
    # the whole path's) the box slips out of the moving hands and the guard
    # stops the run.
    from coopmanip.diagrams.config.errors import DivergenceError

    text = "{duration: 1.0, controller: {squeeze: {mode: fixed, value: 18.32}}}"
    with pytest.raises(DivergenceError, match=r"arm_[ab]\.pad slip [0-9.]+ mm at t = ") as stopped:
        run(load_scenario(name=SCENARIO, text=text))
    assert stopped.value.time < 1.0
    assert stopped.value.summary["friction_grasp"]["squeeze_predicted_n"] == pytest.approx(19.820, abs=1e-3)


# --- the planar experiment on pads (kawasaki_friction) ---------------------------


@pytest.mark.slow
def test_the_planar_experiment_rides_on_pads_as_it_does_welded():
    # Half a revolution of kawasaki_friction beside the same half welded
    # (kawasaki_experiment, adaptive_object): the same code path as the
    # spatial pads. Measured over the whole revolution (3 s): 1.029 mm RMS
    # either way, slip 7.0 um, utilization 0.796 at the first step and
    # 0.760 after 50 ms, lambda 0.66 to 0.688 N.
    scenario = load_scenario(name="kawasaki_friction", text="duration: 1.5")
    log, summary, built = run(scenario)
    assert summary["complete"] and set(built.model.pads) == {"arm_a", "arm_b"}
    assert not built.model.weld_constraints
    welded = run(load_scenario(name="kawasaki_experiment",
                               text="{duration: 1.5, controller: {kawasaki: {variant: adaptive_object}}}"))[1]
    # The pads' compliance (micrometres) against the block's millimetre path.
    assert summary["object_position_error_rms_m"] == pytest.approx(welded["object_position_error_rms_m"], rel=1e-3)
    assert summary["friction_grasp"]["max_slip_m"] < 10e-6
    t = log["time"]
    margin = scenario.controller.squeeze.margin
    for arm in ("arm_a", "arm_b"):
        assert log[f"{arm}.friction_utilization"][t > 0, 3].max() < margin
    # The cones' lambda follows the path's loads above the static hold's
    # m g / (2 c mu) = 0.613 N (0.620 N by 1.5 s; over the floor, 0.66 N,
    # from 1.83 s, up to 0.688 N at 3 s, measured).
    q = log[f"{SQUEEZE_NAME}.squeeze"]
    np.testing.assert_array_equal(q[:, 0], np.maximum(scenario.controller.squeeze.floor, q[:, 1]))
    assert q[:, 4].max() > 0.05 * STANDARD_GRAVITY / (2 * margin * 0.5) + 0.005


def test_the_papers_variant_adapting_the_arms_too_is_stopped_on_the_pads():
    # An honest negative result (not analysed): with the arms adapted
    # (variant adaptive) the planar loop on pads diverges, the guard stops it
    # at 80 ms on a commanded torque of 2.2e3 N m; welded, the same gains run
    # the paper's experiment.
    from coopmanip.diagrams.config.errors import DivergenceError

    text = "{duration: 0.2, controller: {kawasaki: {variant: adaptive}}}"
    with pytest.raises(DivergenceError, match=r"commanded torque") as stopped:
        run(load_scenario(name="kawasaki_friction", text=text))
    assert stopped.value.time < 0.15
