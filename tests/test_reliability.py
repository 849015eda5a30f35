"""Reliability (issue 6): noisy and biased sensors, robust adaptation, model
mismatch, torque saturation, and runs that repeat bit for bit.

The closed-loop cases run once per module, through the command line, two at
a time (this machine has two cores): the 60 s noisy run on one, the others
in turn on the other. Several tests read each run. Numbers in the comments
are those measured (README, "Reliability").
"""

import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from coopmanip.diagrams.config.scenario import per_arm, stacked_per_arm
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run, simulate
from coopmanip.diagrams.station.hardware import noise_seed, saturation_report
from coopmanip.systems.common.grasp import grasp_pseudo_inverse
from coopmanip.systems.common.object_model import STANDARD_GRAVITY
from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.hardware.coulomb_friction import CoulombJointFriction, coulomb_torque
from coopmanip.systems.hardware.encoder import QuantizedEncoder, quantize
from coopmanip.systems.kawasaki.robust_adaptation import (
    RobustAdaptation,
    project_box,
    sigma_modification_rate,
)

ROOT = Path(__file__).resolve().parents[1]
NO_REPLAY = "visualization: {record: false}"

# name: (named scenario, extra scenario text, duration or None for the file's)
RUNS = {
    "noise": ("reliability_noise", "", None),
    "robust": ("reliability_robust", "", None),
    "friction": ("reliability_friction", "", 6.0),
    "heavier": ("reliability_mass_mismatch", "", 6.0),
    "lighter": ("reliability_mass_mismatch", "object: {mass: 0.025}", 6.0),
    "heavy": ("reliability_heavy", "", 6.0),
    "saturation": ("reliability_saturation", "", None),
    # reliability_noise's first 6 s with sigma-modification; its inertia
    # gain 1000 (the README's 100, ten times) makes the leakage's time
    # constant 1 / (Gamma_o,I sigma_I) = 1 s, so a short run settles.
    "sigma": ("reliability_noise", ("controller: {kawasaki: {robust: {type: sigma_modification, "
               "object_sigma_gain: [0.3, 1000]}}}"), 6.0),
}


def _coop_simulate(out, name, text, duration, progress):
    """`coop simulate` of one run as a subprocess, its progress lines shown."""
    args = [sys.executable, "-m", "coopmanip.diagrams.cli.main", "simulate", "--scenario", name,
            "--scenario-text", "{" + ", ".join(t for t in (text, NO_REPLAY) if t) + "}", "--out", str(out),
            "--no-figures"]  # the tests read the log and the summary
    if duration is not None:
        args += ["--duration", str(duration)]
    progress.line(f"coop simulate --scenario {name} {text} ({duration or 'its duration'} s)")
    start = time.perf_counter()
    process = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stderr = []
    for line in process.stderr:  # stdout is two lines: no deadlock reading stderr first
        stderr.append(line)
        progress.write(line)
    stdout = process.stdout.read()
    process.wait(timeout=60)
    progress.line(f"done in {time.perf_counter() - start:.0f} s (exit {process.returncode})")
    return SimpleNamespace(returncode=process.returncode, stdout=stdout, stderr="".join(stderr))


@pytest.fixture(scope="module")
def runs(tmp_path_factory, progress_stream):
    """{name: (summary, log)} of every run in RUNS."""
    root = tmp_path_factory.mktemp("reliability")
    # The 60 s run alone on one core, the rest in turn on the other.
    with ThreadPoolExecutor(max_workers=2) as pool:
        long = pool.submit(_coop_simulate, root / "noise", *RUNS["noise"], progress_stream("reliability noise"))
        rest = pool.submit(lambda: {name: _coop_simulate(root / name, *spec, progress_stream(f"reliability {name}"))
                                    for name, spec in RUNS.items() if name != "noise"})
        results = {"noise": long.result(), **rest.result()}
    loaded = FinishedRuns()
    for name, result in results.items():
        if result.returncode != 0:
            dict.__setitem__(loaded, name, f"exit {result.returncode}: {result.stderr[-2000:]}")
            continue
        summary = json.loads((root / name / "summary.json").read_text())
        with np.load(root / name / "log.npz") as data:
            log = {key: data[key] for key in data.files}
        loaded[name] = summary, log
    return loaded


