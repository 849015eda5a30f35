"""The scenario's injected faults (``faults.inject``) as FaultInjector systems
in the hardware layer.

Every ``FaultRecord`` names a signal of one arm (its wrist wrench, its
encoders, its actuators) or the object-state measurement, and becomes one
``systems.fault_injector.Fault`` (in control ticks) of the FaultInjector
placed on that signal in ``diagrams/station/hardware.py``, so every controller reads
the faulty signal. The sizes follow the port: a wrench fault's ``size`` has
one entry per wrench entry (or one for all), a joint fault picks entries of
an arm of any number of joints. What is random (spike ticks and signs,
jitter delays) is drawn here, once, from ``sensors.random_seed`` and the
record's index, so a scenario repeats bit for bit.
"""

import numpy as np

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.station.station import OBJECT_NAME
from coopmanip.systems.hardware.fault_injector import (
    DELAY,
    HOLD,
    OFFSET,
    RAMP,
    SCALE,
    ZERO,
    Fault,
    FaultInjector,
)

# Mixed into the seed so that fault draws never repeat a noise source's.
_FAULT_STREAM = 0xFA17


def fault_rng(random_seed, index):
    """The generator of record ``index``'s random draws."""
    return np.random.default_rng(np.random.SeedSequence([int(random_seed), _FAULT_STREAM, int(index)]))


def port_of(record):
    """The station port (``{arm}.wrench_measured``, ...) a record acts on."""
    return {
        "wrench": f"{record.arm}.wrench_measured",
        "encoder": f"{record.arm}.state_estimated",
        "actuator": f"{record.arm}.actuation",
        "object_pose": f"{OBJECT_NAME}.state_estimated",
    }[record.signal]


def _sized(field, size, n):
    """``size`` as n entries: one number for all, or one per entry."""
    size = np.asarray(size, dtype=float)
    if size.shape == (1,):
        return np.full(n, size[0])
    if size.shape != (n,):
        raise ScenarioError(field, size.tolist(), f"must have 1 or {n} entries (the signal has {n})")
    return size


def _joint_mask(field, joint, num_joints, size):
    """Entries of a ``size``-vector whose first ``num_joints`` are the joint
    positions (encoders) or torques (actuators)."""
    if joint > num_joints:
        raise ScenarioError(field, joint, f"the arm has {num_joints} joints")
    mask = np.zeros(size, dtype=bool)
    if joint == 0:
        mask[:num_joints] = True
    else:
        mask[joint - 1] = True
    return mask


def make_fault(record, index, *, size, num_joints, period, random_seed):
    """The Fault of one FaultRecord on a signal of ``size`` entries.

    Raises:
        ScenarioError: the record's size or joint does not fit the signal.
    """
    field = f"faults.inject[{index}]"
    h = period
    start = round(record.start / h)
    end = start + max(1, round(record.duration / h))
    rng = fault_rng(random_seed, index)
    every = (True,) * size
    kind = record.kind
    if kind in ("dropout", "stuck") and record.signal == "wrench":
        return Fault(ZERO if kind == "dropout" else HOLD, start, end, every)
    if kind == "dropout":  # object_pose: no new sample
        return Fault(HOLD, start, end, every)
    if kind == "spike":
        value = _sized(f"{field}.size", record.size, size)
        ticks = np.sort(rng.choice(np.arange(start, end), size=record.count, replace=False))
        signs = rng.choice([-1.0, 1.0], size=record.count)
        return Fault(OFFSET, start, end, tuple(value != 0), tuple(value), tuple(int(k) for k in ticks),
                     tuple(float(s) for s in signs))
    if kind == "drift":
        value = _sized(f"{field}.size", record.size, size)
        return Fault(RAMP, start, end, tuple(value != 0), tuple(value))
    if kind == "jitter":
        most = round(record.size[0] / h)
        delays = rng.integers(0, most + 1, size=end - start)
        return Fault(DELAY, start, end, every, delays=tuple(int(d) for d in delays))
    mask = _joint_mask(f"{field}.joint", record.joint, num_joints, size)
    if kind == "glitch":
        value = np.where(mask, float(record.size[0]), 0.0)
        return Fault(OFFSET, start, start + 1, tuple(mask), tuple(value))
    factor = 0.0 if kind == "dead" else float(record.size[0])
    return Fault(SCALE, start, end, tuple(mask), tuple(np.where(mask, factor, 1.0)))


def faults_on(scenario, port_name):
    """[(index, record)] of the injected faults acting on ``port_name``."""
    return [(i, r) for i, r in enumerate(scenario.faults.inject) if port_of(r) == port_name]


def AddFaults(builder, scenario, port, port_name, *, num_joints=0):
    """Puts the faults of ``port_name`` after ``port`` (an output port);
    returns (faulty output port, FaultInjector), or (port, None) when none
    act on it."""
    records = faults_on(scenario, port_name)
    if not records:
        return port, None
    size = port.size()
    faults = [make_fault(r, i, size=size, num_joints=num_joints, period=scenario.controller.control_period,
                         random_seed=scenario.sensors.random_seed) for i, r in records]
    injector = builder.AddNamedSystem(
        f"{port_name}.fault", FaultInjector(size=size, period=scenario.controller.control_period, faults=faults))
    builder.Connect(port, injector.get_input_port())
    return injector.GetOutputPort("y"), injector
