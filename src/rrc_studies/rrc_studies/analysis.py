"""`rrcsim analyze --out DIR`: the Chapter 3 analysis plots (and Figs. 4.8, 4.17) as PNG files,
with an index.md. Built with python-control from ``torque_loop_node`` transfer functions."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import control
import matplotlib

__all__ = [
    "figures",
    "stability_table",
    "dc_gain_table",
    "write_dc_gains",
    "step_figures",
    "write_analysis",
]

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rrc_control import drive_tf  # noqa: E402
from rrc_control.disturbance import discrete_disturbance_step, simulate_discrete_loop  # noqa: E402
from rrc_control.model_following import continuous_design, robustness_M  # noqa: E402
from rrc_description.drive_params import DriveSet, load_drives  # noqa: E402
from rrc_description.inertia_range import RATED_PAYLOAD_FACTOR, inertia_envelope  # noqa: E402

from .model_facts import disturbance_inertias  # noqa: E402
from .single_joint import StabilityMap, stability_map  # noqa: E402
from .torque_loops import (  # noqa: E402
    LOOP_TEXT,
    LOOPS,
    DcGain,
    dc_gains,
    joint_loop,
    loop_designs,
    model_response,
    stable,
    step_responses,
)


def _cases(env, j: int) -> list[tuple[str, float]]:
    if j == 6:  # joint 7: Jl does not vary with pose; vary the payload (Fig. 3.11)
        return [
            ("no payload", env.minimum[6]),
            ("median payload (thesis beam)", env.median[6]),
            (f"rated payload ({RATED_PAYLOAD_FACTOR:g}x beam)", env.maximum[6]),
        ]
    return [("min Jl", env.minimum[j]), ("median Jl", env.median[j]), ("max Jl", env.maximum[j])]


def _label(name: str, jl: float) -> str:
    return f"{name}: Jl = {jl:.4g} kg m$^2$"


def _step_plot(ax, systems: list[tuple[str, control.TransferFunction]], t_end: float) -> None:
    # one step_response per system: 1-4 transfer functions whose companion-form realisations
    # are ill-conditioned (CTCMF's closed loop); simulated together they differ by 2e-9
    t = np.linspace(0.0, t_end, 2000)
    for label, sys in systems:
        resp = control.step_response(sys, t)
        ax.plot(resp.time * 1e3, np.squeeze(resp.outputs), label=label)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("Ts (N m) per N m step")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def _rrc_tf(d, jl: float) -> control.TransferFunction:
    loop = drive_tf.rrc_loop(d, jl)
    return control.tf(loop.num, loop.den)


def figures(drives: DriveSet, smap: StabilityMap | None = None) -> dict[str, tuple[str, Callable]]:
    env = inertia_envelope()
    d1 = drives[0]
    smap = smap or stability_map(drives, env.minimum, env.maximum)

    def stability(scheme):
        def draw(ax):
            for j in range(7):
                ax.semilogx(smap.jl[:, j], smap.radius[scheme][:, j], ".-", label=drives[j].name)
            ax.axhline(1.0, color="r", lw=1, label="unstable above")
            ax.set_xlabel(
                "link inertia Jl (kg m$^2$), unloaded min to rated-payload max per joint"
            )
            ax.set_ylabel("spectral radius per control period")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7, ncol=2)

        return draw

    def dmf_models(ax):
        d = smap.disturbance
        for j in range(7):
            (line,) = ax.loglog(
                smap.disturbance_jl[:, j],
                np.abs(d.sampled[:, j]),
                "o-",
                ms=3,
                label=f"{drives[j].name} sampled plant",
            )
            ax.loglog(
                smap.disturbance_jl[:, j],
                np.abs(d.design[:, j]),
                "x--",
                color=line.get_color(),
                ms=4,
            )
        ax.plot([], [], "kx--", label="design model (Tustin), same colour")
        ax.set_xlabel("link inertia Jl (kg m$^2$)")
        ax.set_ylabel(f"|Ts| {d.horizon_s:g} s after a unit disturbance (N m)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, ncol=2)

    def root_locus(ax):
        jls = np.geomspace(env.minimum[0] / 10, env.maximum[0] * 100, 400)
        roots = np.array(
            [np.sort_complex(np.roots(drive_tf.drive_denominator(d1, jl))) for jl in jls]
        )
        for k in range(roots.shape[1]):
            ax.plot(roots[:, k].real, roots[:, k].imag, ".", ms=2)
        lim = drive_tf.drive_pole_limit(d1)
        ax.plot(
            lim.real,
            lim.imag,
            "kx",
            ms=10,
            label=f"Eq. 3.12 limit {lim[0].real:.1f} +/- j{abs(lim[0].imag):.1f}",
        )
        ax.set_xlim(-80, 5)
        ax.set_xlabel("Re (rad/s)")
        ax.set_ylabel("Im (rad/s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)

    def open_loop_step(ax):
        jl = env.median[0]
        g = control.tf(drive_tf.drive_numerator(d1, jl), drive_tf.drive_denominator(d1, jl)) / d1.N
        _step_plot(ax, [(_label("median Jl", jl), g)], 0.3)
        ax.set_ylabel("Ts / (N Tm)")

    def rrc_step(j, single=False):
        def draw(ax):
            d = drives[j]
            cases = _cases(env, j)[1:2] if single else _cases(env, j)
            _step_plot(ax, [(_label(n, jl), _rrc_tf(d, jl)) for n, jl in cases], 0.06)

        return draw

    def bode(j):
        def draw(ax):
            w = np.geomspace(1, 1e4, 800)
            for n, jl in _cases(env, j):
                loop = drive_tf.rrc_loop(drives[j], jl)
                ax.semilogx(
                    w,
                    20 * np.log10(np.abs(drive_tf.frequency_response(loop.num, loop.den, w))),
                    label=_label(n, jl),
                )
            ax.axhline(-3, color="k", lw=0.5, ls="--")
            ax.set_xlabel("frequency (rad/s)")
            ax.set_ylabel("|Ts/Tc| (dB)")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)

        return draw

    def inv_m(j):
        def draw(ax):
            d = drives[j]
            design = continuous_design(d, env.minimum[j])
            w = np.geomspace(0.1, 1e5, 2000)
            ax.loglog(w, 1.0 / np.abs(robustness_M(d, design, w)), label="1/|M(jw)|")
            ax.axhline(1.0, color="r", lw=1, label="|Delta| <= 1")
            ax.set_xlabel("frequency (rad/s)")
            ax.set_ylabel("magnitude")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)

        return draw

    def cmf_step(j):
        def draw(ax):
            d = drives[j]
            design = continuous_design(d, env.minimum[j])
            systems = []
            for n, jl in _cases(env, j):
                loop = drive_tf.rrc_loop(d, jl)
                num, den = design.closed_loop(loop.num, loop.den)
                systems.append((_label(n, jl), control.tf(num, den)))
            systems.append(
                ("model wn = 400, zeta = 1", control.tf(design.model_num, design.model_den))
            )
            _step_plot(ax, systems, 0.03)

        return draw

    def dmf_step(j):
        def draw(ax):
            for n, jl in _cases(env, j):
                t, ts = simulate_discrete_loop(drives[j], jl, 1.0, 0.0, duration_s=0.03)
                ax.step(t * 1e3, ts, where="post", label=_label(n, jl))
            ax.set_xlabel("time (ms)")
            ax.set_ylabel("Ts (N m) per N m step of Td")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)

        return draw

    def disturbance(case, joints):
        def draw(ax):
            jl = disturbance_inertias(env)[case]
            for j in joints:
                t, ts = discrete_disturbance_step(drives[j], float(jl[j]), duration_s=0.3)
                ax.plot(
                    t * 1e3,
                    ts,
                    label=f"{drives[j].name}: Jl = {jl[j]:.4g} kg m$^2$, final {ts[-1]:.3f} N m",
                )
            ax.set_xlabel("time (ms)")
            ax.set_ylabel("Ts (N m) per N m of disturbance")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)

        return draw

    maps = {
        f"stability_map_{s}.png": (
            f"Stability map, {s.upper()}: each joint alone, sampled closed loop over its Jl range",
            stability(s),
        )
        for s in smap.radius
    }
    maps["stability_map_dmf_disturbance.png"] = (
        "1 kHz loop: Fig. 4.8 disturbance gain, design model against sampled plant",
        dmf_models,
    )
    return maps | {
        "fig_3_06_root_locus.png": ("Fig. 3.6: drive poles of joint 1 as Jl varies", root_locus),
        "fig_3_07_open_loop_step.png": (
            "Fig. 3.7: open-loop drive step response, joint 1",
            open_loop_step,
        ),
        "fig_3_09_rrc_step_joint1.png": (
            "Fig. 3.9: RRC torque loop step response, joint 1",
            rrc_step(0, single=True),
        ),
        "fig_3_10_rrc_step_joint1_inertias.png": (
            "Fig. 3.10: RRC torque loop step, joint 1, min/median/max Jl",
            rrc_step(0),
        ),
        "fig_3_11_rrc_step_joint7_payloads.png": (
            "Fig. 3.11: RRC torque loop step, joint 7, no/median/rated payload",
            rrc_step(6),
        ),
        "fig_3_15_bode_joint1.png": (
            "Fig. 3.15: Bode magnitude of the RRC torque loop, joint 1",
            bode(0),
        ),
        "fig_3_16_bode_joint7.png": (
            "Fig. 3.16: Bode magnitude of the RRC torque loop, joint 7",
            bode(6),
        ),
        "fig_3_18_inv_M_joint1.png": (
            "Fig. 3.18: small-gain test 1/|M|, CTCMF, joint 1",
            inv_m(0),
        ),
        "fig_3_19_inv_M_joint7.png": (
            "Fig. 3.19: small-gain test 1/|M|, CTCMF, joint 7",
            inv_m(6),
        ),
        "fig_3_20_cmf_step_joint1.png": (
            "Fig. 3.20: continuous model-following step, joint 1",
            cmf_step(0),
        ),
        "fig_3_21_cmf_step_joint7.png": (
            "Fig. 3.21: continuous model-following step, joint 7",
            cmf_step(6),
        ),
        "fig_3_22_dmf_step_joint1.png": (
            "Fig. 3.22: discrete model-following step, joint 1",
            dmf_step(0),
        ),
        "fig_3_23_dmf_step_joint7.png": (
            "Fig. 3.23: discrete model-following step, joint 7",
            dmf_step(6),
        ),
        "fig_4_08_dmf_disturbance_unloaded.png": (
            "Fig. 4.8: discrete loop, unit disturbance step, joints 1, 6, 7 unloaded",
            disturbance("unloaded", (0, 5, 6)),
        ),
        "fig_4_17_dmf_disturbance_payload.png": (
            "Fig. 4.17: discrete loop, unit disturbance step, joints 6, 7 with payload",
            disturbance("payload", (5, 6)),
        ),
    }


def stability_table(drives: DriveSet, smap: StabilityMap) -> list[str]:
    """Markdown: the worst spectral radius per scheme and joint (bold where >= 1: diverges)."""
    worst = smap.worst()
    head = "| scheme | " + " | ".join(d.name for d in drives.joints) + " |"
    rows = [head, "|" + "---|" * 8]
    for scheme, values in worst.items():
        rows.append(
            f"| {scheme} | "
            + " | ".join(f"**{v:.3g}**" if v >= 1.0 else f"{v:.3f}" for v in values)
            + " |"
        )
    return [
        "## Stability map: worst spectral radius per control period over each joint's Jl range",
        "",
        "Each joint alone, linearised at rest (rrc_studies.single_joint); >= 1 (bold) means the "
        "scheme diverges there.",
        "",
        *rows,
    ]


DC_CSV = "dc_gains.csv"
# step-response windows (s): the velocity loop is slow (bandwidth 2-67 rad/s, PI zero 0.5-2 rad/s)
STEP_WINDOW_S = {"pd": 3.0, "ect": 0.04, "ctcmf": 0.03, "ctdmf": 0.03}


def write_dc_gains(gains: list[DcGain], path: Path) -> Path:
    """The DC-gain table as CSV: one row per loop, joint and Jl case."""
    head = (
        "loop,joint,jl_case,jl_kg_m2,free_dc,free_closed_form,held_dc,held_closed_form,"
        "free_stable,held_stable"
    )
    rows = [
        f"{g.loop},{g.joint},{g.jl_case},{g.jl:.6g},{g.free:.9f},{g.free_closed_form:.9f},"
        f"{g.held:.9f},{g.held_closed_form:.9f},{str(g.free_stable).lower()},"
        f"{str(g.held_stable).lower()}"
        for g in gains
    ]
    path.write_text("\n".join([head, *rows]) + "\n")
    return path


def dc_gain_table(gains: list[DcGain]) -> list[str]:
    """Markdown: per loop and joint the DC gain at min / median / max Jl, free and held."""
    lines = [
        "## DC gain of each scheme's torque or velocity loop, free and held link",
        "",
        f"Command -> output at DC, each joint alone ({DC_CSV} has every value beside its closed "
        "form, rrc_studies.torque_loops). Free: the link turns (the plant the loops are designed "
        "for, Eq. 3.25); held: q = q' = 0 (a posture held against gravity). Jl: each joint's "
        "minimum / median / maximum (joint 7: no payload / the beam / rated payload). PD's held "
        "value is 0 by construction (its output q' is held; its PI integrator winds up). "
        "**unstable**: the loop diverges there (the value is its transfer function's at DC, never "
        "reached).",
        "",
        "| loop | joint | free: min / median / max Jl | held: min / median / max Jl |",
        "|---|---|---|---|",
    ]
    for loop in LOOPS:
        for j in range(1, 8):
            mine = [g for g in gains if g.loop == loop and g.joint == j]
            free = " / ".join(
                f"{g.free:.4f}" + ("" if g.free_stable else " (**unstable**)") for g in mine
            )
            held = " / ".join(
                f"{g.held:.4f}" + ("" if g.held_stable else " (**unstable**)") for g in mine
            )
            lines.append(f"| {LOOP_TEXT[loop]} | {j} | {free} | {held} |")
    return lines


def step_figures(drives: DriveSet, env, out: Path) -> list[tuple[str, str]]:
    """One PNG per scheme: each joint's step response at min / median / max Jl on a free link
    (solid), on a held link (dashed, median Jl), and the model (model-following schemes; the
    thesis's Figs. 3.20-3.21 for CTCMF). Returns (file name, title) pairs."""
    written = []
    designs = loop_designs(drives, env.minimum)  # designed once, not per system
    for loop in ("pd", "ect", "ctcmf", "ctdmf"):
        t_end = STEP_WINDOW_S[loop]
        # every joint's systems first, then one simulation per time grid (step_responses)
        lines = []  # (joint, link, Jl case, Jl, system)
        for j in range(7):
            jls = (env.minimum[j], env.median[j], env.maximum[j])
            links = [("free", n, jl) for n, jl in zip(("min", "median", "max"), jls)]
            if loop != "pd":
                links.append(("held", "median", env.median[j]))
            for link, name, jl in links:
                sys = joint_loop(loop, drives, j, float(jl), link, env.minimum, designs)
                lines.append((j, link, name, jl, sys))
        grids: dict = {}  # dt -> (t, indices into lines)
        for k, (*_, sys) in enumerate(lines):
            if sys.dt not in grids:
                t = (
                    np.arange(int(round(t_end / sys.dt)) + 1) * sys.dt
                    if sys.dt
                    else np.linspace(0.0, t_end, 6000 if loop == "pd" else 1500)
                )
                grids[sys.dt] = (t, [])
            grids[sys.dt][1].append(k)
        responses = [None] * len(lines)
        for t, ks in grids.values():
            for k, y in zip(ks, step_responses([lines[k][-1] for k in ks], t)):
                responses[k] = (t, y)
        model = None
        if loop in ("ctcmf", "ctdmf"):  # the same for every joint
            m = model_response(loop)
            t = (
                np.arange(int(round(t_end / m.dt)) + 1) * m.dt
                if m.dt
                else np.linspace(0.0, t_end, 1500)
            )
            model = (m, control.step_response(m, t))
        fig, axes = plt.subplots(4, 2, figsize=(11, 12))
        for j, ax in enumerate(axes.flat[:7]):
            for (_, link, name, jl, sys), (t, y) in (
                (line, resp) for line, resp in zip(lines, responses) if line[0] == j
            ):
                ok = stable(sys)
                ax.plot(
                    t * 1e3,
                    y,
                    "--" if link == "held" else "-",
                    drawstyle="steps-post" if sys.dt else "default",
                    label=f"{link}, {name} Jl {float(jl):.3g}" + ("" if ok else " (UNSTABLE)"),
                )
                if not ok:
                    ax.set_ylim(-1.0, 3.0)
            if model is not None:
                m, resp = model
                ax.plot(
                    resp.time * 1e3,
                    np.squeeze(resp.outputs),
                    "k:",
                    lw=2,
                    drawstyle="steps-post" if m.dt else "default",
                    label="model (the design's Bm/Am)",
                )
            ax.set_title(f"{drives[j].name}", fontsize=9)
            ax.set_xlabel("time (ms)", fontsize=8)
            ax.set_ylabel("q' per w_c" if loop == "pd" else "Ts per N m of Td", fontsize=8)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=6)
        axes.flat[7].axis("off")
        title = f"Step response per joint, {LOOP_TEXT[loop]}"
        if loop == "ctcmf":
            title += " (Figs. 3.20-3.21)"
        elif loop == "ctdmf":
            title += " (Figs. 3.22-3.23)"
        fig.suptitle(title, fontsize=10)
        # fixed margins: tight_layout drew each figure once more, a fifth of this function's time
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.05, top=0.94, hspace=0.45, wspace=0.25)
        name = f"step_{loop}.png"
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        written.append((name, title))
    return written