class FinishedRuns(dict):
    """{name: (summary, log)}; a run that did not finish fails the tests
    that read it, and only those."""

    def __getitem__(self, name):
        value = super().__getitem__(name)
        if isinstance(value, str):
            pytest.fail(f"coop simulate of the '{name}' run failed, {value}")
        return value


def sample(log, key, t):
    """The sample of ``key`` at the first log time >= t."""
    return log[key][min(np.searchsorted(log["time"], t - 1e-9), len(log["time"]) - 1)]


def bias_wrench(scenario):
    """W b and the internal part |(I - W+ W) b| of the wrench biases, at the
    start pose (the circle does not turn the block)."""
    b = stacked_per_arm(scenario.sensors.wrench_bias, scenario.arm_names(), 3)
    W = PLANAR.grasp_matrix([np.asarray(a.grasp.position) for a in scenario.arms])
    return W @ b, float(np.linalg.norm(b - grasp_pseudo_inverse(W) @ (W @ b)))


# --- noise and bias, 60 s -----------------------------------------------------------


@pytest.mark.slow
def test_noisy_biased_sensors_keep_tracking_and_the_grasp_bounded(runs):
    summary, log = runs["noise"]
    assert summary["complete"] and summary["duration_s"] == 60.0
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert len(errors) == 20
    # After the third revolution every one is 0.11 mm RMS (measured
    # 0.109-0.112 mm; 6 um without the sensors' faults), never growing.
    assert max(errors[3:]) < 0.15e-3
    assert max(errors[10:]) < 1.05 * max(errors[3:10])
    t = log["time"]
    e = np.linalg.norm(log["object.position_desired"][:, :2] - log["object.state_estimated"][:, :2], axis=1)
    assert e[t > 9.0].max() < 0.3e-3  # measured 0.17 mm
    assert summary["max_grasp_violation_m"] < 5e-6  # measured 2.1 um
    internal = summary["internal_force_rms_per_cycle_N"]
    assert max(internal[3:]) < 0.25  # measured 0.18-0.22 N
    # Estimates and force integrals stay bounded.
    sigma_o = log["object.reference_model.parameter_estimate"]
    assert 0.0 <= sigma_o[:, 0].min() and sigma_o[:, 0].max() < 0.06
    for arm in ("arm_a", "arm_b"):
        assert np.abs(log[f"{arm}.controller.parameter_estimate"]).max() < 0.03  # measured 0.017
        assert np.abs(log[f"{arm}.controller.force_integral"]).max() < 0.2  # measured 0.14


@pytest.mark.slow
def test_wrench_bias_shifts_the_estimates_and_the_pose_as_predicted(runs):
    """A biased sensor makes each arm deliver F_i^d - b_i, so the block feels
    -W b: the mass estimate absorbs the vertical part (m^ = m + (W b)_z / g),
    the object reference model's K_o s_o holds the horizontal part at a pose
    offset e_x = (W b)_x / (K_o,x rho), and the arms squeeze the block with
    the internal part of b."""
    summary, log = runs["noise"]
    scenario = load_scenario(name="reliability_noise")
    Wb, internal_bias = bias_wrench(scenario)
    k = scenario.controller.kawasaki
    m_predicted = scenario.object.mass + Wb[1] / STANDARD_GRAVITY  # 57.1 g for 50 g
    assert summary["object_mass_estimate_kg"] == pytest.approx(m_predicted, rel=0.01)
    t = log["time"]
    late = t > 30.0
    e_x = (log["object.position_desired"][:, 0] - log["object.state_estimated"][:, 0])[late]
    assert e_x.mean() == pytest.approx(Wb[0] / (k.object_gain[0] * k.rho), rel=0.1)  # 0.1 mm
    F_int = np.linalg.norm(log["object.wrench_internal"][late], axis=1)
    assert F_int.mean() > 0.9 * internal_bias  # 0.05 N of the bias, plus noise


