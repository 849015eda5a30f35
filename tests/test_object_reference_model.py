"""Contract of ObjectReferenceModel (K 13-16, K 40) against hand computation."""

import numpy as np
import pytest

from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.kawasaki.object_reference_model import ObjectGains, ObjectReferenceModel
from coopmanip.systems.kawasaki.robust_adaptation import PROJECTION, RobustAdaptation
from coopmanip.systems.kawasaki.terms import object_reference_terms

G = 9.81
H = 5e-4
K_O = [5.0, 5.0, 0.05]
GAMMA_O = [0.01, 0.001]


def make_model(**options):
    kwargs = {"period": H, "gains": ObjectGains(rho=100.0, K=K_O, Gamma=GAMMA_O), "initial_estimate": [0.04, 1e-5]}
    return ObjectReferenceModel(**{**kwargs, **options})


def object_reference(r_o, rd_o, r_d, rd_d, rdd_d, sigma, **options):
    """K 13-16 of planar states (the pure function the model wraps)."""
    return object_reference_terms(PLANAR, PLANAR.split_object_state(np.r_[r_o, rd_o]),
                                  PLANAR.split_object_state(np.r_[r_d, rd_d]), np.asarray(rdd_d, dtype=float),
                                  sigma, **options)


def test_gains_check_themselves():
    gains = ObjectGains(rho=100, K=K_O, Gamma=GAMMA_O)
    assert gains.rho == 100.0 and gains.K.tolist() == K_O and not gains.K.flags.writeable
    for bad in ({"rho": 0.0}, {"rho": float("nan")}, {"K": [5.0, -1.0, 0.05]}, {"K": []},
                {"Gamma": [0.01, float("inf")]}, {"K": [[1.0, 2.0, 3.0]]}):
        with pytest.raises(ValueError, match="ObjectGains"):
            ObjectGains(**{"rho": 100.0, "K": K_O, "Gamma": GAMMA_O, **bad})
    with pytest.raises(ValueError, match="K_o must have 3 entries"):
        make_model(gains=ObjectGains(rho=100.0, K=[1.0] * 6, Gamma=GAMMA_O))
    with pytest.raises(ValueError, match="Gamma_o must have 2 entries"):
        make_model(gains=ObjectGains(rho=100.0, K=K_O, Gamma=[0.01] * 7))


def test_the_system_holds_its_gains():
    gains = ObjectGains(rho=100.0, K=K_O, Gamma=GAMMA_O)
    assert make_model(gains=gains).gains() is gains


def fix(system, context, r_d, rd_d, rdd_d, r_o, rd_o):
    system.GetInputPort("desired_state").FixValue(context, np.concatenate([r_d, rd_d]))
    system.GetInputPort("desired_acceleration").FixValue(context, rdd_d)
    system.GetInputPort("object.estimated_state").FixValue(context, np.concatenate([r_o, rd_o]))


def test_ports_and_state():
    system = make_model()
    assert [(system.get_input_port(i).get_name(), system.get_input_port(i).size())
            for i in range(system.num_input_ports())] == [
        ("desired_state", 6), ("desired_acceleration", 3), ("object.estimated_state", 6)]
    assert [(system.get_output_port(i).get_name(), system.get_output_port(i).size())
            for i in range(system.num_output_ports())] == [
        ("wrench_desired", 3), ("residual", 3), ("reference_velocity", 3), ("reference_acceleration", 3),
        ("parameter_estimate", 2)]
    assert system.num_continuous_states() == 0 and system.num_discrete_state_groups() == 1
    timing = system.GetUniquePeriodicDiscreteUpdateAttribute()
    assert (timing.period_sec(), timing.offset_sec()) == (H, 0.0)
    estimate = system.GetOutputPort("parameter_estimate").get_index()
    assert not any(system.HasDirectFeedthrough(i, estimate) for i in range(3))
    # Known parameters (K §5): no update at all.
    assert make_model(adapt=False).GetUniquePeriodicDiscreteUpdateAttribute() is None


