"""The hardware between the ideal station and the controllers.

The station (``diagrams/station/station.py``) is ideal: its outputs are the plant's
exact states and wrist wrenches, its inputs the torques the plant applies.
Real hardware is not, and this layer puts the difference between the station
and *every* controller, so all of them see the same corrupted signals:

- wrist wrench: F_i + b_i + w_i, a constant bias b_i and white Gaussian noise
  w_i (one sample per control period);
- joint encoders: q quantized to the encoder resolution (velocities exact);
- object state: white Gaussian noise on the pose (x, z, theta), then a delay
  of a whole number of control periods (pose and velocity);
- actuators: every joint torque saturated at its limit;
- injected faults (``faults.inject``, diagrams/station/faults.py): a FaultInjector
  after the wrist sensor, the encoder or the object-state chain, or between
  the saturation and the plant for an actuator;
- unmodelled plant effects: joint Coulomb friction into the plant's
  ``applied_generalized_force`` (``systems/hardware/coulomb_friction.py``).

Everything but the encoder and the friction is one of Drake's own C++ systems
(``RandomSource``, ``Gain``/``MatrixGain``, ``ConstantVectorSource``,
``Adder``, ``DiscreteTimeDelay``, ``Saturation``), so the 2 kHz loop pays little;
with the scenario's ``sensors``, ``actuators`` and ``plant_friction`` empty
nothing is added and the controllers are wired to the station itself.

Noise is seeded: every ``RandomSource`` gets its own generator, seeded from
``sensors.random_seed`` and the source's index (``seed_noise``), so a run
repeats bit for bit whatever else the process has built before.
"""

import dataclasses as dc

import numpy as np
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    DiscreteTimeDelay,
    Gain,
    MatrixGain,
    PassThrough,
    RandomSource,
    Saturation,
)

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import per_arm, task_space_of
from coopmanip.diagrams.station.faults import AddFaults, faults_on
from coopmanip.diagrams.station.station import OBJECT_NAME
from coopmanip.systems.hardware.coulomb_friction import CoulombJointFriction
from coopmanip.systems.hardware.encoder import QuantizedEncoder

# Prefix of the log keys of what the controllers read ("measured.{port}").
MEASURED_PREFIX = "measured."
# Log key suffix of the torque the plant receives after saturation.
APPLIED_SUFFIX = ".actuation_applied"


def noise_seed(random_seed, index):
    """The seed of noise source ``index``: a fixed function of the scenario's
    seed (numpy's SeedSequence, stable across numpy versions)."""
    return int(np.random.SeedSequence([int(random_seed), int(index)]).generate_state(1)[0])


@dc.dataclass
class StationInterface:
    """What the controllers are wired to: the station's ports, replaced by the
    corrupted outputs and the limited inputs of this layer where it has them.

    It answers ``GetOutputPort(name)`` and ``GetInputPort(name)`` like the
    station, so the controllers' wiring code does not change.
    """

    station: object
    outputs: dict = dc.field(default_factory=dict)
    inputs: dict = dc.field(default_factory=dict)
    # {log key: output port}: the measured signals and the applied torques.
    signals: dict = dc.field(default_factory=dict)
    # The RandomSources, in the order of their seeds.
    noise_sources: list = dc.field(default_factory=list)
    random_seed: int = 0
    # {arm: torque limits per joint (0: none)} where limits are set.
    torque_limits: dict = dc.field(default_factory=dict)

    def GetOutputPort(self, name):
        port = self.outputs.get(name)
        return port if port is not None else self.station.GetOutputPort(name)

    def GetInputPort(self, name):
        port = self.inputs.get(name)
        return port if port is not None else self.station.GetInputPort(name)

    @property
    def active(self):
        return bool(self.outputs or self.inputs)

    def seed_noise(self, root_context):
        """Seeds every noise source in ``root_context`` (before Initialize)."""
        for i, source in enumerate(self.noise_sources):
            source.SetRandomContext(source.GetMyMutableContextFromRoot(root_context),
                                    RandomGenerator(noise_seed(self.random_seed, i)))


def _white_noise(builder, interface, name, std, period):
    """RandomSource (unit Gaussian) -> Gain(std); returns the noise port."""
    source = builder.AddNamedSystem(
        f"{name}.noise", RandomSource(RandomDistribution.kGaussian, len(std), period))
    interface.noise_sources.append(source)
    gain = builder.AddNamedSystem(f"{name}.noise_std", Gain(np.asarray(std, dtype=float)))
    builder.Connect(source.get_output_port(0), gain.get_input_port())
    return gain.get_output_port()


def _sum(builder, name, ports, size):
    """Adder of ``ports`` (the first one alone is returned as is)."""
    if len(ports) == 1:
        return ports[0]
    adder = builder.AddNamedSystem(name, Adder(len(ports), size))
    for i, port in enumerate(ports):
        builder.Connect(port, adder.get_input_port(i))
    return adder.get_output_port()