@pytest.mark.slow
def test_without_the_robust_option_noise_drives_the_inertia_estimate_up(runs):
    """The circle never turns the block, so nothing excites I; the noise on
    the measured object velocity enters both r''_or and s_o, and Y_o^T s_o
    then has a mean that integrates into a steady drift (measured
    0.63e-6 kg m^2/s, five times the true 7.5e-6 by 60 s). The bias alone
    does not do it (README)."""
    _, log = runs["noise"]
    I_true = load_scenario(name="reliability_noise").object.inertia_tensor()[1, 1]
    key = "object.reference_model.parameter_estimate"
    I_20, I_40, I_60 = (sample(log, key, t)[1] for t in (20.0, 40.0, 60.0))
    assert I_60 > 4 * I_true
    assert I_40 - I_20 > 0.8 * (I_60 - I_40) > 0  # steady, not settling


@pytest.mark.slow
def test_sigma_modification_bounds_the_inertia_estimate_where_it_predicts(runs):
    """sigma-modification adds the leak -Gamma sigma_gain (I^ - I^(0)) to the
    noise's steady push on I^ (the paper's law's drift rate r, measured on
    the same noise): the estimate settles at I* = r / (Gamma_o,I sigma_I)
    instead of growing without end."""
    _, noisy = runs["noise"]
    summary, log = runs["sigma"]
    scenario = load_scenario(name="reliability_noise")
    key = "object.reference_model.parameter_estimate"
    Gamma_I = scenario.controller.kawasaki.object_adaptation_gain[1]
    rate = (sample(noisy, key, 6.0)[1] - sample(noisy, key, 3.0)[1]) / 3.0  # measured 0.68e-6 kg m^2/s
    assert rate > 0.5e-6
    I_star = rate / (Gamma_I * 1000.0)
    t = log["time"]
    I = log[key][:, 1]
    late = t > 3.0  # three time constants
    # Settled within the noise: mean 6.6e-7 against 6.8e-7 predicted,
    # 5.9-7.4e-7 from 3 s to 6 s, where the paper's law has reached 4.2e-6.
    assert I[late].mean() == pytest.approx(I_star, rel=0.25)
    assert I[late].max() < 1.5 * I_star
    assert I[late].max() < 0.25 * sample(noisy, key, 6.0)[1]
    # The mass leak (0.3) biases m^ low by 1 / (1 + sigma_m K_o / g^2), 0.9 %
    # once settled; at 6 s it is still rising, 0.7 % under the paper's.
    m_ratio = sample(log, key, 6.0)[0] / sample(noisy, key, 6.0)[0]
    assert 0.985 < m_ratio < 1.0
    # Tracking is the paper law's (1.18 and 0.64 mm in the first two
    # revolutions).
    np.testing.assert_allclose(summary["object_position_error_rms_per_cycle_m"],
                               runs["noise"][0]["object_position_error_rms_per_cycle_m"][:2], rtol=0.03)
    assert summary["max_grasp_violation_m"] < 5e-6


@pytest.mark.slow
def test_projection_keeps_the_estimates_in_their_box(runs):
    summary, log = runs["robust"]
    _, noisy = runs["noise"]
    scenario = load_scenario(name="reliability_robust")
    r = scenario.controller.kawasaki.robust
    key = "object.reference_model.parameter_estimate"
    sigma_o = log[key]
    assert np.all(sigma_o >= np.asarray(r.object_lower)) and np.all(sigma_o <= np.asarray(r.object_upper))
    # The inertia estimate reaches the box's upper face and stays on it (the
    # noise keeps pulling it off, by less than a per cent), where the
    # paper's law has gone past it.
    t = log["time"]
    upper = r.object_upper[1]
    assert np.mean(sigma_o[t > 25.0, 1] == upper) > 0.1  # measured 0.22
    assert sigma_o[t > 25.0, 1].min() > 0.99 * upper
    assert sample(noisy, key, 30.0)[1] > 1.2 * upper
    for arm in ("arm_a", "arm_b"):
        assert np.abs(log[f"{arm}.controller.parameter_estimate"]).max() <= r.arm_bound
    # Inside the box the projection changes nothing: the two runs agree bit
    # for bit until it first acts. It acts first on the inertia estimate,
    # which under the paper's law dips below zero in the first milliseconds
    # (nothing excites it), where the box holds it at zero.
    paper = noisy[key][: len(sigma_o)]
    first = int(np.argmax(np.any(sigma_o != paper, axis=1)))
    assert first > 0 and np.array_equal(sigma_o[:first], paper[:first])
    assert t[first] < 0.05
    assert paper[t < 0.1, 1].min() < 0.0 <= sigma_o[:, 1].min()
    # Tracking is unchanged.
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert max(errors[3:]) < 0.15e-3
    assert summary["max_grasp_violation_m"] < 5e-6


# --- model mismatch ---------------------------------------------------------------


@pytest.mark.slow
def test_unmodelled_coulomb_friction(runs):
    summary, log = runs["friction"]
    errors = summary["object_position_error_rms_per_cycle_m"]
    # Revolutions 1 and 2: 1.03 and 0.545 mm, as without friction (1.03,
    # 0.546): the arms' force and position loops take the 0.01-0.02 N m.
    assert errors[1] < 0.6 * errors[0]
    assert errors[1] < 0.7e-3
    assert summary["max_grasp_violation_m"] < 5e-6  # measured 1.5 um
    # The arms' Coulomb estimates (the last 3 of 17) grow positive: the
    # regressor's sign(v) columns take up some of the friction.
    for arm in ("arm_a", "arm_b"):
        coulomb = log[f"{arm}.controller.parameter_estimate"][-1, -3:]
        assert coulomb.sum() > 0


@pytest.mark.slow
@pytest.mark.parametrize("case, mass", [("heavier", 0.075), ("lighter", 0.025)])
def test_object_mass_50_percent_off_the_initial_estimate(runs, case, mass):
    summary, log = runs[case]
    sigma_o = log["object.reference_model.parameter_estimate"]
    assert sigma_o[0, 0] == pytest.approx(0.05)
    # The estimate closes most of the 25 g gap within two revolutions
    # (measured 72 g and 28 g at 6 s; 74.9 g and 25.0 g at 15 s).
    assert abs(sigma_o[-1, 0] - mass) < 0.2 * abs(0.05 - mass)
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert errors[1] < 0.7 * errors[0]
    assert errors[0] < 0.8e-3  # 0.52 mm: half the error of a zero start
    # The grasp holds; the light block shakes it most (the internal force
    # bursts to ~5 N late in the first revolution: README).
    assert summary["max_grasp_violation_m"] < 0.1e-3


@pytest.mark.slow
def test_a_200_g_object(runs):
    summary, _ = runs["heavy"]
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert errors[0] < 6e-3  # 4.1 mm: the block sags until m^ catches up
    assert errors[1] < 0.65 * errors[0]  # 2.2 mm
    assert summary["object_mass_estimate_kg"] > 0.15  # 179 g at 6 s, 199.7 g at 15 s
    assert summary["max_grasp_violation_m"] < 5e-6


# --- saturation ------------------------------------------------------------------


@pytest.mark.slow
def test_torque_saturation_is_reported(runs):
    summary, log = runs["saturation"]
    report = summary["torque_saturation"]
    assert report["saturated"] is True
    assert report["limits_Nm"] == {"arm_a": [0.4, 0.4, 0.4], "arm_b": [0.4, 0.4, 0.4]}
    # arm_b's second joint carries most of the block's weight; it is clipped
    # in the start-up kick (measured 0.016-0.09 s, commands up to 0.86 N m).
    event = report["events"]["arm_b"]["joint_2"]
    assert 0.0 < event["first_time_s"] < event["last_time_s"] < 0.5
    assert event["max_commanded_Nm"] > 0.4
    # What the plant received never exceeded the limit, what was asked did.
    applied = log["arm_b.actuation_applied"]
    assert np.abs(applied).max() <= 0.4 + 1e-12
    assert np.abs(log["arm_b.actuation"]).max() > 0.4
    # And the run recovered: the same tracking as without limits.
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert errors[1] < 0.7e-3 and summary["max_grasp_violation_m"] < 5e-6


