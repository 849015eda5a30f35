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


# The wrist sensor's full scale and largest sample-to-sample change per task
# space (faults.detection). Planar: (force, force, moment). Spatial, (f, n): a
# UR5-class 6-axis F/T sensor (ATI Mini45 class: 290 N, 10 N m), 200 N x 3
# and 20 N m x 3. Each UR5 of spatial_kawasaki carries half the 2 kg box,
# about 10 N; the largest readings of a healthy 2 s run are 10.5 N and
# 0.62 N m, of a weak shoulder motor (50 %) 11.8 N and 0.85 N m: far inside
# the range, which a saturated bridge still leaves. The spatial rate limit,
# 20 N and 2 N m per sample, is above the real steps of a stiff weld: the
# grasp's first load (7.8 N in the first period), a shoulder losing half its
# torque (11.3 N, 1.07 N m in one 1 ms period, on both arms); a healthy
# run's largest after the first load is 0.003 N. A dropout's step (10 N) is
# then seen by the frozen check, frozen_time later.
PLANAR_FULL_SCALE = (20.0, 20.0, 2.0)
PLANAR_MAX_JUMP = (1.0, 1.0, 1.0)
SPATIAL_FULL_SCALE = (200.0, 200.0, 200.0, 20.0, 20.0, 20.0)
SPATIAL_MAX_JUMP = (20.0, 20.0, 20.0, 2.0, 2.0, 2.0)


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
    # Range, planar: |F_k| above this (force, force, moment: N, N, N m), the
    # sensor's full scale, is a fault (a saturated or broken bridge); one
    # number per wrench entry or one for all. The reference runs stay below
    # 0.5 N; a real overload (a motor failing, 20 N) is no sensor fault, and
    # a range at a few newtons would lock the arm in its fallback, which
    # cannot bring the force down without the sensor.
    max_wrench: list[float] = dc.field(default_factory=lambda: list(PLANAR_FULL_SCALE))
    # Rate, planar: a change between two samples above this (N, N, N m) is
    # a fault (the reference run's largest is 0.24 N, at the grasp's first
    # load; reliability_noise's 0.42 N and 0.34 N m, real: its tracker's
    # pose noise through K_i rho W^T e_o).
    max_jump: list[float] = dc.field(default_factory=lambda: list(PLANAR_MAX_JUMP))
    # Range and rate, spatial ((f, n) in 3-D: N x 3, N m x 3), read instead
    # of the two above when task_space is spatial (SPATIAL_FULL_SCALE).
    spatial_max_wrench: list[float] = dc.field(default_factory=lambda: list(SPATIAL_FULL_SCALE))
    spatial_max_jump: list[float] = dc.field(default_factory=lambda: list(SPATIAL_MAX_JUMP))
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


@dc.dataclass
class FaultsConfig:
    # Faults injected into the hardware layer (diagrams/station/faults.py): every
    # controller sees them; the log keeps the true signals beside the
    # measured ones. Random parts (spike times and signs, jitter delays) are
    # seeded from sensors.random_seed.
    inject: list[FaultRecord] = dc.field(default_factory=list)
    # Detection and fallback of the Kawasaki controllers.
    detection: FaultDetectionConfig = dc.field(default_factory=FaultDetectionConfig)
