"""What an adaptive arm controller (K 20-29, systems/kawasaki/arm_controller.py)
does when its hardware fails: the wrist-sensor fallback and the anti-windup
rule of a clipped command, and why.

Wrist sensor fallback (``FALLBACKS``). With a monitor
(systems/hardware/sensor_monitor.py) the arm checks its own wrist reading every
tick; while the sensor is faulty (and for the monitor's hold-off after) it
pauses sigma_i^ and eta_i and takes no term of the reading into K 23:

- "sensorless" drops Omega_i dF_i + Psi_i eta_i: the force-sensorless
  reference of K 23;
- "hold_integral" (the default) drops Omega_i dF_i and keeps Psi_i eta_i at
  its paused value;
- "none" detects and reports only.

Why the default keeps Psi_i eta_i: eta_i is the force correction that
balances the arm's model error (sigma_i^ starts at zero, so on the reference
run Psi eta_z ~ -0.11 m/s carries the arm's weight); dropping it steps
r'_ir by that much and u_i by K_i times it, several N m of joint torque at
the paper's gains (tests/test_faults.py measures the kick), and the step back
when the sensor returns kicks again. Paused, not reset: eta_i resumes from
there when the sensor is back. sigma_i^ is paused because the fallback's s_i
is a different error (it carries the internal force the force loop
removed), which K 28 would learn as a parameter error.

A reading that is not a number (a broken bridge, a dropped packet decoded
as NaN) is no reading: on its tick the arm takes the hold_integral terms
("sensorless" keeps its own), and none of its states takes it in: the
filter of dF_i' and eta_i hold their values and sigma_i^ pauses, with or
without a monitor. Kept in the filter, one NaN sample stayed there for good
and came back as a NaN torque the tick the monitor released the sensor.
The monitor itself judges the tick after it afresh
(systems/hardware/sensor_monitor.py).

Bumpless return (``ReturnRamp``). When the fallback ends, the terms it
dropped come back (Omega_i dF_i for "hold_integral", Omega_i dF_i + Psi_i
eta_i for "sensorless"), and taken back at once they step r'_ir by Omega_i
dF_i and u_i by K_i times that: 5 mN m in one tick on the reference
experiment's wrist dropout, fifty times a healthy tick's change. They come
back instead through a blend beta rising from 0 to 1 over the ramp's ticks
(``faults.detection.return_time``) as a smoothstep, its rate beta' in
r''_ir, and the force integral eta_i takes beta dF_i, so that neither r'_ir
nor r''_ir steps at the return (``blended_force_terms``); beta is 0 on every
tick of the fallback (or of a reading that is not a number).

Saturation without windup (back-calculation of the adaptation). With the
arm's own actuator limits, when tau_i is clipped the arm receives
u_a = u_i - w_i, w_i = J^-T (tau_i - sat(tau_i)) the task-space wrench not
delivered. u_a is exactly what K 26 gives for the error s~_i = s_i + K_i^-1 w_i,
so K 28 adapts on s~_i: sigma_i^ does not integrate the part of s_i the
actuator cannot act on (the windup that ran to 1e21 N m). K 24 integrates the
measured force error dF_i as it is: the wrist sensor measures what the
clipped torque delivered, so dF_i already is the error of the delivered
wrench. Taking w_i off it too counted the clip twice: reliability_saturation
(0.4 N m, clipped only in the start-up kick) then drifted off its path and
the guard stopped it at 1.66 s, where with this rule it tracks as the
unlimited run does (largest command 0.86 N m). Pausing both integrators
instead (conditional integration) stops the ones that carry the arm's weight
at the start (sigma_i^ from zero, eta_i holding it): the same run sags into a
stop at 0.05 s (commands 4.1 N m).

Where the Lyapunov argument breaks: with u_a, V' of K 36 becomes
-s^T K s - dF^T Omega dF - s^T w - dsigma^T Y^T K^-1 w (the last from
adapting on s~ rather than s): no sign while clipped, under any rule, since
the plant does not get the law's torque. It holds again on every unclipped
stretch, from the V the clipped one left. If the task needs more than the
limit for good (0.39 N m of arm_b's second joint holds the block; 0.3 N m
cannot), nothing brings V down: the block sags, the arms reach for it
through their singularities (K A1 fails: the smallest singular value of J
falls to 0.006 by 1 s) and the estimates run away there; the divergence
guard (diagrams/run/guard.py) ends such a run on tracking at 0.28 s, with the
estimates at their start-up size.
"""

HOLD_INTEGRAL = "hold_integral"
SENSORLESS = "sensorless"
NO_FALLBACK = "none"
FALLBACKS = (HOLD_INTEGRAL, SENSORLESS, NO_FALLBACK)


class ReturnRamp:
    """The blend beta of the dropped force terms after a fallback, on the
    ramp's progress s (the state): s = 0 while the fallback acts, then rising
    by 1 / ``ticks`` a tick to 1, and beta = s^2 (3 - 2 s), whose rate
    beta' = 6 s (1 - s) / (ticks h) is zero at both ends, so that neither the
    force term nor its rate (in r''_ir) steps (``ticks`` 0: at once, the old
    step)."""

    def __init__(self, ticks, period):
        self.ticks = int(ticks)
        self.period = float(period)
        if self.ticks < 0 or self.period <= 0:
            raise ValueError(f"a return ramp needs ticks >= 0 and a period > 0, not {ticks}, {period}")

    def step(self, previous, force_terms):
        """(s, beta, beta' (1/s)) of this tick from the last tick's progress s
        and whether the force terms act this tick."""
        if not force_terms:
            return 0.0, 0.0, 0.0
        if previous >= 1.0 or self.ticks == 0:
            return 1.0, 1.0, 0.0
        progress = min(1.0, previous + 1.0 / self.ticks)
        beta = progress * progress * (3.0 - 2.0 * progress)
        return progress, beta, 6.0 * progress * (1.0 - progress) / (self.ticks * self.period)


def blended_force_terms(fallback, *, Omega, Psi, dF, dF_rate, eta, beta, beta_rate):
    """(force term, its rate) of K 23 with the terms the fallback drops
    blended in by beta: "hold_integral" Psi eta + beta Omega dF, "sensorless"
    beta (Omega dF + Psi eta), with eta' = beta dF over the ramp (K 24 comes
    back blended too: its rate Psi dF would step otherwise); the rate adds
    beta' times the blended term."""
    if fallback == SENSORLESS:
        term = Omega * dF + Psi * eta
        return beta * term, beta * (Omega * dF_rate + Psi * beta * dF) + beta_rate * term
    return Psi * eta + beta * Omega * dF, Psi * beta * dF + beta * Omega * dF_rate + beta_rate * Omega * dF