def test_saturation_report_times_and_joints():
    log = {"time": np.arange(5) * 0.1,
           "a.actuation": np.array([[0, 0], [2, 0], [3, 0], [0, -5], [0, 0]], dtype=float)}

    report = saturation_report(log, SimpleNamespace(torque_limits={"a": [1.0, 0.0]}))
    assert report["saturated"]
    assert list(report["events"]["a"]) == ["joint_1"]  # joint 2 has no limit
    event = report["events"]["a"]["joint_1"]
    assert event["first_time_s"] == pytest.approx(0.1) and event["last_time_s"] == pytest.approx(0.2)
    assert event["fraction"] == pytest.approx(0.4) and event["max_commanded_Nm"] == 3.0


# --- the sensor layer ---------------------------------------------------------------


@pytest.fixture(scope="module")
def short_noisy_run():
    scenario = load_scenario(name="reliability_noise", text=["{duration: 0.5, log_period: 0}"])
    return (scenario, *run(scenario))


def test_the_sensor_layer_corrupts_what_the_controllers_read(short_noisy_run):
    scenario, log, summary, _ = short_noisy_run
    e = scenario.sensors
    h = scenario.controller.control_period
    t = log["time"]
    skip = t > 0.01
    noise_std = per_arm(e.wrench_noise_std, scenario.arm_names())
    biases = per_arm(e.wrench_bias, scenario.arm_names())
    for arm in scenario.arm_names():
        # Wrench: true + bias + white noise of the given std.
        d = (log[f"measured.{arm}.wrench_measured"] - log[f"{arm}.wrench_measured"])[skip]
        std, bias = noise_std[arm], biases[arm]
        n = len(d)
        assert np.all(np.abs(d.mean(axis=0) - bias) < 4 * std / np.sqrt(n))
        assert d.std(axis=0) == pytest.approx(std, rel=0.1)
        # Encoders: q on the grid of the resolution, within half a step;
        # velocities exact.
        x, x_m = log[f"{arm}.state_estimated"], log[f"measured.{arm}.state_estimated"]
        steps = x_m[:, :3] / e.encoder_resolution
        assert np.allclose(steps, np.round(steps), atol=1e-6)
        assert np.abs(x_m[:, :3] - x[:, :3]).max() <= e.encoder_resolution / 2 + 1e-12
        assert np.array_equal(x_m[:, 3:], x[:, 3:])
    # Object: the state of `delay` earlier, with white noise on the pose only.
    lag = round(e.object_pose_delay / h)
    x, x_m = log["object.state_estimated"], log["measured.object.state_estimated"]
    assert lag == 2
    np.testing.assert_allclose(x_m[lag:, 3:], x[:-lag, 3:], rtol=0, atol=1e-12)
    pose_noise = (x_m[lag:, :3] - x[:-lag, :3])[skip[lag:]]
    assert pose_noise.std(axis=0) == pytest.approx(e.object_pose_noise_std, rel=0.1)
    # Before the first delayed sample arrives the object reads its start.
    np.testing.assert_array_equal(x_m[:lag, :3], np.tile(scenario.object.initial_pose, (lag, 1)))
    # The analysis keeps to the truth: the grasp holds to micrometres.
    assert summary["max_grasp_violation_m"] < 5e-6


def test_the_spatial_object_pose_sensor_is_noisy_on_the_pose_and_late_by_its_delay():
    # The same layer in 3-D, sized by the task space: noise on the six pose
    # entries (position and roll-pitch-yaw), none on the twist, two periods late.
    std = [1e-4, 2e-4, 3e-4, 1e-3, 2e-3, 3e-3]
    scenario = load_scenario(name="spatial_kawasaki", text=[
        "{duration: 0.3, log_period: 0, visualization: {record: false}}",
        f"{{sensors: {{object_pose_noise_std: {std}, object_pose_delay: 0.002}}}}"])
    log, _, _ = run(scenario)
    x, x_m = log["object.state_estimated"], log["measured.object.state_estimated"]
    assert x.shape[1] == 12
    lag = 2
    np.testing.assert_allclose(x_m[lag:, 6:], x[:-lag, 6:], rtol=0, atol=1e-12)
    noise = x_m[lag:, :6] - x[:-lag, :6]
    # 298 samples: a sample std spreads by 1/sqrt(2 N) = 4 %; 15 % is 3.6 of that.
    assert noise.std(axis=0) == pytest.approx(std, rel=0.15)
    np.testing.assert_array_equal(x_m[:lag, :6], np.tile(scenario.object.initial_pose, (lag, 1)))


