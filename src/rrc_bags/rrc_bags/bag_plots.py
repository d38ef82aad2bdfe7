"""`rrcsim plot BAG --out DIR`: a recorded run at a glance without Foxglove, as PNG time series
against sim time (s):
- joints.png: per joint, the resolver angle q (rad, /joint_states) against the commanded q_d
  (rad, /desired_joint_states) and, on the right axis, the error q_d - q at the control instants
  (10^-3 rad);
- torques.png: per joint, the transducer torque Ts (N m, /joint_states effort) and the torque
  command Tc (N m, /torque_command), when the run has one (PD commands velocity);
- path_errors.png: the tool's translation (mm) and orientation (10^-3 rad) errors at each control
  instant (`bag_tools.path_errors`), when the bag holds the whole ISO path.
Every controller swap the plant reported is a vertical line on every panel (solid and labelled:
done; dotted: refused). Reads the bag with bag_tools (rosbags; the graph's JointStates decoded at
rrc_ros.ros_wire's offsets).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rrc_description.k1607_reference import JOINT_NAMES  # noqa: E402

from .bag_tools import (  # noqa: E402
    TYPESTORE,
    BagError,
    _bag_name,
    _open,
    bag_messages,
    joint_state_values,
    path_errors,
    swaps,
)

__all__ = ["TOPICS", "joint_series", "plot_bag"]

TOPICS = ("/joint_states", "/desired_joint_states", "/torque_command")


def joint_series(bag: Path | str) -> dict:
    """{topic: (t s (n,), {field: (n, 7) array})} of the JointState topics of TOPICS the bag
    (a path or an open reader) has, in stamp order (a state the plant re-sent while it waited
    appears once)."""
    messages, types, _ = bag_messages(bag)  # every topic (one pass), TOPICS kept
    types = {t: v for t, v in types.items() if t in TOPICS}
    fields = {
        "/joint_states": ("position", "effort"),
        "/desired_joint_states": ("position",),
        "/torque_command": ("effort",),
    }
    # the JointStates of the graph's layouts decoded at once (bag_tools.joint_state_values: a
    # row index below), every other message by rosbags, in the bag's order
    fast = {
        t: joint_state_values([raw for topic, _, raw in messages if topic == t], fields[t])
        for t in types
        if types[t] == "sensor_msgs/msg/JointState"
    }
    seen = dict.fromkeys(fast, 0)
    rows: dict[str, dict[int, object]] = {t: {} for t in types}
    for topic, stamp, raw in messages:
        if topic in types:
            if topic in fast:
                k = seen[topic]
                seen[topic] += 1
                if fast[topic][0][k]:
                    rows[topic][stamp] = k
                    continue
            rows[topic][stamp] = TYPESTORE.deserialize_cdr(raw, types[topic])
    out = {}
    for topic, by_stamp in rows.items():
        stamps = sorted(by_stamp)
        msgs = [by_stamp[s] for s in stamps]
        names = [] if not msgs else _names(msgs[0])
        if msgs and names != list(JOINT_NAMES):
            raise BagError(f"{_bag_name(bag)}: {topic} names {names}: a bag of another robot")
        decoded = fast[topic][2] if topic in fast else {}
        if msgs and all(isinstance(m, int) for m in msgs):
            columns = {f: decoded[f][np.array(msgs)] for f in fields[topic]}
        else:
            columns = {
                f: np.array(
                    [decoded[f][m] if isinstance(m, int) else getattr(m, f) for m in msgs],
                    dtype=float,
                )
                for f in fields[topic]
            }
        out[topic] = (np.array(stamps, dtype=float) / 1e9, columns)
    return out


def _names(msg) -> list:
    """A JointState's names; a row of joint_state_values has joint_1..joint_7 (its layout's)."""
    return list(JOINT_NAMES) if isinstance(msg, int) else list(msg.name)


def _mark_swaps(axes, done: list[dict], refused: list[dict], label: bool) -> None:
    for ax in axes:
        for s in done:
            ax.axvline(s["t_s"], color="k", lw=0.8)
        for s in refused:
            ax.axvline(s["t_s"], color="0.5", lw=0.8, ls=":")
    if label:
        for s in done:
            axes[0].annotate(
                f"{s['from']} -> {s['to']}",
                (s["t_s"], 1.0),
                xycoords=("data", "axes fraction"),
                fontsize=7,
                rotation=90,
                va="top",
                ha="right",
            )


def _joint_figure(title: str):
    fig, axes = plt.subplots(len(JOINT_NAMES), 1, figsize=(11, 13), sharex=True)
    fig.suptitle(title)
    axes[-1].set_xlabel("sim time (s)")
    return fig, axes


def plot_bag(bag: Path | str, out_dir: Path | str) -> list[Path]:
    """Write the PNGs of the module docstring for `bag` into out_dir (created); returns their
    paths. A bag without /joint_states is refused (BagError, named)."""
    reader = _open(bag)  # one reader for every figure's data (each open parses the metadata)
    try:
        return _plot(bag, reader, Path(out_dir))
    finally:
        reader.close()


def _plot(bag: Path | str, reader, out: Path) -> list[Path]:
    series = joint_series(reader)
    if "/joint_states" not in series or not len(series["/joint_states"][0]):
        raise BagError(f"{bag}: no /joint_states in the bag: nothing to plot")
    out.mkdir(parents=True, exist_ok=True)
    reported = swaps(reader)
    done = [s for s in reported if s["result"] == "ok"]
    refused = [s for s in reported if s["result"] != "ok"]
    t, state = series["/joint_states"]
    written = []

    fig, axes = _joint_figure(f"{Path(bag).name}: joint angle q against the commanded q_d")
    desired = series.get("/desired_joint_states")
    for j, ax in enumerate(axes):
        ax.plot(t, state["position"][:, j], lw=0.8, label="q")
        if desired is not None and len(desired[0]):
            td, qd = desired[0], desired[1]["position"][:, j]
            ax.plot(td, qd, "k--", lw=0.8, label="q_d")
            # the error where both exist: the control instants the plant reached
            at = np.searchsorted(t, td)
            ok = (at < len(t)) & (t[np.minimum(at, len(t) - 1)] == td)
            err = ax.twinx()
            err.plot(td[ok], 1e3 * (qd[ok] - state["position"][at[ok], j]), "C3", lw=0.6)
            err.set_ylabel("q_d - q (mrad)", color="C3", fontsize=7)
            err.tick_params(labelsize=7, colors="C3")
        ax.set_ylabel(f"{JOINT_NAMES[j]} (rad)", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7, loc="upper left")
    _mark_swaps(axes, done, refused, label=True)
    written.append(_save(fig, out / "joints.png"))

    fig, axes = _joint_figure(f"{Path(bag).name}: torques")
    command = series.get("/torque_command")
    for j, ax in enumerate(axes):
        ax.plot(t, state["effort"][:, j], lw=0.8, label="Ts (transducer)")
        if command is not None and len(command[0]):
            ax.plot(command[0], command[1]["effort"][:, j], lw=0.6, label="Tc (command)")
        ax.set_ylabel(f"{JOINT_NAMES[j]} (N m)", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7, loc="upper left")
    _mark_swaps(axes, done, refused, label=True)
    written.append(_save(fig, out / "torques.png"))

    try:
        errors = path_errors(reader)
    except BagError:  # not the whole ISO path (an excitation run, a run that tripped)
        errors = None
    if errors is not None:
        fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
        fig.suptitle(f"{Path(bag).name}: path error at each control instant")
        axes[0].plot(errors["t_s"], errors["T_mm"], lw=0.8)
        axes[0].set_ylabel("translation (mm)")
        axes[1].plot(errors["t_s"], errors["O_mrad"], lw=0.8, color="C1")
        axes[1].set_ylabel("orientation (mrad)")
        axes[1].set_xlabel("sim time (s)")
        _mark_swaps(axes, done, refused, label=True)
        written.append(_save(fig, out / "path_errors.png"))
    return written


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