def AddSensorLayer(builder, scenario, station, model):
    """Adds the sensor and actuator models between ``station`` and the
    controllers; returns the StationInterface to wire the controllers to.

    Raises:
        ScenarioError: a per-joint list does not match the arms' joints.
    """
    e = scenario.sensors
    h = scenario.controller.control_period
    names = scenario.arm_names()
    plant = model.plant
    interface = StationInterface(station=station, random_seed=e.random_seed)
    noise_std = per_arm(e.wrench_noise_std, names)
    bias = per_arm(e.wrench_bias, names)
    joints = {name: plant.num_velocities(model.arm_instances[name]) for name in names}
    limits = per_arm(scenario.actuators.torque_limit, names)

    for arm in names:
        # Wrist wrench: F_i + b_i + w_i.
        port_name = f"{arm}.wrench_measured"
        terms = [station.GetOutputPort(port_name)]
        if noise_std[arm] is not None and np.any(noise_std[arm] > 0):
            terms.append(_white_noise(builder, interface, f"{arm}.wrench", noise_std[arm], h))
        if bias[arm] is not None and np.any(bias[arm] != 0):
            terms.append(builder.AddNamedSystem(f"{arm}.wrench_bias", ConstantVectorSource(bias[arm]))
                         .get_output_port())
        wrench = station.GetOutputPort(port_name)
        if len(terms) > 1:
            wrench = interface.outputs[port_name] = _sum(builder, f"{arm}.wrench_sensor", terms,
                                                         station.GetOutputPort(port_name).size())
        _add_faults(builder, scenario, interface, wrench, port_name)
        # Encoder: q quantized.
        port_name = f"{arm}.state_estimated"
        state = station.GetOutputPort(port_name)
        if e.encoder_resolution > 0:
            encoder = builder.AddNamedSystem(
                f"{arm}.encoder", QuantizedEncoder(num_joints=joints[arm], resolution=e.encoder_resolution))
            builder.Connect(station.GetOutputPort(port_name), encoder.get_input_port())
            state = interface.outputs[port_name] = encoder.get_output_port()
        _add_faults(builder, scenario, interface, state, port_name, num_joints=joints[arm])
        # Actuators: saturation, then the motor (its faults).
        port_name = f"{arm}.actuation"
        limit = None
        if limits[arm] is not None:
            if len(limits[arm]) != joints[arm]:
                raise ScenarioError(f"actuators.torque_limit.{arm}", limits[arm].tolist(),
                                    f"arm '{arm}' has {joints[arm]} joints")
            limit = np.where(limits[arm] > 0, limits[arm], np.inf)
            if np.all(np.isinf(limit)):
                limit = None
        motor = None
        if faults_on(scenario, port_name):
            motor = builder.AddNamedSystem(f"{arm}.actuation.command", PassThrough(joints[arm]))
            applied, injector = AddFaults(builder, scenario, motor.get_output_port(), port_name,
                                          num_joints=joints[arm])
            builder.Connect(applied, station.GetInputPort(port_name))
            interface.signals[f"fault.{port_name}.active"] = injector.GetOutputPort("active")
            interface.inputs[port_name] = motor.get_input_port()
            interface.signals[f"{arm}{APPLIED_SUFFIX}"] = applied
        if limit is not None:
            saturation = builder.AddNamedSystem(f"{arm}.torque_limit", Saturation(-limit, limit))
            builder.Connect(saturation.get_output_port(),
                            motor.get_input_port() if motor is not None else station.GetInputPort(port_name))
            interface.inputs[port_name] = saturation.get_input_port()
            if motor is None:
                interface.signals[f"{arm}{APPLIED_SUFFIX}"] = saturation.get_output_port()
            interface.torque_limits[arm] = limits[arm].tolist()

    # Object state: pose noise, then delay. The delay's buffer starts at zero,
    # so it carries the change from the initial state x_0 (at rest at the
    # initial pose), which is added back after it: the delayed signal reads
    # x_0 before the first sample has come through, as the object truly is.
    # The noise is added to the pose vector's entries (spatial: position and
    # roll-pitch-yaw, a small-angle rotation noise), not to the twist.
    space = task_space_of(scenario)
    port_name = f"{OBJECT_NAME}.state_estimated"
    size, pose_size = space.object_state_size, space.pose_size
    x_0 = np.concatenate([np.asarray(scenario.object.initial_pose, dtype=float), np.zeros(space.m)])
    delay_steps = round(e.object_pose_delay / h)
    terms = [station.GetOutputPort(port_name)]
    if e.object_pose_noise_std and any(v > 0 for v in e.object_pose_noise_std):
        source = builder.AddNamedSystem(
            f"{OBJECT_NAME}.pose.noise", RandomSource(RandomDistribution.kGaussian, pose_size, h))
        interface.noise_sources.append(source)
        D = np.vstack([np.diag(np.asarray(e.object_pose_noise_std, dtype=float)), np.zeros((space.m, pose_size))])
        gain = builder.AddNamedSystem(f"{OBJECT_NAME}.pose.noise_std", MatrixGain(D))
        builder.Connect(source.get_output_port(0), gain.get_input_port())
        terms.append(gain.get_output_port())
    if delay_steps > 0:
        terms.append(builder.AddNamedSystem(f"{OBJECT_NAME}.pose.offset", ConstantVectorSource(-x_0))
                     .get_output_port())
    if len(terms) > 1 or delay_steps > 0:
        signal = _sum(builder, f"{OBJECT_NAME}.pose_sensor", terms, size)
        if delay_steps > 0:
            delay = builder.AddNamedSystem(f"{OBJECT_NAME}.pose_delay", DiscreteTimeDelay(h, delay_steps, size))
            builder.Connect(signal, delay.get_input_port())
            offset = builder.AddNamedSystem(f"{OBJECT_NAME}.pose.initial", ConstantVectorSource(x_0))
            signal = _sum(builder, f"{OBJECT_NAME}.pose_delayed",
                          [delay.get_output_port(), offset.get_output_port()], size)
        interface.outputs[port_name] = signal
    _add_faults(builder, scenario, interface, interface.GetOutputPort(port_name), port_name)

    for name, port in interface.outputs.items():
        interface.signals[f"{MEASURED_PREFIX}{name}"] = port
    return interface