def test_outputs_and_one_update_by_hand():
    system = make_model()
    context = system.CreateDefaultContext()
    fix(system, context, r_d=[0.01, 0.12, 0.0], rd_d=[0.1, 0.0, 0.0], rdd_d=[0.0, 1.0, 0.0],
        r_o=[0.0, 0.121, 0.001], rd_o=[0.05, 0.01, 0.0])
    # By hand: e_o = (0.01, -0.001, -0.001); r'_or = r'_d + 100 e_o = (1.1, -0.1, -0.1);
    # s_o = r'_o - r'_or = (-1.05, 0.11, 0.1); r''_or = r''_d + 100 (r'_d - r'_o) = (5, 0, 0).
    s_o = np.array([-1.05, 0.11, 0.1])
    np.testing.assert_allclose(system.GetOutputPort("residual").Eval(context), s_o, atol=1e-12)
    np.testing.assert_allclose(system.GetOutputPort("reference_velocity").Eval(context), [1.1, -0.1, -0.1],
                               atol=1e-12)
    np.testing.assert_allclose(system.GetOutputPort("reference_acceleration").Eval(context), [5.0, 0, 0],
                               atol=1e-12)
    # F_o^d = Y_o sigma^ - K_o s_o with Y_o(5, 0, 0) = [[5, 0], [g, 0], [0, 0]].
    F_expected = np.array([0.04 * 5.0, 0.04 * G, 0.0]) - np.array(K_O) * s_o
    np.testing.assert_allclose(system.GetOutputPort("wrench_desired").Eval(context), F_expected, atol=1e-12)
    # One step of K 15: sigma^ - h Gamma_o Y_o^T s_o, with Y_o^T s_o =
    # (5 (-1.05) + g 0.11, 0) = (-4.1709, 0).
    update = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).CopyToVector()
    np.testing.assert_allclose(update - [0.04, 1e-5], [-H * 0.01 * (-5.25 + G * 0.11), 0.0],
                               rtol=1e-12, atol=1e-20)


def test_a_turning_object():
    """A rotational error and acceleration, so the inertia column acts."""
    system = make_model(initial_estimate=[0.05, 7.5e-6])
    context = system.CreateDefaultContext()
    fix(system, context, r_d=[0.0, 0.12, 0.02], rd_d=[0.0, 0.0, 0.5], rdd_d=[0.0, 0.0, 3.0],
        r_o=[0.0, 0.12, 0.0], rd_o=[0.0, 0.0, 0.2])
    # e_theta = 0.02: r'_or,theta = 0.5 + 2 = 2.5, s_o,theta = 0.2 - 2.5 = -2.3,
    # r''_or,theta = 3 + 100 (0.5 - 0.2) = 33.
    F = system.GetOutputPort("wrench_desired").Eval(context)
    np.testing.assert_allclose(F, [0.0, 0.05 * G, 7.5e-6 * 33.0 + 0.05 * 2.3], rtol=1e-12)
    update = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).CopyToVector()
    # Y_o^T s_o = (g * 0, 33 * (-2.3)): the inertia estimate rises.
    np.testing.assert_allclose(update - [0.05, 7.5e-6], [0.0, H * 0.001 * 33.0 * 2.3], rtol=1e-12, atol=1e-20)


def test_on_target_it_is_newtons_law():
    """With no error and sigma^ = sigma_o, F_o^d = M_o r''_d + g_o: at rest it
    holds the object up, m g, and nothing adapts (s_o = 0)."""
    sigma = np.array([0.05, 7.5e-6])
    a = np.array([0.3, -0.4, 2.0])
    for gravity in [G, 1.62]:
        terms = object_reference(np.zeros(3), np.ones(3), np.zeros(3), np.ones(3), a, sigma, rho=100.0,
                                 K_o=np.array(K_O), gravity=gravity)
        np.testing.assert_allclose(terms.s_o, 0.0, atol=0)
        np.testing.assert_allclose(terms.F_o_desired, PLANAR.object_mass_matrix(sigma) @ a + [0, 0.05 * gravity, 0],
                                   rtol=1e-14)


def test_known_variant_has_no_object_feedback():
    """K 40: F_o^d = Y_o sigma_o, the K_o s_o term gone."""
    terms = object_reference(np.zeros(3), np.ones(3), np.zeros(3), np.zeros(3), np.zeros(3),
                             np.array([0.05, 7.5e-6]), rho=100.0, K_o=np.ones(3), feedback=False)
    assert np.all(terms.s_o != 0)
    np.testing.assert_allclose(terms.F_o_desired, terms.Y_o @ [0.05, 7.5e-6])
    np.testing.assert_allclose(terms.Y_o, PLANAR.object_regressor(0.0, 0.0, terms.rd_or, terms.rdd_or))


