"""Choi's scheme on the friction grasp (docs/friction_grasp.md, "Choi's
scheme"): its closed-chain law holds positions, not a normal force, and it
has no internal-force term, so nothing keeps the pads pressed and the box
falls out of the hands at once. The guard stops the run naming the pad; the
project adds no squeeze to Choi's law.
"""

import pytest

from coopmanip.diagrams.config.errors import DivergenceError
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run

# spatial_choi_closed's arms and box, each grasp a pad on the box's +-y face
# (spatial_kawasaki_friction's), in hydroelastic contact.
ON_PADS = """
duration: 0.1
plant: {contact_model: hydroelastic}
arms:
  - name: arm_a
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, -0.55, 0.0, 0.0, 0.0, 1.5707963267948966]
    grasp: {position: [0.0, -0.15, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793], kind: friction}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
  - name: arm_b
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, 0.55, 0.0, 0.0, 0.0, -1.5707963267948966]
    grasp: {position: [0.0, 0.15, 0.0], orientation: [1.5707963267948966, 0.0, 0.0], kind: friction}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
"""


@pytest.mark.parametrize("start", ["{}", "{controller: {squeeze: {mode: fixed, value: 24.5}}}"],
                         ids=["just-touching", "pressed-for-24.5-N"])
def test_choi_on_pads_drops_the_box_within_tens_of_milliseconds(start):
    scenario = load_scenario(name="spatial_choi_closed", text=[ON_PADS, start])
    assert scenario.controller.type == "choi" and all(arm.grasp.kind == "friction" for arm in scenario.arms)
    with pytest.raises(DivergenceError, match=r"arm_[ab]\.pad slip [0-9.]+ mm at t = ") as stopped:
        run(scenario)
    # Measured: the guard at 0.020 s either way, the pad 2.1 mm (just
    # touching) or 1.5 mm (pressed) down the face.
    assert stopped.value.time < 0.05
    log = stopped.value.log
    t = log["time"]
    pressed = "squeeze" in start
    for arm in ("arm_a", "arm_b"):
        normal = log[f"{arm}.friction_utilization"][:, 0]
        # Nothing in Choi's law squeezes: the pads have let go by 15 ms
        # (measured: just touching, two knocks of 23 N at 2 ms and 74 N at
        # 13 ms as the box falls past; pressed in for 24.5 N, 10.6-13.8 N
        # until 9 ms, never the 24.5 N).
        assert normal[t >= 0.015].max() == 0.0
        if pressed:
            assert normal.max() < 24.5 and normal[t >= 0.01].max() == 0.0
