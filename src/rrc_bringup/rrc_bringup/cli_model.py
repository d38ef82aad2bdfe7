"""rrcsim's commands about the arm's model: `model` (the description's check values and the
thesis's facts), `analyze` (the Chapter 3 figures) and `identify` (Kc and friction from a
recorded run, for --model-from). Each parser beside its command; PARSERS names them for cli."""

from __future__ import annotations

import sys
from pathlib import Path

from .cli_output import add_json_option, emit_json, say_on_stderr


def add_model_parser(sub) -> None:
    p = sub.add_parser(
        "model", help="robot description check values and the thesis's drive/torque-loop facts"
    )
    p.add_argument("--check", action="store_true", help="exit non-zero if any stated fact fails")
    add_json_option(p, help="write the facts as JSON to FILE or stdout")
    p.set_defaults(func=cmd_model)


def cmd_model(args) -> int:
    from rrc_studies.model_facts import facts

    numbers, checks = facts()
    numbers["checks"] = [
        {"name": c.name, "holds": bool(c.holds), "detail": c.detail} for c in checks
    ]
    quiet_table = args.json == "-"
    if not quiet_table:
        width = max(len(c.name) for c in checks)
        for c in checks:
            print(f"{'holds  ' if c.holds else 'FAILS  '} {c.name:<{width}}  {c.detail}")
        failed = [c for c in checks if not c.holds]
        print(f"\n{len(checks) - len(failed)} of {len(checks)} stated facts hold")
    emit_json(numbers, args.json)
    if args.check and any(not c.holds for c in checks):
        return 1
    return 0


def add_analyze_parser(sub) -> None:
    p = sub.add_parser("analyze", help="write the Chapter 3 analysis figures (PNG) and index.md")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=cmd_analyze)


def cmd_analyze(args) -> int:
    from rrc_studies.analysis import write_analysis

    paths = write_analysis(args.out, progress=say_on_stderr(False))
    print(f"wrote {len(paths)} files to {args.out} (see {Path(args.out) / 'index.md'})")
    return 0


def add_identify_parser(sub) -> None:
    p = sub.add_parser(
        "identify",
        help="per joint Kc factor, Coulomb and viscous friction (and the payload) from a recorded "
        "run",
        description="Least squares on the drive equations (SPEC 2-3; rrc_control.identification) "
        "from the bag's "
        "/joint_states (q, q', Ts) and /torque_command (Tc: an ECT or CTDMF run). The run must "
        "reverse every gear well above the friction smoothing and vary Tc - Ts apart from the "
        "gear "
        "rate (record one with `rrcsim bringup --controller ect --excitation --record DIR`); a "
        "bag "
        "that does not is refused (exit 1) naming joint, parameter and why.",
    )
    p.add_argument("bag")
    add_json_option(
        p, help="write {joint_i: {kc_scale, coulomb_nm, viscous_nm_s, ...}} to FILE or stdout"
    )
    p.add_argument(
        "--out", metavar="DIR", help="write the residual plot and identification.json into DIR"
    )
    p.add_argument(
        "--fit-motor-inertia",
        action="store_true",
        help="fit each motor's Jm too (default: the drive file's); the tool roll then refuses: "
        "only Kc/Jm is identifiable there",
    )
    p.set_defaults(func=cmd_identify)


def cmd_identify(args) -> int:
    from rrc_studies.identify import IdentificationError, identify_bag, residual_plot

    try:
        ident = identify_bag(args.bag, fit_motor_inertia=args.fit_motor_inertia)
    except IdentificationError as exc:
        print(f"rrcsim identify: refused: {exc}", file=sys.stderr)
        return 1
    record = ident.record()
    if args.json != "-":
        print(f"{args.bag}: {ident.samples} ticks")
        print(
            f"  {'joint':<8}{'Kc factor':>10} {'95% CI':>19}  {'Coulomb N m':>11} {'95% CI':>17}  "
            f"{'viscous N m s':>13}  {'R^2':>7}"
        )
        for j, e in enumerate(ident.joints):
            print(
                f"  joint_{j + 1:<2}{e.kc_scale:10.4f} "
                f"[{e.kc_scale_ci95[0]:8.4f},{e.kc_scale_ci95[1]:8.4f}]  "
                f"{e.coulomb_nm:11.3f} [{e.coulomb_nm_ci95[0]:7.3f},{e.coulomb_nm_ci95[1]:7.3f}]  "
                f"{e.viscous_nm_s:13.3f}  {e.fit_r2:7.4f}"
            )
        p = ident.payload
        print(
            "  payload: "
            + (
                f"{p['mass_kg']:.2f} kg [{p['mass_kg_ci95'][0]:.2f}, {p['mass_kg_ci95'][1]:.2f}]"
                if p.get("identified")
                else f"not identified ({p.get('reason')})"
            )
        )
    if args.out:
        path = residual_plot(ident, args.out)
        written = Path(args.out) / "identification.json"
        emit_json(record, str(written))
        say_on_stderr(args.json == "-")(f"wrote {path} and {written}")
    emit_json(record, args.json)
    return 0


PARSERS = {
    "model": add_model_parser,
    "analyze": add_analyze_parser,
    "identify": add_identify_parser,
}
SELF_PARSING = {}  # none of these parses its own options