def test_a_default_scenario_adds_no_sensor_system():
    from coopmanip.diagrams.run.build import MakeCooperativeDiagram

    built = MakeCooperativeDiagram(load_scenario(text="{duration: 0.1}"))
    assert not built.interface.active
    names = [s.get_name() for s in built.diagram.GetSystems()]
    assert not any("noise" in n or "encoder" in n or "torque_limit" in n or "friction" in n for n in names)
    assert not any(k.startswith("measured.") for k in built.loggers)


def test_per_arm_maps_and_noise_seeds():
    assert per_arm({}, ["a", "b"]) == {"a": None, "b": None}
    shared = per_arm({"all": [1, 2, 3]}, ["a", "b"])
    assert {k: v.tolist() for k, v in shared.items()} == {"a": [1, 2, 3], "b": [1, 2, 3]}
    split = per_arm({"a": [1, 2, 3], "all": [4, 5, 6]}, ["a", "b"])
    assert {k: v.tolist() for k, v in split.items()} == {"a": [1, 2, 3], "b": [4, 5, 6]}
    # Every source of every seed its own stream: all different (a chained
    # a != b != c would never compare a with c), and the same every time.
    seeds = [noise_seed(seed, index) for seed in (1, 2, 3) for index in range(4)]
    assert len(set(seeds)) == len(seeds)
    # A fixed function of (seed, index), the same on every machine and numpy
    # version (SeedSequence's output is stable): runs repeat bit for bit.
    assert (noise_seed(1, 0), noise_seed(7, 3)) == (1835504127, 3466196061)


def test_encoder_quantizes_positions_only():
    encoder = QuantizedEncoder(num_joints=2, resolution=0.01)
    context = encoder.CreateDefaultContext()
    encoder.get_input_port().FixValue(context, [0.0149, -0.0251, 0.3, -0.4])
    np.testing.assert_allclose(encoder.get_output_port().Eval(context), [0.01, -0.03, 0.3, -0.4])
    assert quantize(0.005, 0.01) == 0.0  # half a step rounds to even


def test_coulomb_friction_opposes_the_joint_velocity_at_its_indices():
    friction = CoulombJointFriction(arms=[("a", [0, 1], [0.2, 0.1]), ("b", [3, 4], [0.3, 0.0])],
                                    num_velocities=6, velocity_scale=0.01)
    context = friction.CreateDefaultContext()
    friction.GetInputPort("a.state").FixValue(context, [0, 0, 1.0, -0.005])
    friction.GetInputPort("b.state").FixValue(context, [0, 0, -1.0, 1.0])
    tau = friction.get_output_port().Eval(context)
    np.testing.assert_allclose(tau, [-0.2 * np.tanh(100), 0.1 * np.tanh(0.5), 0, 0.3 * np.tanh(100), 0, 0])
    assert coulomb_torque(0.0, 0.2, 0.01) == 0.0


# --- robust adaptation (pure functions) -------------------------------------------