def _add_faults(builder, scenario, interface, port, port_name, *, num_joints=0):
    """The faults of ``port_name`` after ``port`` (diagrams/station/faults.py): what
    the controllers read from then on, and the log key of when they act."""
    faulty, injector = AddFaults(builder, scenario, port, port_name, num_joints=num_joints)
    if injector is not None:
        interface.outputs[port_name] = faulty
        interface.signals[f"fault.{port_name}.active"] = injector.GetOutputPort("active")


def AddPlantFriction(builder, scenario, station, model):
    """Adds the unmodelled joint Coulomb friction (``plant_friction``) to the
    plant; returns the system, or None when there is none."""
    f = scenario.plant_friction
    names = scenario.arm_names()
    plant = model.plant
    coulomb = per_arm(f.coulomb, names)
    if not any(c is not None and np.any(c > 0) for c in coulomb.values()):
        return None
    everything = np.arange(plant.num_velocities(), dtype=float)
    arms = []
    for name in names:
        indices = plant.GetVelocitiesFromArray(model.arm_instances[name], everything).astype(int)
        friction = coulomb[name] if coulomb[name] is not None else np.zeros(len(indices))
        if len(friction) != len(indices):
            raise ScenarioError(f"plant_friction.coulomb.{name}", friction.tolist(),
                                f"arm '{name}' has {len(indices)} joints")
        arms.append((name, indices, friction))
    friction = builder.AddNamedSystem(
        "plant.coulomb_friction",
        CoulombJointFriction(arms=arms, num_velocities=plant.num_velocities(), velocity_scale=f.velocity_scale),
    )
    for name in names:
        builder.Connect(station.GetOutputPort(f"{name}.state_estimated"),
                        friction.GetInputPort(f"{name}.state"))
    builder.Connect(friction.get_output_port(), station.GetInputPort("applied_generalized_force"))
    return friction


def saturation_report(log, interface):
    """When and where the commanded torque exceeded its limit.

    Returns {"saturated": bool, "limits_Nm": {arm: limits},
    "events": {arm: {"joint_j": {first_time_s, last_time_s, duration_s,
    fraction, max_commanded_Nm, limit_Nm}}}} (only joints that saturated),
    from the logged commands ``{arm}.actuation``.
    """
    t = log["time"]
    dt = np.diff(t, append=t[-1]) if len(t) else t
    events = {}
    for arm, limits in interface.torque_limits.items():
        command = log.get(f"{arm}.actuation")
        if command is None or not len(command):
            continue
        for j, limit in enumerate(limits):
            if limit <= 0:
                continue
            over = np.abs(command[:, j]) > limit
            if not over.any():
                continue
            events.setdefault(arm, {})[f"joint_{j + 1}"] = {
                "first_time_s": float(t[over][0]),
                "last_time_s": float(t[over][-1]),
                "duration_s": float(dt[over].sum()),
                "fraction": float(over.mean()),
                "max_commanded_Nm": float(np.abs(command[:, j]).max()),
                "limit_Nm": float(limit),
            }
    return {"saturated": bool(events), "limits_Nm": dict(interface.torque_limits), "events": events}