def write_analysis(
    out_dir: Path | str,
    drives: DriveSet | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write every figure and index.md into out_dir; return the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    drives = drives or load_drives()
    written = []
    env = inertia_envelope()
    smap = stability_map(drives, env.minimum, env.maximum)
    lines = [
        "# rrcsim: Chapter 3 analysis",
        "",
        "Each figure reproduces the thesis figure in its title, from the packaged drive "
        "parameters.",
        "",
        *stability_table(drives, smap),
        "",
    ]
    gains = dc_gains(drives, env)
    written.append(write_dc_gains(gains, out / DC_CSV))
    lines += [
        *dc_gain_table(gains),
        "",
        f"Every value beside its closed form: [{DC_CSV}]({DC_CSV})",
    ]
    lines += ["", "Step responses per scheme (each joint, free and held link):", ""]
    for name, title in step_figures(drives, env, out):
        written.append(out / name)
        lines.append(f"- [{title}]({name})")
    lines += ["", "## Figures", ""]
    figs = figures(drives, smap)
    for k, (name, (title, draw)) in enumerate(figs.items(), 1):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        draw(ax)
        ax.set_title(title, fontsize=10)
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
        lines.append(f"- [{title}]({name})")
        if progress:
            progress(f"[{k}/{len(figs)}] {name}")
    (out / "index.md").write_text("\n".join(lines) + "\n")
    return written + [out / "index.md"]
