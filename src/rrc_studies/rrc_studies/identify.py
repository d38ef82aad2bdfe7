"""`rrcsim identify`: the real arm's torque-loop gains and friction from a recorded run
(rrc_control.identification does the numerics; this module reads bags, runs the headless
excitation, writes the JSON and the residual plot, and turns an identification into the
controllers' model for `--model-from`).

A bag is read through rosbags only: /joint_states (position q, velocity q', effort Ts) at every
tick, the command into the RRC loops (/torque_command: Tc, held from its stamp until the next),
/run_info (the path, the command period). Nothing names the case: the plant's hidden Kc and
friction are what the estimate must find.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rrc_control.case import Case
from rrc_control.identification import Identification, IdentificationError, RunSignals, identify
from rrc_description.drive_params import DriveSet, load_drives
from rrc_description.k1607_reference import JOINT_NAMES

if TYPE_CHECKING:
    from trajectory_node.excitation import ExcitationSpec

__all__ = [
    "signals_from_bag",
    "identify_bag",
    "run_excitation",
    "identify_case",
    "model_from",
    "load_identification",
    "residual_plot",
    "identified_case",
    "identify_and_rerun",
    "IdentificationError",
]


def signals_from_bag(bag: str | Path) -> RunSignals:
    """RunSignals of a recorded run: every /joint_states tick and the /torque_command Tc held
    over it. Refuses a bag without Tc on the wire (PD: /velocity_command; CTCMF: only Td)."""
    from rrc_bags.bag_tools import _reading, joint_state_values

    refusal = None
    states: dict[int, tuple] = {}
    commands: dict[int, np.ndarray] = {}
    with _reading(
        bag
    ) as reader:  # (it turns any error inside into "damaged bag": refusals are raised after it)
        topics = {
            c.topic for c in reader.connections if c.msgcount > 0
        }  # the recorder opens every graph topic
        if "/joint_states" not in topics:
            refusal = f"{bag}: no /joint_states: nothing was measured"
        elif "/torque_command" not in topics:
            got = (
                "/velocity_command (PD: Tc is made inside the analog velocity loop)"
                if "/velocity_command" in topics
                else (
                    "/torque_demand only (CTCMF: Tc is made inside the analog model-following "
                    "filter)"
                    if "/torque_demand" in topics
                    else "no command topic"
                )
            )
            refusal = (
                f"{bag}: identification needs the torque command Tc into the RRC loops "
                f"(/torque_command: "
                f"an ECT or CTDMF run); this bag has {got}"
            )
        else:
            conns = [
                c
                for c in reader.connections
                if c.topic in ("/joint_states", "/torque_command", "/diagnostics")
            ]
            # every message's bytes first, the JointStates of the graph's layouts then decoded
            # at once (bag_tools.joint_state_values); a damaged chunk is raised where the loop
            # below reaches it (a refusal before it stands, as when it was read message by
            # message)
            messages, damage = [], None
            try:
                for conn, _, raw in reader.messages(connections=conns):
                    messages.append((conn, bytes(raw)))
            except Exception as exc:  # what _reading names "damaged bag"
                damage = exc
            fast = {
                topic: joint_state_values(
                    [raw for conn, raw in messages if conn.topic == topic], fields
                )
                for topic, fields in _SIGNAL_FIELDS.items()
            }
            seen = dict.fromkeys(_SIGNAL_FIELDS, 0)
            for conn, raw in messages:
                if conn.topic in fast and conn.msgtype == "sensor_msgs/msg/JointState":
                    k = seen[conn.topic]
                    seen[conn.topic] += 1
                    done, stamps, values = fast[conn.topic]
                    if done[k]:  # joint_1..joint_7, as the check below asks
                        if conn.topic == "/joint_states":
                            states[int(stamps[k])] = tuple(values[f][k] for f in _STATE_FIELDS)
                        else:
                            commands[int(stamps[k])] = values["effort"][k]
                        continue
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic == "/diagnostics":
                    tripped = [
                        st for st in msg.status if st.name == "arm_sim_node" and _level(st) >= 2
                    ]
                    # the brakes hold the arm after a fault: its signals are no longer the drive's
                    if tripped:
                        refusal = (
                            f"{bag}: the run tripped ({tripped[0].message}): identify a run "
                            f"that completed"
                        )
                        break
                    continue
                if list(msg.name) != list(JOINT_NAMES):
                    refusal = f"{bag}: {conn.topic} names {list(msg.name)}: a bag of another robot"
                    break
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                if conn.topic == "/joint_states":
                    states[stamp] = (
                        np.asarray(msg.position, float),
                        np.asarray(msg.velocity, float),
                        np.asarray(msg.effort, float),
                    )
                else:
                    commands[stamp] = np.asarray(
                        msg.effort, float
                    )  # a re-sent command (lockstep) has the same value
            else:
                if damage is not None:
                    raise damage
    if refusal:
        raise IdentificationError(refusal)
    t_ns = np.array(sorted(states))
    c_ns = np.array(sorted(commands))
    first = np.searchsorted(t_ns, c_ns[0])  # Tc is known from the first command on
    t_ns = t_ns[first:]
    idx = np.searchsorted(c_ns, t_ns, side="right") - 1
    cmd = np.array([commands[c] for c in c_ns])
    # the last state has no tick after it: its command is not applied within the run
    t_ns = t_ns[:-1]
    q, qd, ts = (np.array([states[t][i] for t in t_ns]) for i in range(3))
    return RunSignals(t_ns / 1e9, q, qd, ts, cmd[idx[:-1]], source=str(bag))


_STATE_FIELDS = ("position", "velocity", "effort")  # q, q', Ts
_SIGNAL_FIELDS = {"/joint_states": _STATE_FIELDS, "/torque_command": ("effort",)}  # and Tc


def _level(status) -> int:
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


def identify_bag(
    bag: str | Path, drives: DriveSet | None = None, fit_motor_inertia: bool = False
) -> Identification:
    return identify(
        signals_from_bag(bag), drives or load_drives(), fit_motor_inertia=fit_motor_inertia
    )


def run_excitation(c: Case, spec: ExcitationSpec | None = None, drives: DriveSet | None = None):
    """The excitation path under case `c`, headless, every tick logged: (RunSignals, fault or
    None).
    What a sweep calls per sampled arm (no bag: the same signals the graph would record)."""
    # here, not at the top: `rrcsim identify BAG` needs none of the plant (numba) or the path
    from rrc_sim.cases import arm_setup
    from rrc_sim.closed_loop import simulate
    from trajectory_node.excitation import ExcitationSpec, plan_excitation

    drives = drives or load_drives()
    spec = spec or ExcitationSpec(hc_s=c.hc_s)
    path = plan_excitation(replace(spec, hc_s=c.hc_s), drives)
    log = {"t": [], "q": [], "qd": [], "ts": [], "tc": []}

    def on_tick(meas, cmd):
        log["t"].append(meas.t_s)
        log["q"].append(meas.q)
        log["qd"].append(meas.qd)
        log["ts"].append(meas.ts)
        log["tc"].append(np.array(cmd, dtype=float))

    result = simulate(
        c.scheme, arm_setup(c, drives), path.desired, path.duration_s, c.gains, on_tick=on_tick
    )
    sig = RunSignals(
        np.array(log["t"]),
        *(np.array(log[k]) for k in ("q", "qd", "ts", "tc")),
        source=f"headless {c.scheme}/{c.name}",
    )
    return sig, result.fault


def identify_case(
    c: Case, spec: ExcitationSpec | None = None, drives: DriveSet | None = None
) -> Identification:
    """Run the excitation under `c` headless and identify the arm from its signals alone."""
    if c.scheme not in ("ect", "ctdmf"):
        raise IdentificationError(
            f"identification needs Tc on the wire: run the excitation with ect or ctdmf, not "
            f"{c.scheme}"
        )
    drives = drives or load_drives()
    sig, fault = run_excitation(c, spec, drives)
    if fault is not None:
        raise IdentificationError(
            f"the excitation run tripped: "
            f"{fault.to_dict() if hasattr(fault, 'to_dict') else fault}"
        )
    return identify(sig, drives)


def load_identification(path: str | Path) -> dict:
    """The `identify --json` record of `path`, checked: joint_1..joint_7 with kc_scale and
    coulomb_nm."""
    try:
        raw = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read an identification: {exc}") from exc
    for j in JOINT_NAMES:
        v = raw.get(j) if isinstance(raw, dict) else None
        if not isinstance(v, dict) or not all(
            isinstance(v.get(k), (int, float)) for k in ("kc_scale", "coulomb_nm")
        ):
            raise ValueError(
                f"{path}: {j} lacks kc_scale and coulomb_nm (not an `rrcsim identify --json` "
                f"record)"
            )
    return raw


def model_from(c: Case, ident: dict | Identification) -> Case:
    """Case `c` with the controllers' model set to the identification: model_kc_scale (ECT's
    N Jm/Kc, N Bm/Kc and S; the 1 kHz loop's B/A), model_coulomb_nm (ECT's friction
    feed-forward) and, when the payload's mass was identified, payload_estimate_scale = that
    mass / the beam's (the controllers' payload model is the beam's shape scaled). The real arm
    is unchanged."""
    from rrc_description.payload import load_payload

    record = ident.record() if isinstance(ident, Identification) else ident
    kc = tuple(float(record[j]["kc_scale"]) for j in JOINT_NAMES)
    fc = tuple(max(0.0, float(record[j]["coulomb_nm"])) for j in JOINT_NAMES)
    out = replace(c, model_kc_scale=kc, model_coulomb_nm=fc)
    payload = record.get("payload") or {}
    if payload.get("identified"):
        out = replace(
            out,
            payload_estimate_scale=max(0.0, float(payload["mass_kg"])) / load_payload().mass_kg,
        )
    return out


def identified_case(
    c: Case, spec: ExcitationSpec | None = None, drives: DriveSet | None = None
) -> tuple[Case, dict]:
    """(c with the controllers' model identified on c's arm, the identification record): the
    excitation run under ECT on c's arm, identified from its signals in memory. A sweep's
    `run_chunk` can run the returned Case like any other (identify, then re-run)."""
    from rrc_control.case import for_scheme

    ident = identify_case(for_scheme(c, "ect"), spec, drives)
    return model_from(c, ident), ident.record()


def identify_and_rerun(
    c: Case,
    controllers=("pd", "ect", "ctcmf", "ctdmf"),
    repetitions: int = 5,
    spec: ExcitationSpec | None = None,
    drives: DriveSet | None = None,
) -> dict:
    """What a sweep does per sampled arm `c` (its kc_scale, friction_scale, payload...): the
    excitation under ECT, identified from its signals in memory, then the ISO test under each
    controller with the nominal model and with the identified one. Returns {"identification":
    record, "truth": c's parameters record, "runs": {controller: {"nominal": metrics,
    "identified": metrics, "faults": [...]}}}. A refused identification raises IdentificationError.
    """
    from rrc_control.case import for_scheme
    from rrc_sim.iso_run import run_iso

    drives = drives or load_drives()
    _, ident = identified_case(c, spec, drives)
    runs = {}
    for name in controllers:
        nominal = for_scheme(c, name)
        a = run_iso(nominal, repetitions=repetitions, drives=drives)
        b = run_iso(model_from(nominal, ident), repetitions=repetitions, drives=drives)
        runs[name] = {
            "nominal": a.metrics,
            "identified": b.metrics,
            "faults": [f for f in (a.fault, b.fault) if f],
        }
    return {"identification": ident, "truth": c.parameters_record(drives), "runs": runs}


def residual_plot(ident: Identification, out_dir: str | Path) -> Path:
    """out_dir/identify_residuals.png: per joint the filtered left-hand side, the fit and the
    residual."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(7, 2, figsize=(12, 16), sharex=True)
    for row, (name, (t, y, fit)) in enumerate(ident.residuals.items()):
        e = ident.joints[row]
        axes[row, 0].plot(t, y, lw=0.8, label="L (T2 s+1)[N^2 Jm s g' + Ts]")
        axes[row, 0].plot(t, fit, lw=0.8, ls="--", label="fit")
        axes[row, 0].set_ylabel(f"{name}\nN m")
        axes[row, 1].plot(t, y - fit, lw=0.6, color="C3")
        axes[row, 1].set_title(
            f"residual rms {e.rms_residual_nm:.3g} N m; Kc x{e.kc_scale:.4f}, Fc "
            f"{e.coulomb_nm:.3g} N m",
            fontsize=8,
        )
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    fig.tight_layout()
    path = out / "identify_residuals.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
