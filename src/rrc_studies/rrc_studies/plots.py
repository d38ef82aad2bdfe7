"""PNG plots of runs, of the test matrix and of sweeps, in the thesis's units (mm, 10^-3 rad)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

__all__ = ["LABELS", "run_plots", "case_bar_chart", "sweep_plots"]

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from metrics_node.iso_metrics import KEYS  # noqa: E402
from rrc_description.robot_model import build_model, tool_pose  # noqa: E402
from trajectory_node.iso_path import CENTRE_M, U, V  # noqa: E402

LABELS = {
    "L2_T_mm": "L2(T) mm",
    "Linf_T_mm": "Linf(T) mm",
    "L2_O_mrad": "L2(O) mrad",
    "Linf_O_mrad": "Linf(O) mrad",
    "CO_mm": "CO mm",
}


def run_plots(run, out_dir: Path | str) -> list[Path]:
    """Path commanded vs actual (3-D and in-plane), the error along the path, the joint errors."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n = len(run.path.q)
    q_act = run.result.log["q"][:n]
    model = build_model()
    data = model.createData()
    p_act = np.array([tool_pose(model, data, q).translation for q in q_act])
    p_cmd = run.path.p_m[: len(p_act)]
    t = run.path.t_s[: len(p_act)]
    stem = f"{run.controller}_{run.case}"
    paths = []

    fig = plt.figure(figsize=(11, 5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(*p_cmd.T, "k--", lw=1, label="commanded")
    ax.plot(*p_act.T, lw=1, label="actual")
    ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)"), ax.set_zlabel("z (m)")
    ax.legend(fontsize=8)
    ax2 = fig.add_subplot(1, 2, 2)
    for p, style, label in ((p_cmd, "k--", "commanded"), (p_act, "-", "actual")):
        rel = p - CENTRE_M
        ax2.plot(rel @ U * 1e3, rel @ V * 1e3, style, lw=1, label=label)
    ax2.set_aspect("equal")
    ax2.set_xlabel("in-plane u (mm)"), ax2.set_ylabel("in-plane v (mm)")
    ax2.legend(fontsize=8)
    fig.suptitle(f"{run.controller.upper()} {run.case}: tool path")
    fig.tight_layout()
    paths.append(out / f"{stem}_path.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    axes[0].plot(t, np.linalg.norm(p_cmd - p_act, axis=1) * 1e3)
    axes[0].set_ylabel("|c - x| (mm)")
    axes[0].grid(True, alpha=0.3)
    err = (run.path.q[: len(q_act)] - q_act) * 1e3
    for j in range(7):
        axes[1].plot(t, err[:, j], lw=0.8, label=f"joint {j + 1}")
    axes[1].set_ylabel("q_d - q (10^-3 rad)")
    axes[1].set_xlabel("time (s)")
    axes[1].legend(fontsize=7, ncol=4)
    axes[1].grid(True, alpha=0.3)
    fig.suptitle(f"{run.controller.upper()} {run.case}: errors along the path")
    fig.tight_layout()
    paths.append(out / f"{stem}_errors.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def case_bar_chart(case: str, rows: dict, path: Path, title: str) -> Path:
    """Grouped bars in the style of Fig. 4.6: one group per measure, one bar per entry of `rows`
    (controllers of one case, or cases of one controller as in Figs. 4.9-4.20)."""
    controllers = list(rows)
    fig, ax = plt.subplots(figsize=(9.5, 4.2))
    width = 0.8 / max(1, len(controllers))
    x = np.arange(len(KEYS))
    for i, c in enumerate(controllers):
        m = rows[c]
        values = [m[k] if m else np.nan for k in KEYS]  # a tripped run has no bars
        ax.bar(
            x + (i - (len(controllers) - 1) / 2) * width,
            values,
            width,
            label=c.upper() + ("" if m else " (tripped: no metrics)"),
        )
    ax.set_xticks(x, [LABELS[k] for k in KEYS])
    if any(m for m in rows.values()):
        ax.set_yscale("log")
    else:
        ax.text(
            0.5,
            0.5,
            "every run tripped a safety limit: no metrics",
            transform=ax.transAxes,
            ha="center",
        )
    ax.set_ylabel("error (mm or 10^-3 rad)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def sweep_plots(rows: list[dict], spec, stats: dict, out_dir: Path | str) -> list[Path]:
    """A sweep's figures: distributions.png (per measure a box per controller over its completed
    runs, the faulted counted in the label) and per controller influence_<c>.png (each measure
    against the sampled parameter that explains most of its variance, with Spearman's rho)."""
    out = Path(out_dir)
    controllers = [c for c in spec.controllers if any(r["controller"] == c for r in rows)]
    ok = {c: [r for r in rows if r["controller"] == c and r["fault"] is None] for c in controllers}
    fig, axes = plt.subplots(1, len(KEYS), figsize=(3.2 * len(KEYS), 4.2))
    for ax, k in zip(axes, KEYS):
        data = [[r[k] for r in ok[c]] for c in controllers]
        shown = [i for i, d in enumerate(data) if d]
        if shown:
            ax.boxplot(
                [data[i] for i in shown],
                positions=[i + 1 for i in shown],
                whis=(5, 95),
                showfliers=True,
                flierprops={"markersize": 3},
            )
            ax.set_yscale("log")
        ax.set_xticks(
            range(1, len(controllers) + 1),
            [
                f"{c.upper()}\n{len(ok[c])} ok"
                + (f"\n{stats[c]['faulted']} faulted" if stats[c]["faulted"] else "")
                for c in controllers
            ],
            fontsize=7,
        )
        ax.set_title(LABELS[k], fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(
        f"sweep {spec.name}: {spec.n_samples} samples x {len(spec.controllers)} controllers "
        f"(boxes: quartiles, whiskers 5-95%)",
        fontsize=10,
    )
    fig.tight_layout()
    paths = [out / "distributions.png"]
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    for c in controllers:
        fig, axes = plt.subplots(1, len(KEYS), figsize=(3.2 * len(KEYS), 3.6))
        for ax, k in zip(axes, KEYS):
            best = stats[c]["measures"].get(k, {}).get("influence")
            if not best:
                ax.text(
                    0.5,
                    0.5,
                    "no sampled parameter varies",
                    transform=ax.transAxes,
                    ha="center",
                    fontsize=8,
                )
            else:
                x = [r[f"sampled.{best['parameter']}"] for r in ok[c]]
                ax.scatter(x, [r[k] for r in ok[c]], s=8, alpha=0.6)
                ax.set_xlabel(best["parameter"], fontsize=8)
                ax.set_title(
                    f"{LABELS[k]}: explains {best['explained']:.0%} (rho {best['spearman']:+.2f})",
                    fontsize=9,
                )
            ax.grid(True, alpha=0.3)
        fig.suptitle(
            f"{c.upper()}: each measure against its most influential parameter "
            f"(sweep {spec.name})",
            fontsize=10,
        )
        fig.tight_layout()
        paths.append(out / f"influence_{c}.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths
