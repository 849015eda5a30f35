"""The ``faults`` section of the scenario: faults injected into the hardware
layer (``diagrams/station/faults.py``) and each arm's detection of its own sensor's."""

import dataclasses as dc

# The fault kinds of each signal (diagrams/station/faults.py).
FAULT_KINDS = {
    # A wrist force/torque sensor: reads zero, holds its last value, single
    # samples off by `size`, or a bias growing at `size` per second.
    "wrench": ("dropout", "stuck", "spike", "drift"),
    # The object-state measurement: no new sample (holds), or each sample
    # late by a random whole number of control periods up to `size` seconds.
    "object_pose": ("dropout", "jitter"),
    # A joint encoder: the joint reads `size` rad off for one sample.
    "encoder": ("glitch",),
    # A joint actuator: its torque times `size`, or zero ("dead": YAML reads
    # a bare off as false).
    "actuator": ("weak", "dead"),
}




@dc.dataclass
class FaultRecord:
    # What fails: "wrench", "object_pose", "encoder" or "actuator".
    signal: str = "wrench"
    # How it fails: one of FAULT_KINDS[signal].
    kind: str = "dropout"
    # The arm whose sensor, encoder or actuator fails (empty for
    # object_pose).
    arm: str = ""
    # Encoder and actuator faults: the joint (1 = the first), 0 for every
    # joint.
    joint: int = 0
    # When the fault starts (s) and how long it lasts (s); an encoder
    # glitch lasts one control period whatever `duration` says.
    start: float = 1.0
    duration: float = 0.5
    # The fault's size: wrench spike (N, N m) and drift (N/s, N m/s): one
    # number per entry of the signal, or one number for every entry; encoder
    # glitch: the jump (rad); actuator weak: the torque factor in [0, 1];
    # object_pose jitter: the largest delay (s); dropout, stuck, dead: unused.
    size: list[float] = dc.field(default_factory=list)
    # Spikes: how many, at seeded random control ticks inside the window,
    # each with a random sign.
    count: int = 1


@dc.dataclass
class FaultDetectionConfig:
    # Each Kawasaki arm checks its own wrist sensor (systems/hardware/sensor_monitor.py)
    # and, while the sensor is faulty, falls back to the force-sensorless
    # reference of K 23 with its adaptation and force integral paused.
    enabled: bool = True
    # What an arm does while its sensor is faulty
    # (systems/kawasaki/arm_controller.py): "hold_integral" (drop Omega dF,
    # keep Psi eta at its paused value), "sensorless" (drop Omega dF + Psi
    # eta: K 23 force-sensorless), "none" (detect and report only).
    fallback: str = "hold_integral"
    # Range: |F_k| above this (N for the force entries, N m for the moments),
    # the sensor's full scale, is a fault (a saturated or broken bridge); one
    # number per wrench entry of the task space, one for all, or empty: the
    # scene's wrist sensor's (diagrams/station/*_scene.py WRIST_FULL_SCALE:
    # planar (20, 20, 2), spatial 200 N x 3, 20 N m x 3). The reference runs stay below
    # 0.5 N; a real overload (a motor failing, 20 N) is no sensor fault, and
    # a range at a few newtons would lock the arm in its fallback, which
    # cannot bring the force down without the sensor.
    max_wrench: list[float] = dc.field(default_factory=list)
    # Rate: a change between two samples above this is a fault; entries as
    # for max_wrench, empty: the scene's WRIST_MAX_JUMP (planar 1 N, 1 N, 1 N m:
    # the reference run's largest is 0.24 N, at the grasp's first load;
    # reliability_noise's 0.42 N and 0.34 N m, real: its tracker's pose noise
    # through K_i rho W^T e_o).
    max_jump: list[float] = dc.field(default_factory=list)
    # Frozen: no entry changing by more than `frozen_tolerance` for
    # `frozen_time` (s) is a fault (a stuck or dead sensor; a live one moves
    # every sample).
    frozen_time: float = 0.01
    frozen_tolerance: float = 1e-9
    # The checks whose failure makes the arm fall back ("range", "jump",
    # "frozen"); the others are reported only. A jump alone is no reason:
    # a spike has passed by the time it is seen, and real force transients
    # jump as much (systems/hardware/sensor_monitor.py).
    fallback_checks: list[str] = dc.field(default_factory=lambda: ["range", "frozen"])
    # The sensor is healthy again once every check has passed for this long (s).
    hold_off: float = 0.1
    # Bumpless return: the force terms the fallback dropped come back over
    # this long (s), blended in linearly (systems/hardware/fault_handling.py).
    # 0 (the default, the fault table's runs) takes them back at once: a
    # torque step at the release (tests/test_bumpless_return.py).
    return_time: float = 0.0
    # Each Kawasaki arm checks the object-pose measurement against its own
    # kinematics through its grasp and, while they disagree, uses its own
    # kinematic object state (systems/hardware/pose_check.py); every arm then
    # runs its own copy of the object layer on its checked pose (K A2). Off
    # by default.
    pose_check: bool = False
    # Its thresholds (m, rad): 0 sizes them from `sensors` and the path
    # (systems/hardware/pose_check.py ``pose_thresholds``, docs/identification.md).
    pose_max_distance: float = 0.0
    pose_max_angle: float = 0.0
    # The measurement is used again once it has agreed for this long (s).
    pose_hold_off: float = 0.05
    # Each Kawasaki arm checks its wrist sensor against its own dynamics by a
    # momentum observer (systems/hardware/momentum_observer.py) and reports a
    # drift of the reading (no fallback). Off by default.
    bias_check: bool = False
    # The observer's gain K_I (1/s), the threshold in filtered noise sigmas
    # (of `sensors.wrench_noise_std`, at least the model floor of the task
    # space), and the tare window [start, end) (s).
    bias_observer_gain: float = 50.0
    bias_sigmas: float = 8.0
    bias_tare: list[float] = dc.field(default_factory=lambda: [0.2, 0.5])


@dc.dataclass
class FaultsConfig:
    # Faults injected into the hardware layer (diagrams/station/faults.py): every
    # controller sees them; the log keeps the true signals beside the
    # measured ones. Random parts (spike times and signs, jitter delays) are
    # seeded from sensors.random_seed.
    inject: list[FaultRecord] = dc.field(default_factory=list)
    # Detection and fallback of the Kawasaki controllers.
    detection: FaultDetectionConfig = dc.field(default_factory=FaultDetectionConfig)