def test_sigma_modification_leaks_towards_the_prior():
    Gamma = np.array([0.01, 0.001])
    rate = sigma_modification_rate(np.zeros(2), np.array([0.1, 1e-3]), np.zeros(2), Gamma, np.array([1.0, 10.0]))
    np.testing.assert_allclose(rate, [-0.01 * 0.1, -0.001 * 10 * 1e-3])
    robust = RobustAdaptation(type="sigma_modification", sigma_0=np.zeros(2), sigma_gain=np.array([1.0, 10.0]))
    # A constant push -Gamma c is balanced where Gamma (c + sigma_gain sigma) = 0:
    # bounded at -c / sigma_gain, where the paper's law grows without end.
    c = np.array([0.5, 0.5])
    sigma_gain = np.array([1.0, 10.0])
    h, steps = 0.01, 20000
    sigma = np.zeros(2)
    for _ in range(steps):
        sigma = robust.step(sigma, -h * Gamma * c, h, Gamma=Gamma)
    # Explicit Euler of sigma' = -lambda (sigma + c / sigma_gain), lambda = Gamma sigma_gain.
    expected = -c / sigma_gain * (1 - (1 - h * Gamma * sigma_gain) ** steps)
    np.testing.assert_allclose(sigma, expected, rtol=1e-9)
    assert np.all(np.abs(sigma) <= c / sigma_gain)
    np.testing.assert_allclose(sigma, -c / sigma_gain, rtol=0.15)  # lambda T = 2 and 2: within 14 %


def test_projection_clips_into_the_box_and_is_the_identity_inside():
    robust = RobustAdaptation(type="projection", lower=np.zeros(2), upper=np.array([1.0, 2.0]))
    assert np.array_equal(robust.step(np.array([0.5, 1.0]), np.array([0.125, -0.25]), 0.1, Gamma=1.0), [0.625, 0.75])
    assert np.array_equal(robust.step(np.array([0.99, 0.01]), np.array([0.1, -0.1]), 0.1, Gamma=1.0), [1.0, 0.0])
    assert np.array_equal(project_box([-1.0, 3.0], [0, 0], [1, 2]), [0.0, 2.0])
    with pytest.raises(ValueError):
        RobustAdaptation(type="projection")


def test_robust_none_is_the_papers_law_bit_for_bit():
    """The default scenario builds no RobustAdaptation, and a run with the
    option set to projection onto a box that is never reached gives the same
    estimates bit for bit."""
    base = load_scenario(text="{duration: 0.3}")
    wide = load_scenario(text="{duration: 0.3, controller: {kawasaki: {robust: {type: projection, "
                              "object_lower: [-10, -10], object_upper: [10, 10], arm_bound: 10}}}}")
    log_a, _, built = run(base)
    assert built.controllers["object.reference_model"]._robust is None
    log_b, _, _ = run(wide)
    for key in ("object.reference_model.parameter_estimate", "arm_a.controller.parameter_estimate"):
        assert np.array_equal(log_a[key], log_b[key])


# --- repeatability ----------------------------------------------------------------


def _summary_without_wall_times(path):
    summary = json.loads(path.read_text())
    for key in ("wall_time_s", "real_time_factor"):
        summary.pop(key)
    return summary


@pytest.mark.slow
def test_same_scenario_and_seed_repeat_bit_for_bit(tmp_path):
    text = ["{duration: 0.3, visualization: {record: false}}"]
    for name in ("first", "second"):
        simulate(load_scenario(name="reliability_noise", text=text), out_dir=tmp_path / name, progress=None,
                 figures=False)
    first = _summary_without_wall_times(tmp_path / "first" / "summary.json")
    assert first == _summary_without_wall_times(tmp_path / "second" / "summary.json")
    with np.load(tmp_path / "first" / "log.npz") as a, np.load(tmp_path / "second" / "log.npz") as b:
        assert a.files == b.files
        for key in a.files:
            assert np.array_equal(a[key], b[key]), key
    # Another seed draws other noise: the check above could fail. The same
    # truth at the start, other measured wrenches from the first period.
    simulate(load_scenario(name="reliability_noise", text=text + ["{sensors: {random_seed: 2}}"]),
             out_dir=tmp_path / "other", progress=None, figures=False)
    assert _summary_without_wall_times(tmp_path / "other" / "summary.json") != first
    with np.load(tmp_path / "first" / "log.npz") as a, np.load(tmp_path / "other" / "log.npz") as b:
        key = "measured.arm_a.wrench_measured"
        assert np.array_equal(a["arm_a.state_estimated"][0], b["arm_a.state_estimated"][0])
        assert not np.any(np.all(a[key][1:] == b[key][1:], axis=1))