def test_the_robust_modification_is_applied_to_the_step():
    inputs = {"r_d": [0.01, 0.12, 0.0], "rd_d": [0.1, 0.0, 0.0], "rdd_d": [0.0, 1.0, 0.0],
                  "r_o": [0.0, 0.121, 0.001], "rd_o": [0.05, 0.01, 0.0]}
    # The paper's step raises m^ (Y_o^T s_o < 0, see the hand computation
    # above); a box whose upper bound is the current estimate clips it back.
    box = RobustAdaptation(type=PROJECTION, sigma_0=np.array([0.04, 1e-5]),
                           sigma_gain=0.0, lower=np.zeros(2), upper=np.array([0.04, 1.0]))
    system = make_model(robust=box)
    context = system.CreateDefaultContext()
    fix(system, context, **inputs)
    update = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).CopyToVector()
    np.testing.assert_allclose(update, [0.04, 1e-5], rtol=0, atol=0)
    plain = make_model()
    plain_context = plain.CreateDefaultContext()
    fix(plain, plain_context, **inputs)
    assert plain.EvalUniquePeriodicDiscreteUpdate(plain_context).get_vector(0)[0] > 0.04


@pytest.mark.parametrize("feedback", [True, False])
def test_outputs_match_the_pure_function(feedback):
    rng = np.random.default_rng(int(feedback))
    system = make_model(feedback=feedback)
    context = system.CreateDefaultContext()
    x = rng.normal(size=(5, 3))
    fix(system, context, *x)
    terms = object_reference(x[3], x[4], x[0], x[1], x[2], np.array([0.04, 1e-5]), rho=100.0,
                             K_o=np.array(K_O), feedback=feedback)
    np.testing.assert_array_equal(system.GetOutputPort("wrench_desired").Eval(context), terms.F_o_desired)


def test_a_changed_input_is_seen_on_the_same_context():
    """The caches (object motion, desired motion, terms) follow each input:
    after any one input changes on a context that has already computed its
    outputs, they equal those of a fresh context (a cache keyed on the
    wrong port would return the old values)."""
    first = {"r_d": [0.01, 0.12, 0.0], "rd_d": [0.1, 0.0, 0.0], "rdd_d": [0.0, 1.0, 0.0],
             "r_o": [0.0, 0.121, 0.001], "rd_o": [0.05, 0.01, 0.0]}
    changes = {"r_d": [0.02, 0.11, 0.01], "rd_d": [0.0, 0.2, 0.1], "rdd_d": [0.5, 0.0, 1.0],
               "r_o": [0.001, 0.12, 0.0], "rd_o": [0.0, 0.03, 0.2]}
    system = make_model()
    outputs = [system.GetOutputPort(name) for name in
               ("wrench_desired", "residual", "reference_velocity", "reference_acceleration")]
    for name, value in changes.items():
        context = system.CreateDefaultContext()
        fix(system, context, **first)
        before = [port.Eval(context).copy() for port in outputs]
        system.EvalUniquePeriodicDiscreteUpdate(context)
        changed = {**first, name: value}
        # Only the changed input's port is set again: FixValue invalidates
        # whatever depends on that port, and only that.
        port_name, entries = {"r_d": ("desired_state", ("r_d", "rd_d")), "rd_d": ("desired_state", ("r_d", "rd_d")),
                              "rdd_d": ("desired_acceleration", ("rdd_d",)),
                              "r_o": ("object.estimated_state", ("r_o", "rd_o")),
                              "rd_o": ("object.estimated_state", ("r_o", "rd_o"))}[name]
        system.GetInputPort(port_name).FixValue(context, np.concatenate([changed[k] for k in entries]))
        fresh = system.CreateDefaultContext()
        fix(system, fresh, **changed)
        # The change matters: some output moves (else the check below is empty).
        assert any(not np.array_equal(port.Eval(fresh), old) for port, old in zip(outputs, before)), name
        for port in outputs:
            np.testing.assert_array_equal(port.Eval(context), port.Eval(fresh), err_msg=f"{name}: {port.get_name()}")
        np.testing.assert_array_equal(system.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).CopyToVector(),
                                      system.EvalUniquePeriodicDiscreteUpdate(fresh).get_vector(0).CopyToVector())
