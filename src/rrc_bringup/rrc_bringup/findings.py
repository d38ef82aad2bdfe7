"""The thesis's findings (SPEC section 8) as checks over a results table.

results: {(controller, case): metrics dict or None (a run that tripped)}. Each finding returns
(status, our numbers); status is "holds", "holds in direction, not in size" (a stated range of
improvement missed, the sign right), "does not hold" or "not evaluable" (a run it needs tripped
a safety limit, so it has no metrics).
"""
from __future__ import annotations

from collections.abc import Callable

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
    """"ect" -> (ect, baseline); "ect/payload" -> (ect, payload)."""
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
    return ok, "ECT " + ", ".join(f"{k} {e[k]:.3g}" for k in ALL) + "; tripped: " + (", ".join(c for c in others if rows[c] is None) or "none")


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
    ("Baseline: every computed-torque scheme beats PD by 10-90% (CTDMF except orientation)", _f_all_beat_pd),
    ("100 Hz: ECT improves by 60-90% on every measure", _f_rate("ect", 0.6, 0.9)),
    ("100 Hz: CTCMF improves", _f_rate("ctcmf", 0.0, 1.0)),
    ("100 Hz: PD about unchanged", _f_unchanged("pd", "rate100", 0.1)),
    ("100 Hz: CTDMF about unchanged", _f_unchanged("ctdmf", "rate100", 0.1)),
    ("Payload: PD degrades (gravity)", _f_degrades("pd", "payload", ("Linf_T_mm", "L2_O_mrad", "Linf_O_mrad", "CO_mm"))),
    ("Payload: ECT about unchanged", _f_unchanged("ect", "payload", 0.25)),
    ("Payload: ECT worse with a wrong payload estimate", _f_wrong_estimate_worse),
    ("Payload: CTCMF degrades strongly, most in orientation", _f_ctcmf_payload),
    ("Payload: CTDMF improves slightly, even with +/-25% error", _f_ctdmf_payload),
    ("Dropping q_d'' changes little (within +/-50%)", _f_no_acc),
    ("Dropping q_d' too degrades translation badly and raises CO", _f_no_acc_vel),
    ("Hardware: ECT beats PD by 40-80% in translation and cornering", _f_hw("hardware", KEYS_T + ("CO_mm",), 0.4, 0.8)),
    ("Hardware: PD better than ECT in orientation", lambda r: (lambda g: (all(v < 0 for v in g.values()), "ECT vs PD: " + _fmt(g)))(_gain(r, "ect/hardware", "pd/hardware", KEYS_O))),
    ("Hardware with payload: ECT beats PD by 15-85% on every measure", _f_hw("hardware_payload", ALL, 0.15, 0.85)),
]


MF_REASON = ("the model-following runs trip at the wrist: joints 6 and 7 have link inertias (0.020, 1.6e-4 kg m^2, "
             "from the reference) far below their reflected rotor inertias (0.5, 0.25 kg m^2); the loops' disturbance "
             "response there (Fig. 4.8: Ts = -1.04 and -66 N m per N m) makes computed torque's gravity term count twice, "
             "and the fixed CTCMF gains are unstable from 1.5x joint 7's design inertia")
# The likely reason when a finding does not hold (or holds only in direction) with our arm.
REASONS = {
    "100 Hz: ECT improves by 60-90% on every measure":
        "CO improves less: at 100 Hz the backward-difference q_d'' at the corner is 2.5x larger (dv/hc), offsetting the faster loop",
    "Payload: ECT about unchanged":
        "translation is unchanged; orientation improves because the beam raises joint 7's inertia from 1.6e-4 to 1.5 kg m^2, "
        "so coupling torques move the tool roll far less",
    "Dropping q_d'' changes little (within +/-50%)":
        "ECT's equivalent inertia includes the motor share N Jm/Kc (Eq. 3.48), several times the link's at the wrist; "
        "without q_d'' that feed-forward is lost. The real arm's motor share is unknown (proprietary)",
    "Hardware: ECT beats PD by 40-80% in translation and cornering":
        "our hardware arm (Kc +/-15%, catalog-sized friction) stays closer to ECT's model than the real one did; PD is barely affected",
    "Hardware: PD better than ECT in orientation":
        "our wrist friction (2 and 1 N m) and Kc errors are small against ECT's wrist torques; the thesis's were likely larger",
    "Hardware with payload: ECT beats PD by 15-85% on every measure":
        "as for the hardware case without payload: our model error is milder than the real arm's",
}


def evaluate(results: dict) -> list[dict]:
    """One row per finding: statement, status, our numbers, and the likely reason when it does not hold."""
    rows = []
    for statement, check in FINDINGS:
        try:
            ok, numbers = check(results)
            status = "holds in direction, not in size" if ok == DIRECTION else ("holds" if ok else "does not hold")
        except _Missing as exc:
            status, numbers = "not evaluable", str(exc)
        reason = ""
        if status == "not evaluable":
            reason = MF_REASON if any(c in numbers for c in ("ctcmf", "ctdmf")) else "a run it needs is missing"
        elif status != "holds":
            reason = REASONS.get(statement, "")
        rows.append({"finding": statement, "status": status, "ours": numbers, "reason": reason})
    return rows
