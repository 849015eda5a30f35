"""Writes examples/tutorial.ipynb (the tutorial notebook) from the cells below.

The notebook is kept as this script so its text reviews as Python and its
cells cannot drift apart from the library silently: tests/test_examples.py
checks that the committed notebook matches what this writes, and runs it.

    python examples/make_tutorial.py            # rewrites tutorial.ipynb
"""

import argparse
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

NOTEBOOK = Path(__file__).with_name("tutorial.ipynb")

CELLS = [
    ("md", r"""
# Cooperative manipulation in Drake: a tutorial

Two planar three-joint arms hold one rigid block. This notebook walks through the toolkit:

1. the **scenario** and the **station** (plant, grasp welds, wrist sensors);
2. **Kawasaki, Ramli & Ito's** decentralized adaptive scheme (K 13–29) on the paper's experiment,
   shortened to one revolution of the circle: tracking error and the object mass estimate;
3. **Choi's** dynamic decoupling (C 8–12) and its stability at the start pose (C 9, C 13–23);
4. the **replay** of the run in Meshcat.

Equation numbers "K n" and "C n" are the papers'; docs/kawasaki.md and docs/choi.md give them
with the corrections the project found."""),
    ("code", r"""
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import IFrame, display

from coopmanip.diagrams.analysis.stability import analyze
from coopmanip.diagrams.analysis.stability_report import table
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run, run_built
from coopmanip.diagrams.station.station import MakeStation
from coopmanip.diagrams.station.viewer import StartMeshcat"""),
    ("md", r"""
## 1. The scenario

One dataclass tree says everything a run needs (arms, object, trajectory, controller and its
gains, sensors, guard, visualization). Named scenarios ship with the package; YAML text
overrides any field. Here: the paper's experiment (K §6), 3 s instead of 15 s (one revolution
of the 30 mm circle, 3 s per revolution)."""),
    ("code", r"""
scenario = load_scenario(name="kawasaki_experiment", text="{duration: 3.0}")
print("arms:", scenario.arm_names(), " object mass:", scenario.object.mass, "kg")
print("trajectory:", scenario.trajectory)
print("controller:", scenario.controller.type, scenario.controller.kawasaki.variant,
      " control period:", scenario.controller.control_period, "s")"""),
    ("md", r"""
## 2. The station

`MakeStation(scenario)` returns a `Diagram`: a discrete SAP `MultibodyPlant` with the arms welded
to the world at their bases, the block held by one weld constraint per arm between the wrist
sensor body and the grasp point $p_{oc_i}$, and a wrist force/torque sensor per arm
($F_i = (f_x, f_z, n)$). The initial arm configuration is solved from the object pose so every weld
holds at $t = 0$. Its ports are named `{arm}.{signal}`:"""),
    ("code", r"""
station, model = MakeStation(scenario)
print("inputs: ", [station.get_input_port(i).get_name() for i in range(station.num_input_ports())])
print("outputs:", [station.get_output_port(i).get_name() for i in range(station.num_output_ports())])
for arm, q0 in model.initial_positions.items():
    print(f"{arm}: q(0) = {np.round(q0, 4)} rad")"""),
    ("md", r"""
## 3. Kawasaki et al.: decentralized adaptive coordinated control

**Object reference model** (K 13–16), with $e_o = r_o^d - r_o$:

$$\dot r_{or} = \dot r_o^d + \rho\, e_o, \qquad s_o = \dot r_o - \dot r_{or}, \qquad
F_o^d = Y_o(r_o, \dot r_o, \dot r_{or}, \ddot r_{or})\,\hat\sigma_o - K_o s_o, \qquad
\dot{\hat\sigma}_o = -\Gamma_o Y_o^T s_o,$$

with $\sigma_o = (m, I)$ the object's unknown mass and inertia.

**Force distribution** (K 17–18): $F^d = W^+ F_o^d + (I - W^+ W) f_{int}^d$; the internal part
exerts no net wrench on the object.

**One adaptive controller per arm** (K 20–29), reading only its own joints and wrist sensor:

$$\dot r_{ir} = W_i^T \dot r_o^d + \rho W_i^T e_o + \Omega_i \Delta F_i + \Psi_i \eta_i,
\quad \Delta F_i = F_i^d - F_i,\ \eta_i = \textstyle\int \Delta F_i\,dt \qquad \text{(K 23)}$$

$$u_i = Y_i \hat\sigma_i + F_i^d - K_i s_i, \quad s_i = \dot r_i - \dot r_{ir}, \quad
\dot{\hat\sigma}_i = -\Gamma_i Y_i^T s_i, \quad \tau_i = J_i^T u_i \qquad \text{(K 26–29)}$$

All estimates start at zero. `MakeCooperativeDiagram` adds these systems between the station's
ports (the controller registry picks them from `controller.type`), logs every signal and, given a
Meshcat, a visualizer. The Meshcat server listens on localhost only."""),
    ("code", r"""
meshcat = StartMeshcat()
built = MakeCooperativeDiagram(scenario, meshcat=meshcat)
print("controller systems:", list(built.controllers))
log, summary, built = run_built(scenario, built, meshcat=meshcat, record=True)
(rms_first,) = summary["object_position_error_rms_per_cycle_m"][:1]
print(f"RMS position error, first revolution: {1e3 * rms_first:.4f} mm")
print(f"object mass estimate: {summary['object_mass_estimate_kg']:.5f} kg (true {scenario.object.mass} kg)")
print(f"max grasp violation: {summary['max_grasp_violation_m']:.2e} m")
print(f"real-time factor: {summary['real_time_factor']:.2f}")"""),
    ("md", r"""
### Tracking error and the mass estimate

The position error $\|p_o^d - p_o\|$ along the circle, and the estimate $\hat m$ of K 15. With the
arm parameters unknown too (K §3) the paper's remark applies: the estimates converge to constants
that need not be the true values (parameter redundancy); $\hat m$ rises from zero as gravity and
the motion excite it. `V` is Theorem 1's Lyapunov function (K 35), non-increasing up to the
sampling error."""),
    ("code", r"""
t = log["time"]
error = np.linalg.norm(log["object.position_desired"][:, :2] - log["object.state_estimated"][:, :2], axis=1)
fig, axes = plt.subplots(1, 3, figsize=(14, 3.5))
axes[0].plot(t, 1e3 * error)
axes[0].set(xlabel="t (s)", ylabel="|p_o^d - p_o| (mm)", title="object position error")
axes[1].plot(t, 1e3 * log["object.reference_model.parameter_estimate"][:, 0], label="estimate (K 15)")
axes[1].axhline(1e3 * scenario.object.mass, color="k", ls="--", label="true")
axes[1].set(xlabel="t (s)", ylabel="m (g)", title="object mass estimate")
axes[1].legend()
axes[2].plot(t, log["lyapunov.V"])
axes[2].set(xlabel="t (s)", ylabel="V", title="Lyapunov function (K 35)")
fig.tight_layout()
plt.show()"""),
    ("md", r"""
## 4. The replay

The run was recorded in Meshcat (`StartRecording`/`PublishRecording`), with the desired and
actual object paths and each arm's wrist force drawn over it. `StaticHtml()` is a self-contained
page of the recording; here it is written to `out/` beside the notebook and shown in an IFrame (use the
player's controls to scrub). While the kernel runs, the live server is at the URL printed."""),
    ("code", r"""
replay = Path("out/kawasaki_replay.html")
replay.parent.mkdir(exist_ok=True)
replay.write_text(meshcat.StaticHtml())
print("live Meshcat:", meshcat.web_url())
display(IFrame(src=str(replay), width="100%", height=420))"""),
    ("md", r"""
## 5. Choi: dynamic decoupling of two cooperating arms

With $x = (q_1, q_2, x_0)$ the error from a desired configuration on the constraint manifold
$\alpha(x) = 0$ (C 3–4), Choi's controller is the full-state feedback

$$u = -K_1(x)\,\dot x - K_2(x)\,x + \hat C \qquad \text{(C 8)}$$

and the closed loop is $\ddot x + (P K_1 + R)\,\dot x + P K_2\, x = 0$ (C 9, with $P$, $R$ of the
constrained dynamics C 6–7). The off-diagonal gain blocks are chosen to make the arm-arm blocks
vanish (C 10–11) or arm 1's coupling with the object (C 12).

**Stability at the start pose.** `analyze` (`coopmanip.diagrams.analysis.stability`, what
`coop stability` prints) linearizes the loop at rest on the manifold, $x = N z$:
$\ddot z + D_r \dot z + K_r z = 0$, and compares its eigenvalues with those of Drake's
`Linearize` of the discrete loop (SAP plant with the weld constraints and the controller).
It also tests the sufficient Lyapunov condition of C 13–23: with $K_d$, $K_p$ the diagonals
of $D_r$, $K_r$ and $\lambda_2$ the size of the rest, the loop is certified if
$\lambda_2 < \Lambda_2 = \lambda_d \min(\lambda_p, 1) / (2\lambda_3)$."""),
    ("code", r"""
choi = load_scenario(name="choi_closed")
report = analyze(choi, at="pose")
print(table(report))
(result,) = report["results"]
print(f"verdict: {result['verdict']}, max real part {result['max_real_part']:.4f} 1/s")"""),
    ("code", r"""
analytic = np.asarray(result["eigenvalues_analytic"])
drake = np.asarray(result["eigenvalues_drake"]["slow"])
fig, ax = plt.subplots(figsize=(5, 4))
ax.plot(analytic.real, analytic.imag, "o", mfc="none", label="analytic (reduced loop)")
ax.plot(drake.real, drake.imag, "x", label="Drake: log(z) / h")
ax.axvline(0, color="k", lw=0.5)
ax.set(xlabel="Re (1/s)", ylabel="Im (rad/s)", title="closed-chain modes at the start pose")
ax.legend()
plt.show()"""),
    ("md", r"""
### The Lyapunov condition is only sufficient

The eigenvalues decide stability of the linearized loop; the condition of C 13–23 is a
sufficient one, in these coordinates: it needs the off-diagonal part of the reduced loop
($\lambda_2$, the larger norm of $K_r - K_p$ and $D_r - K_d$) below
$\Lambda_2 = \lambda_d \min(\lambda_p, 1) / (2\lambda_3)$, which is at most $\lambda_d / (2\lambda_3)$
whatever the stiffness. At this pose it is not (the table's `cert` column): the reduced stiffness $K_r$ couples the object's height $z$
into its angle $\theta$ (SI units, where a metre and a radian weigh alike), so the test
certifies nothing here although every mode decays. The split is coordinate dependent."""),
    ("code", r"""
ly = result["lyapunov"]
print("K_r (rows and columns x, z, theta):\n", np.round(result["K_r"], 3))
print(f"lambda_d = {ly['lambda_d']:.4g}, lambda_p = {ly['lambda_p']:.4g}, lambda_3 = {ly['lambda_3']:.4g}")
print(f"lambda_2 = {ly['lambda_2']:.4g} vs Lambda_2 = {ly['Lambda_2']:.4g}: certified {ly['certified']}")"""),
    ("md", r"""
### Carrying the block

A short run of the same scenario (the controller selected by `controller.type: choi`): the arms
carry the block along the reference circle; the grasp welds hold to micrometres."""),
    ("code", r"""
choi_short = load_scenario(name="choi_closed", text="{duration: 1.0, visualization: {record: false}}")
choi_log, choi_summary, _ = run(choi_short)
print(f"final object error: {1e3 * choi_summary['closed_chain_final_object_error_m']:.4f} mm, "
      f"max grasp violation {choi_summary['max_grasp_violation_m']:.2e} m")"""),
    ("md", r"""
## Where next

- `examples/kawasaki_by_hand.py`, `examples/choi_by_hand.py`: the same diagrams wired by hand with
  `DiagramBuilder.Connect`;
- `examples/custom_controller.py`: your own controller through the registry and `simulate()`;
- the command line: `coop simulate`, `coop stability`, `coop sweep`, `coop bench`."""),
]


def make_notebook():
    """The tutorial as an nbformat NotebookNode (no outputs)."""
    cells = [(new_markdown_cell if kind == "md" else new_code_cell)(source.strip("\n")) for kind, source in CELLS]
    notebook = new_notebook(cells=cells, metadata={
        "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
        "language_info": {"name": "python"},
    })
    # Stable cell ids, so regenerating changes nothing when the text does not.
    for i, cell in enumerate(notebook.cells):
        cell["id"] = f"cell-{i:02d}"
    return notebook


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=NOTEBOOK, help="notebook to write")
    args = parser.parse_args()
    nbformat.write(make_notebook(), args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
