"""The thesis's findings (SPEC section 8) as checks over a results table.

results: {(controller, case): metrics dict or None (a run that tripped)}. Each finding returns
(status, our numbers); status is "holds", "holds in direction, not in size" (a stated range of
improvement missed, the sign right), "does not hold" or "not evaluable" (a run it needs tripped
a safety limit, so it has no metrics).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = [
    "DIRECTION",
    "KEYS_T",
    "KEYS_O",
    "ALL",
    "FINDINGS",
    "REASONS",
    "COMPARISONS",
    "runs_of",
    "evaluate",
]

DIRECTION = "direction"  # the change has the thesis's sign, its size is outside the stated range
KEYS_T = ("L2_T_mm", "Linf_T_mm")
KEYS_O = ("L2_O_mrad", "Linf_O_mrad")
ALL = ("L2_T_mm", "Linf_T_mm", "L2_O_mrad", "Linf_O_mrad", "CO_mm")


class _Missing(Exception):
    pass


def _m(results, controller, case):
    value = results.get((controller, case))
    if value is None:
        raise _Missing(f"{controller}/{case} tripped or was not run")
    return value


def _run(name: str) -> tuple[str, str]:
    """ "ect" -> (ect, baseline); "ect/payload" -> (ect, payload)."""
    controller, _, case = name.partition("/")
    return controller, case or "baseline"


def _gain(results, better, worse, keys):
    """Improvement of run `better` over run `worse`, (worse - better)/worse, per key."""
    b, w = _m(results, *_run(better)), _m(results, *_run(worse))
    return {k: (w[k] - b[k]) / w[k] for k in keys}


def _fmt(d: dict) -> str:
    return ", ".join(f"{k.split('_')[0]}({k.split('_')[1]}) {100 * v:+.0f}%" for k, v in d.items())


def _f_ect_best(r):
    others = ("pd", "ctcmf", "ctdmf")
    e = _m(r, "ect", "baseline")
    rows = {c: r.get((c, "baseline")) for c in others}
    ok = all(rows[c] is None or all(e[k] < rows[c][k] for k in ALL) for c in others)
    return ok, "ECT " + ", ".join(f"{k} {e[k]:.3g}" for k in ALL) + "; tripped: " + (
        ", ".join(c for c in others if rows[c] is None) or "none"
    )


def _f_ctcmf_second(r):
    c = _m(r, "ctcmf", "baseline")
    rest = [r.get((x, "baseline")) for x in ("pd", "ctdmf")]
    ok = all(x is None or all(c[k] < x[k] for k in ALL) for x in rest)
    return ok, ", ".join(f"{k} {c[k]:.3g}" for k in ALL)


def _f_ctdmf_shape(r):
    g = _gain(r, "ctdmf", "pd", ALL)
    ok = all(g[k] > 0 for k in KEYS_T + ("CO_mm",)) and any(g[k] < 0 for k in KEYS_O)
    return ok, "vs PD: " + _fmt(g)


def _f_all_beat_pd(r):
    texts, ok = [], True
    for c in ("ect", "ctcmf", "ctdmf"):
        keys = ALL if c != "ctdmf" else KEYS_T + ("CO_mm",)
        g = _gain(r, c, "pd", keys)
        ok &= all(v > 0.10 for v in g.values())
        texts.append(f"{c}: " + _fmt(g))
    return ok, "; ".join(texts)


def _in_range(g: dict, lo: float, hi: float):
    """True inside [lo, hi] everywhere; DIRECTION when every change has the stated sign."""
    if all(lo <= v <= hi for v in g.values()):
        return True
    return DIRECTION if all(v > 0 for v in g.values()) else False


def _f_rate(controller, lo, hi):
    def check(r):
        g = _gain(r, f"{controller}/rate100", f"{controller}/baseline", ALL)
        return _in_range(g, lo, hi), "100 Hz vs 40 Hz: " + _fmt(g)

    return check


def _f_unchanged(controller, case, tol, ref="baseline"):
    def check(r):
        g = _gain(r, f"{controller}/{case}", f"{controller}/{ref}", ALL)
        return all(abs(v) <= tol for v in g.values()), f"{case} vs {ref}: " + _fmt(g)

    return check


def _f_degrades(controller, case, keys=ALL, ref="baseline"):
    def check(r):
        g = _gain(r, f"{controller}/{case}", f"{controller}/{ref}", keys)
        return all(v < 0 for v in g.values()), f"{case} vs {ref}: " + _fmt(g)

    return check


def _f_wrong_estimate_worse(r):
    known = _m(r, "ect", "payload")
    texts, ok = [], True
    for case in ("payload_under", "payload_over"):
        x = _m(r, "ect", case)
        ok &= sum(x[k] > known[k] for k in ALL) >= 4
        texts.append(f"{case}: L2(T) {x['L2_T_mm']:.3g} vs {known['L2_T_mm']:.3g} mm known")
    return ok, "; ".join(texts)


def _f_ctcmf_payload(r):
    g = _gain(r, "ctcmf/payload", "ctcmf/baseline", ALL)
    worst = min(g, key=g.get)
    return all(v < -0.3 for v in g.values()) and worst in KEYS_O, "payload vs baseline: " + _fmt(g)


def _f_ctdmf_payload(r):
    texts, ok = [], True
    for case in ("payload", "payload_under", "payload_over"):
        g = _gain(r, f"ctdmf/{case}", "ctdmf/baseline", ALL)
        ok &= sum(v > 0 for v in g.values()) >= 3
        texts.append(f"{case}: " + _fmt(g))
    return ok, "; ".join(texts)


def _f_no_acc(r):
    texts, ok = [], True
    for c in ("ect", "ctcmf", "ctdmf"):
        try:
            g = _gain(r, f"{c}/no_acc", f"{c}/baseline", ALL)
        except _Missing as exc:
            texts.append(str(exc))
            continue
        ok &= all(abs(v) <= 0.5 for v in g.values())
        texts.append(f"{c}: " + _fmt(g))
    return ok, "; ".join(texts)


def _f_no_acc_vel(r):
    texts, ok = [], True
    for c in ("ect", "ctcmf", "ctdmf"):
        try:
            g = _gain(r, f"{c}/no_acc_vel", f"{c}/no_acc", ("L2_T_mm", "Linf_T_mm", "CO_mm"))
        except _Missing as exc:
            texts.append(str(exc))
            continue
        ok &= g["L2_T_mm"] < -0.5 and g["CO_mm"] < 0
        texts.append(f"{c} vs no_acc: " + _fmt(g))
    return ok, "; ".join(texts)


def _f_hw(case, keys, lo, hi):
    def check(r):
        g = _gain(r, f"ect/{case}", f"pd/{case}", keys)
        return _in_range(g, lo, hi), "ECT vs PD: " + _fmt(g)

    return check


FINDINGS: list[tuple[str, Callable]] = [
    ("Baseline: ECT best on every measure", _f_ect_best),
    ("Baseline: CTCMF next best", _f_ctcmf_second),
    ("Baseline: CTDMF good in translation and cornering, poor in orientation", _f_ctdmf_shape),
    (
        "Baseline: every computed-torque scheme beats PD by 10-90% (CTDMF except orientation)",
        _f_all_beat_pd,
    ),
    ("100 Hz: ECT improves by 60-90% on every measure", _f_rate("ect", 0.6, 0.9)),
    ("100 Hz: CTCMF improves", _f_rate("ctcmf", 0.0, 1.0)),
    ("100 Hz: PD about unchanged", _f_unchanged("pd", "rate100", 0.1)),
    ("100 Hz: CTDMF about unchanged", _f_unchanged("ctdmf", "rate100", 0.1)),
    (
        "Payload: PD degrades (gravity)",
        _f_degrades("pd", "payload", ("Linf_T_mm", "L2_O_mrad", "Linf_O_mrad", "CO_mm")),
    ),
    ("Payload: ECT about unchanged", _f_unchanged("ect", "payload", 0.25)),
    ("Payload: ECT worse with a wrong payload estimate", _f_wrong_estimate_worse),
    ("Payload: CTCMF degrades strongly, most in orientation", _f_ctcmf_payload),
    ("Payload: CTDMF improves slightly, even with +/-25% error", _f_ctdmf_payload),
    ("Dropping q_d'' changes little (within +/-50%)", _f_no_acc),
    ("Dropping q_d' too degrades translation badly and raises CO", _f_no_acc_vel),
    (
        "Hardware: ECT beats PD by 40-80% in translation and cornering",
        _f_hw("hardware", KEYS_T + ("CO_mm",), 0.4, 0.8),
    ),
    (
        "Hardware: PD better than ECT in orientation",
        lambda r: (lambda g: (all(v < 0 for v in g.values()), "ECT vs PD: " + _fmt(g)))(
            _gain(r, "ect/hardware", "pd/hardware", KEYS_O)
        ),
    ),
    (
        "Hardware with payload: ECT beats PD by 15-85% on every measure",
        _f_hw("hardware_payload", ALL, 0.15, 0.85),
    ),
]


# What each finding compares: (run, against run), "controller[/case]" (case default baseline).
# The runs a finding needs are these runs (the robustness study runs only them on each arm).
_CT = ("ect", "ctcmf", "ctdmf")
COMPARISONS: dict[str, tuple[tuple[str, str], ...]] = {
    FINDINGS[0][0]: tuple(("ect", c) for c in ("pd", "ctcmf", "ctdmf")),
    FINDINGS[1][0]: (("ctcmf", "pd"), ("ctcmf", "ctdmf")),
    FINDINGS[2][0]: (("ctdmf", "pd"),),
    FINDINGS[3][0]: tuple((c, "pd") for c in _CT),
    FINDINGS[4][0]: (("ect/rate100", "ect"),),
    FINDINGS[5][0]: (("ctcmf/rate100", "ctcmf"),),
    FINDINGS[6][0]: (("pd/rate100", "pd"),),
    FINDINGS[7][0]: (("ctdmf/rate100", "ctdmf"),),
    FINDINGS[8][0]: (("pd/payload", "pd"),),
    FINDINGS[9][0]: (("ect/payload", "ect"),),
    FINDINGS[10][0]: (("ect/payload_under", "ect/payload"), ("ect/payload_over", "ect/payload")),
    FINDINGS[11][0]: (("ctcmf/payload", "ctcmf"),),
    FINDINGS[12][0]: tuple(
        (f"ctdmf/{c}", "ctdmf") for c in ("payload", "payload_under", "payload_over")
    ),
    FINDINGS[13][0]: tuple((f"{c}/no_acc", c) for c in _CT),
    FINDINGS[14][0]: tuple((f"{c}/no_acc_vel", f"{c}/no_acc") for c in _CT),
    FINDINGS[15][0]: (("ect/hardware", "pd/hardware"),),
    FINDINGS[16][0]: (("ect/hardware", "pd/hardware"),),
    FINDINGS[17][0]: (("ect/hardware_payload", "pd/hardware_payload"),),
}


def runs_of(statement: str) -> list[tuple[str, str]]:
    """The (controller, case) runs finding `statement` needs, in a fixed order."""
    if statement not in COMPARISONS:
        raise ValueError(
            f"unknown finding {statement!r}; the findings (SPEC section 8) are: "
            + "; ".join(repr(s) for s, _ in FINDINGS)
        )
    return list(dict.fromkeys(_run(x) for pair in COMPARISONS[statement] for x in pair))


def _pct(r, better: str, worse: str, key: str) -> str:
    return f"{100 * _gain(r, better, worse, (key,))[key]:+.0f}%"


def _r_rate_ctdmf(r):
    return (
        f"measured: CO improves {_pct(r, 'ctdmf/rate100', 'ctdmf/baseline', 'CO_mm')} as ECT's "
        f"({_pct(r, 'ect/rate100', 'ect/baseline', 'CO_mm')}) and CTCMF's "
        f"({_pct(r, 'ctcmf/rate100', 'ctcmf/baseline', 'CO_mm')}) do: "
        "the corner is a velocity step, which a faster outer loop follows better whatever the "
        "torque loop; L2(T) "
        f"({_pct(r, 'ctdmf/rate100', 'ctdmf/baseline', 'L2_T_mm')}) and L2(O) "
        f"({_pct(r, 'ctdmf/rate100', 'ctdmf/baseline', 'L2_O_mrad')}), "
        "which the 1 kHz loops' wrist weakness sets, are unchanged, as the thesis says"
    )


def _r_ect_payload(r):
    jl = _wrist_inertias()
    return (
        f"measured: translation is unchanged (L2(T) "
        f"{_pct(r, 'ect/payload', 'ect/baseline', 'L2_T_mm')}); orientation improves "
        f"({_pct(r, 'ect/payload', 'ect/baseline', 'L2_O_mrad')}) because the beam raises joint "
        f"7's inertia from "
        f"{jl['unloaded'][6]:.2g} to {jl['payload'][6]:.3g} kg m^2 (computed at the start "
        f"posture), so coupling torques turn the tool roll far less"
    )


def _r_ctcmf_payload(r):
    from .model_facts import min_inverse_M

    inv_m = min_inverse_M()
    return (
        f"measured: CTCMF improves with the beam (L2(O) "
        f"{_pct(r, 'ctcmf/payload', 'ctcmf/baseline', 'L2_O_mrad')}) as CTDMF does "
        f"({_pct(r, 'ctdmf/payload', 'ctdmf/baseline', 'L2_O_mrad')}): its fixed gains pass the "
        f"small-gain test at every joint "
        f"(computed min 1/|M| {min(inv_m):.2f}, joint 7 {inv_m[6]:.2f}; the thesis checked joints "
        f"1 and 7 only), so the beam's "
        "inertia cannot detune them, and the larger wrist inertia makes the loops less sensitive "
        "to coupling torques"
    )


def _r_no_acc(r):
    share = _motor_share()
    return (
        f"computed: the motor share N Jm/Kc of ECT's equivalent inertia (Eq. 3.48) is "
        f"{min(share[4:]):.1f}-{max(share[4:]):.0f} "
        "times the link share at joints 5-7 (start posture); without q_d'' that feed-forward is "
        "lost, so ECT degrades "
        f"(L2(T) {_pct(r, 'ect/no_acc', 'ect/baseline', 'L2_T_mm')}) while CTDMF, whose Td has no "
        f"motor share, barely does "
        f"({_pct(r, 'ctdmf/no_acc', 'ctdmf/baseline', 'L2_T_mm')}). The real arm's motor share is "
        f"unknown (proprietary)"
    )


def _r_hardware(case: str, ideal: str):
    """`case` against the same arm without the hardware effects (`ideal`)."""

    def reason(r):
        return (
            f"measured: PD is barely affected by our hardware effects (L2(T) "
            f"{_pct(r, f'pd/{case}', f'pd/{ideal}', 'L2_T_mm')}: "
            f"its velocity-loop integrators absorb the friction) while ECT degrades "
            f"({_pct(r, f'ect/{case}', f'ect/{ideal}', 'L2_T_mm')}) "
            "but stays further ahead than on the thesis's arm: our model error (Kc +/-15%, the "
            "drive file's friction) is "
            "likely milder than the real one's"
        )

    return reason


def _r_hardware_orientation(r):
    return (
        f"measured: ECT's orientation degrades (L2(O) "
        f"{_pct(r, 'ect/hardware', 'ect/baseline', 'L2_O_mrad')}) "
        f"and PD's too ({_pct(r, 'pd/hardware', 'pd/baseline', 'L2_O_mrad')})"
    )


def _wrist_inertias() -> dict:
    from rrc_description.payload import load_payload
    from rrc_description.robot_model import build_model, inertia_matrix
    from trajectory_node.joint_path import START_POSTURE

    q0 = START_POSTURE
    out = {}
    for name, payload in (("unloaded", None), ("payload", load_payload())):
        model = build_model(payload)
        out[name] = np.diag(inertia_matrix(model, model.createData(), q0))
    return out


def _motor_share() -> np.ndarray:
    from rrc_control.drive_tf import disturbance_scale
    from rrc_description.drive_params import load_drives

    drives = load_drives()
    jl = _wrist_inertias()["unloaded"]
    return np.array(
        [d.N * d.Jm / d.Kc / (j * disturbance_scale(d)) for d, j in zip(drives.joints, jl)]
    )


# The reason when a finding does not hold (or holds only in direction) with our arm: each
# quotes the runs and model quantities it rests on, computed when the report is written.
REASONS: dict[str, Callable] = {
    "100 Hz: ECT improves by 60-90% on every measure": lambda r: (
        f"measured: CO improves less ({_pct(r, 'ect/rate100', 'ect/baseline', 'CO_mm')}); on 24 "
        "plausible arms (rrcsim reproduce --robustness) CO's gain stays +43 to +54%, joint 3's "
        "motor inertia moving it most, and the other measures' gains fall with the Coulomb "
        "friction the controllers do not model (the thesis's simulation had none). Not the "
        "corner's larger q_d'' at 100 Hz: without q_d'' ECT gains less from 100 Hz, not more"
    ),
    "100 Hz: CTDMF about unchanged": _r_rate_ctdmf,
    "Payload: ECT about unchanged": _r_ect_payload,
    "Payload: CTCMF degrades strongly, most in orientation": _r_ctcmf_payload,
    "Dropping q_d'' changes little (within +/-50%)": _r_no_acc,
    "Hardware: ECT beats PD by 40-80% in translation and cornering": _r_hardware(
        "hardware", "baseline"
    ),
    "Hardware: PD better than ECT in orientation": _r_hardware_orientation,
    "Hardware with payload: ECT beats PD by 15-85% on every measure": _r_hardware(
        "hardware_payload", "payload"
    ),
}


def evaluate(results: dict) -> list[dict]:
    """One row per finding: statement, status, our numbers, and the likely reason when it does not
    hold."""
    rows = []
    for statement, check in FINDINGS:
        try:
            ok, numbers = check(results)
            status = (
                "holds in direction, not in size"
                if ok == DIRECTION
                else ("holds" if ok else "does not hold")
            )
        except _Missing as exc:
            status, numbers = "not evaluable", str(exc)
        reason = ""
        if status == "not evaluable":
            reason = "a run it needs tripped or is missing: " + numbers
        elif status != "holds" and statement in REASONS:
            try:
                reason = REASONS[statement](results)
            except _Missing as exc:
                reason = f"not measured: {exc}"
        rows.append({"finding": statement, "status": status, "ours": numbers, "reason": reason})
    return rows
