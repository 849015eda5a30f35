"""``coop stability``: Choi's stability analysis printed and written.

Runs ``diagrams.analysis.stability.analyze`` (C 9-23, docs/choi.md: decoupling
residuals, eigenvalues on the constraint manifold against Drake's
linearization, the Lyapunov condition, a verdict, and a redundant arm's
self-motion modes labelled) at one pose, along the desired path or over a
grid of object poses; prints a table and writes ``stability.json`` and
``stability.png`` atomically (``diagrams.results.write_results``).
"""

import math

import numpy as np

from coopmanip.diagrams.results.writer import write_results

DEFAULT_SCENARIO = "choi_closed"


def jsonable(value):
    """``value`` with numpy arrays, complex numbers (as [re, im]) and
    numpy scalars made JSON types; non-finite floats become None."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (complex, np.complexfloating)):
        return [jsonable(float(value.real)), jsonable(float(value.imag))]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def table(report):
    """The printed table: one line per configuration (grids: the summary)."""
    lines = []
    if report["at"] == "grid":
        for chain, s in report["summary"].items():
            lines.append(f"{chain}: {s['reachable']}/{s['poses']} poses reachable; verdicts {s.get('verdicts')}; "
                         f"certified {s.get('certified')}; max real part in "
                         f"{_fmt_range(s.get('max_real_part_range'))}")
        lines.append(f"(analysis took {report['elapsed_s']:.2f} s)")
        return "\n".join(lines)
    pose_head = " ".join(f"{n:>7}" for n in report["pose_names"])
    head = (f"{'chain':6} {pose_head}  {'max Re (C)':>10} {'max Re (D)':>10} "
            f"{'rel.err':>8} {'resid':>8} {'abs.res':>8} {'lam_2':>8} {'Lam_2':>8} {'cert':>5}  verdict")
    lines.append(head)
    for r in report["results"]:
        pose = " ".join(f"{v:7.4f}" for v in r["pose"])
        if not r["reachable"]:
            lines.append(f"{r['chain']:6} {pose}  unreachable")
            continue
        d = r.get("eigenvalues_drake")
        ly = r["lyapunov"]
        lines.append(
            f"{r['chain']:6} {pose}  {r['max_real_part']:10.4f} "
            f"{(d['max_real_part'] if d else float('nan')):10.4f} "
            f"{(d['max_relative_error'] if d else float('nan')):8.1e} {r['max_relative_residual']:8.1e} "
            f"{r['max_absolute_residual']:8.1e} "
            f"{ly['lambda_2']:8.3g} {ly['Lambda_2']:8.3g} {str(ly['certified'])[0]:>5}  {r['verdict']}"
        )
        lines += _label_lines(r)
    lines.append(f"(analysis took {report['elapsed_s']:.2f} s)")
    lines += [
        "columns: the object pose (m and rad); max Re (C): the largest real part of the reduced",
        "closed-loop eigenvalues, analytic (1/s); max Re (D): the same from Drake's Linearize of the",
        "simulated discrete diagram; rel.err: their largest relative difference; resid: the largest",
        "norm of a block the decoupling imposes to vanish (C 10-12), relative to ||P K_1 + R|| +",
        "||P K_2||; abs.res: that norm itself (with zero object gains every block cancels, the scale",
        "is rounding and only the absolute residual means something; stability.json lists every",
        "block, imposed or not, with the scale); lam_2, Lam_2: the coupling bound and the margin of",
        "the Lyapunov condition (C 13-23); cert: T if lam_2 < Lam_2 (certified); verdict: from the",
        "eigenvalues. A redundant arm's self-motion modes are listed under their configuration.",
    ]
    return "\n".join(lines)


def _label_lines(result):
    """The self-motion modes of a closed-chain result, if it has any: their
    number, largest real part and the slowest pair."""
    labels = np.asarray(result.get("mode_labels", []))
    if not (labels == "self_motion").any():
        return []
    eig = np.asarray(result["eigenvalues_analytic"])
    out = []
    for label in ("object", "self_motion"):
        e = eig[labels == label]
        slowest = e[np.argmax(e.real)]
        out.append(f"{'':6} {label} modes ({len(e)}): max Re {e.real.max():.4f}, slowest "
                   f"{slowest.real:.4f} {'+-' if slowest.imag else ''}"
                   f"{f' {abs(slowest.imag):.4f}j' if slowest.imag else ''}")
    return out


def _fmt_range(r):
    return "-" if not r else f"[{r[0]:.4g}, {r[1]:.4g}]"


def figure_writer(report):
    """A writer of ``stability.png`` for the report."""

    def write(path):
        # matplotlib is imported only when a figure is drawn (the analysis
        # itself does not need it), through its object API: no backend or
        # global figure state is touched.
        from matplotlib.figure import Figure

        chains = report["chains"]
        if report["at"] == "grid":
            g = report["grid"]
            fig = Figure(figsize=(10, 4.2 * len(chains)))
            axes = fig.subplots(len(chains), 2, squeeze=False)
            xs, zs = 1e3 * np.array(g["x"]), 1e3 * np.array(g["z"])
            for row, chain in zip(axes, chains):
                mr = np.array([[np.nan if v is None else v for v in line] for line in g[chain]["max_real_part"]])
                ce = np.array([[np.nan if v is None else float(v) for v in line] for line in g[chain]["certified"]])
                im = row[0].pcolormesh(xs, zs, mr, shading="nearest", cmap="viridis")
                fig.colorbar(im, ax=row[0], label="max Re(lambda) (1/s)")
                row[0].set_title(f"{chain} chain: max real part (analytic)")
                im = row[1].pcolormesh(xs, zs, ce, shading="nearest", cmap="RdYlGn", vmin=0, vmax=1)
                fig.colorbar(im, ax=row[1], ticks=[0, 1], label="certified (C 13-23)")
                row[1].set_title(f"{chain} chain: Lyapunov condition certified")
                for ax in row:
                    ax.set_xlabel("object x (mm)")
                    ax.set_ylabel("object z (mm)")
                    ax.set_aspect("equal")
        else:
            rs = [r for r in report["results"] if r["reachable"]]
            fig = Figure(figsize=(11, 4.5))
            axes = fig.subplots(1, 2)
            for chain, marker in zip(chains, ("o", "s")):
                for k, r in enumerate(x for x in rs if x["chain"] == chain):
                    a = np.asarray(r["eigenvalues_analytic"])
                    axes[0].plot(a.real, a.imag, marker, mfc="none", color="C0",
                                 label=f"{chain}: analytic" if k == 0 else None)
                    if "eigenvalues_drake" in r:
                        d = np.asarray(r["eigenvalues_drake"]["slow"])
                        axes[0].plot(d.real, d.imag, "x", color="C3",
                                     label=f"{chain}: Drake log(z)/h" if k == 0 else None)
            axes[0].axvline(0, color="k", lw=0.5)
            axes[0].set_xlabel("Re (1/s)")
            axes[0].set_ylabel("Im (rad/s)")
            axes[0].set_title("reduced closed-loop eigenvalues (slow modes)")
            axes[0].legend(fontsize=8)
            if len(rs) > len(chains):
                for chain, marker in zip(chains, ("o", "s")):
                    mr = [r["max_real_part"] for r in rs if r["chain"] == chain]
                    axes[1].plot(mr, marker + "-", label=f"{chain}: max Re, analytic")
                    ce = [r["lyapunov"]["certified"] for r in rs if r["chain"] == chain]
                    for i, c in enumerate(ce):
                        if c:
                            axes[1].plot(i, mr[i], "*", color="g", ms=10)
                axes[1].axhline(0, color="k", lw=0.5)
                axes[1].set_xlabel("configuration along the path (index)")
                axes[1].set_ylabel("max Re(lambda) (1/s)")
                axes[1].set_title("max real part (green stars: certified by C 13-23)")
                axes[1].legend(fontsize=8)
            else:
                # One pose per chain: the Lyapunov condition of C 23 as bars,
                # the coupling bound lambda_2 against the margin Lambda_2.
                labels, values, colors = [], [], []
                for r in rs:
                    ly = r["lyapunov"]
                    labels += [f"{r['chain']}: lambda_2", f"{r['chain']}: Lambda_2"]
                    values += [ly["lambda_2"], ly["Lambda_2"]]
                    colors += ["C3", "C2"]
                axes[1].bar(labels, values, color=colors)
                axes[1].set_yscale("log")
                axes[1].set_ylabel("value (SI, as C 13-23 defines them)")
                axes[1].set_title("Lyapunov condition: certified iff lambda_2 < Lambda_2")
        fig.suptitle(f"{report['scenario']}: Choi ({report['controller']['decoupling']}), {report['at']}")
        fig.tight_layout()
        fig.savefig(path, dpi=110)

    return write


def write_report(report, out_dir, *, scenario=None):
    """Writes stability.json and stability.png into ``out_dir`` atomically
    (with the resolved ``scenario`` and provenance, given it)."""
    return write_results(out_dir, {}, jsonable(report), scenario=scenario, summary_name="stability.json",
                         figures={"stability.png": figure_writer(report)})
