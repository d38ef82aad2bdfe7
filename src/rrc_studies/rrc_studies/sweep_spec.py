"""A sweep's specification (`rrcsim sweep SPEC.yaml`): what is varied, how it is drawn, and the
Case value each run is (issue 12). Validation only and sampling; running is `sweep.py`'s.

SPEC (YAML), every key checked, every error naming it:

    name: chapter5                  # optional, default the file's stem
    controllers: [pd, ect, ctcmf, ctdmf]
    base: hardware                  # a named case, or {case: NAME, <Case field>: value, ...}
    repetitions: 5                  # circle repetitions per run
    samples: 500                    # random draws (each run under every grid point)
    seed: 12
    parameters:                     # each: a grid (list, or {grid: [...]}) or a distribution
      kc_factor: {uniform: {low: 0.8, high: 1.2}}     # real Kc / the drive file's, per joint
      friction_scale: {uniform: {low: 0.0, high: 2.0}}
      payload_mass_kg: [12.2]
      payload_estimate_error: {normal: {mean: 0, std: 0.1, low: -0.25, high: 0.25}}
      kp: {controllers: [ect, ctcmf, ctdmf], grid: [100, 200, 400]}
      kd: {controllers: [ect], grid: [10, 20]}
      command_rate_hz: [40, 100]

Samples: `samples` random draws x the grid's points; sample k is draw k // G at grid point
k % G (G points), so more samples only append. A draw's value of each parameter comes from
numpy's Generator seeded by (seed, draw, the parameter's name): it depends on nothing else (not
on scheduling, nor on the other parameters). Each sample runs under every controller (paired).

Mapping to Case fields: kc_factor -> kc_scale (7 independent draws; a grid value is a number for
every joint or a list of 7); friction_scale -> friction_scale; payload_mass_kg -> payload_scale =
mass / the beam's (its shape kept; the controllers know it unless payload_estimate_error is
varied too); payload_estimate_error e -> payload_estimate_scale = payload_scale (1 + e); kp, kd ->
kp, kd of the controllers they name (PD's kp is in 1/s,
CT/ECT's in 1/s^2: one entry never mixes them; a list of entries gives each family its own);
command_rate_hz -> hc_s = 1/rate (a grid of whole plant ticks).

The findings' robustness study (`rrcsim reproduce --robustness`, config/sweeps/findings.yaml)
varies the unknowns the thesis does not state: jm_factor -> jm_scale and kf_factor -> kf_scale
(the arm's motor inertia and drive stiffness per joint, known to the controllers as in the
thesis's simulation; `joints: [..]` draws only those joints, a list of entries gives each set of
joints its own range), motor_inertia_estimate_error e -> model_jm_scale = 1 + e (the
controllers' Jm: ECT's N Jm/Kc feed-forward; `controllers: [..]` says whose), path_speed_m_s ->
speed_m_s. `findings: [statement, ...]` (SPEC section 8, rrc_studies.findings) makes each drawn
arm run every (controller, named case) those findings compare (`controllers` is then derived);
`cases: {case: [controller, ...]}` (or a list of cases: every controller) names the runs
directly. Their run ids are sample/controller/case. With runs, a parameter's entry may name
`cases: [..]`: only those named cases' runs take its draw (its label gains `[case,...]`), and a
list of entries gives each set of cases its own range; an entry without `cases` beside them
takes the other runs (its label, hence its draws, unchanged). The findings' spec draws the real
arm's kc_factor and friction_scale this way on the Chapter 5 hardware runs only.
"""

from __future__ import annotations

import hashlib
import json
import math
import zlib
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml
from scipy.special import ndtr, ndtri

from arm_sim_node.plant import PlantConfig
from rrc_control.case import CASES, SETTABLE, Case, case, with_settings
from rrc_control.schemes import CONTROLLERS, SCHEMES
from rrc_description.payload import load_payload

__all__ = [
    "SpecError",
    "Dimension",
    "Parameter",
    "SweepSpec",
    "load_spec",
    "parse_spec",
    "PARAMETERS",
]

TOP_KEYS = (
    "name",
    "description",
    "controllers",
    "base",
    "repetitions",
    "samples",
    "seed",
    "parameters",
    "identify",
    "cases",
    "findings",
)
# name -> (lower bound, bound included, what it is); the domain every value and bound must lie in
PARAMETERS = {
    "kc_factor": (0.0, False, "real Kc / the drive file's, per joint (-> kc_scale)"),
    "friction_scale": (0.0, True, "x the drive file's Coulomb friction"),
    "payload_mass_kg": (
        0.0,
        True,
        "mass of the beam at tool0, kg (-> payload_scale = mass / the beam's)",
    ),
    "payload_estimate_error": (-1.0, True, "the controllers' payload model / the real one - 1"),
    "kp": (0.0, False, "position gain (PD: 1/s, CT/ECT: 1/s^2)"),
    "kd": (0.0, False, "velocity gain, 1/s (CT/ECT)"),
    "command_rate_hz": (
        0.0,
        False,
        "the motion controller's rate (-> hc_s = 1/rate), whole plant ticks",
    ),
    "jm_factor": (
        0.0,
        False,
        "the arm's motor rotor inertia Jm / the drive file's, per joint (-> jm_scale; known to "
        "the controllers)",
    ),
    "kf_factor": (
        0.0,
        False,
        "the arm's drive stiffness Kf (Bf with it) / the drive file's, per joint (-> kf_scale; "
        "known to the controllers)",
    ),
    "motor_inertia_estimate_error": (
        -1.0,
        False,
        "the controllers' motor inertia / the arm's - 1 (-> model_jm_scale: ECT's N Jm/Kc "
        "feed-forward)",
    ),
    "path_speed_m_s": (0.0, False, "the ISO path's tool speed, m/s (-> speed_m_s)"),
}
GAINS = ("kp", "kd")
# parameters whose `controllers: [..]` says which controllers' runs they change
SCOPED = GAINS + ("motor_inertia_estimate_error",)
# parameters drawn per joint (`joints: [..]`: only those), with the Case field they set
PER_JOINT = {"kc_factor": "kc_scale", "jm_factor": "jm_scale", "kf_factor": "kf_scale"}
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std", "low", "high")}


@lru_cache(maxsize=1)
def _beam_mass_kg() -> float:
    return load_payload().mass_kg


class SpecError(ValueError):
    """A sweep specification that cannot be used; the message names the key."""


@dataclass(frozen=True)
class Dimension:
    """One varied number: a grid (values) or a distribution (kind, args) of parameter `parameter`.
    `label` names its column (sampled.<label>); joint is 1..7 for a kc_factor component."""

    label: str
    parameter: str
    values: tuple | None = None
    kind: str | None = None
    args: tuple[float, ...] = ()
    controllers: tuple[str, ...] = ()
    joint: int | None = None
    scoped: bool = False  # True: only the runs of `controllers` take it
    cases: tuple[str, ...] = ()  # non-empty: only the runs of these named cases take it

    def applies(self, controller: str, case_name: str | None) -> bool:
        """Whether run (controller, named case) takes this dimension's value."""
        if self.scoped and controller not in self.controllers:
            return False
        return not self.cases or case_name in self.cases

    def draw(self, seed: int, draw: int) -> float:
        """This dimension's value in random draw `draw` (depends only on seed, draw and label)."""
        rng = np.random.Generator(
            np.random.PCG64(
                np.random.SeedSequence(seed, spawn_key=(draw, zlib.crc32(self.label.encode())))
            )
        )
        if self.kind == "uniform":
            low, high = self.args
            return float(rng.uniform(low, high))
        mean, std, low, high = (
            self.args
        )  # a normal cut to [low, high] by its inverse CDF (one draw)
        a, b = ndtr((low - mean) / std), ndtr((high - mean) / std)
        return float(min(max(mean + std * ndtri(a + (b - a) * rng.uniform()), low), high))


@dataclass(frozen=True)
class Parameter:
    """A spec parameter: its dimensions (7 for kc_factor drawn per joint, else 1)."""

    name: str
    dimensions: tuple[Dimension, ...]


@dataclass(frozen=True)
class SweepSpec:
    name: str
    controllers: tuple[str, ...]
    base_case: str
    base_settings: dict
    repetitions: int
    samples: int
    seed: int
    parameters: tuple[Parameter, ...]
    text: str = ""
    description: str = ""
    # identify the controllers' model on each sampled arm first (issue 14): an ECT excitation
    # run, identified from its signals, then the ISO run with the identified model
    identify: bool = False
    # (controller, named case) of each run of a drawn arm; empty: every controller on the base
    runs: tuple[tuple[str, str], ...] = ()
    findings: tuple[str, ...] = ()  # the SPEC 8 findings the runs are for (robustness study)

    @property
    def run_keys(self) -> list[tuple[str, str | None]]:
        """(controller, case name or None: the base) of each run of one sample, in plan order."""
        return list(self.runs) if self.runs else [(c, None) for c in self.controllers]

    @property
    def dimensions(self) -> tuple[Dimension, ...]:
        return tuple(d for p in self.parameters for d in p.dimensions)

    @property
    def grid(self) -> list[dict[str, object]]:
        """The grid's points, {label: value} each (one empty point without grids); the first
        grid dimension varies slowest."""
        points = [{}]
        for d in self.dimensions:
            if d.values is not None:
                points = [dict(p, **{d.label: v}) for p in points for v in d.values]
        return points

    @property
    def n_samples(self) -> int:
        return self.samples * len(self.grid)

    def with_samples(self, samples: int) -> "SweepSpec":
        if not (isinstance(samples, int) and samples >= 1):
            raise SpecError(f"--samples: must be an integer >= 1, got {samples!r}")
        return SweepSpec(**{**self.__dict__, "samples": samples})

    def fingerprint(self) -> str:
        """What makes two sweeps' rows the same runs (everything but the number of samples)."""
        record = {
            "controllers": self.controllers,
            "base": [self.base_case, self.base_settings],
            "repetitions": self.repetitions,
            "seed": self.seed,
            "identify": self.identify,
            "dimensions": [  # (a dimension without `cases` keeps its fingerprint)
                [d.label, d.values, d.kind, d.args, d.controllers] + ([d.cases] if d.cases else [])
                for d in self.dimensions
            ],
        }
        if self.runs:  # (a spec without them keeps its fingerprint)
            record["runs"] = self.runs
        return hashlib.sha256(
            json.dumps(record, sort_keys=True, default=list).encode()
        ).hexdigest()[:16]

    def sample(self, k: int) -> dict[str, object]:
        """Sample k's value of every dimension ({label: value}; a grid's kc_factor may be 7
        values)."""
        grid = self.grid
        draw, point = divmod(k, len(grid))
        out = {}
        for d in self.dimensions:
            out[d.label] = (
                grid[point][d.label] if d.values is not None else d.draw(self.seed, draw)
            )
        return out

    def base(self, controller: str, case_name: str | None = None) -> Case:
        """The base case under `controller` (the named case, then the spec's base settings)."""
        return with_settings(case(case_name or self.base_case, controller), self.base_settings)

    def case_of(self, k: int, controller: str, case_name: str | None = None) -> Case:
        """The Case of run (sample k, controller[, named case of a spec with runs])."""
        base = self.base(controller, case_name)
        values = self.sample(k)
        changes: dict[str, object] = {}
        vectors = {f: list(getattr(base, f)) for f in PER_JOINT.values()}
        payload_scale = base.payload_scale
        error = None
        for d in self.dimensions:
            v = values[d.label]
            if not d.applies(controller, case_name or self.base_case):
                continue
            if d.parameter in PER_JOINT:
                vec = vectors[PER_JOINT[d.parameter]]
                if d.joint is None:  # a grid's point: 7 factors
                    vec[:] = [float(x) for x in v]
                else:
                    vec[d.joint - 1] = float(v)
                changes[PER_JOINT[d.parameter]] = tuple(vec)
            elif d.parameter == "motor_inertia_estimate_error":
                changes["model_jm_scale"] = (1.0 + float(v),) * 7
            elif d.parameter == "path_speed_m_s":
                changes["speed_m_s"] = float(v)
            elif d.parameter == "friction_scale":
                changes["friction_scale"] = float(v)
            elif d.parameter == "payload_mass_kg":
                payload_scale = float(v) / _beam_mass_kg()
                changes["payload_scale"] = payload_scale
                changes.setdefault("payload_estimate_scale", payload_scale)
            elif d.parameter == "payload_estimate_error":
                error = float(v)
            elif d.parameter in GAINS:
                changes[d.parameter] = float(v)
            elif d.parameter == "command_rate_hz":
                changes["hc_s"] = 1.0 / float(v)
        if error is not None:
            changes["payload_estimate_scale"] = payload_scale * (1.0 + error)
        c = with_settings(base, changes)
        where = f"/{case_name}" if case_name else ""
        return replace(
            c,
            name=f"{self.name}/{k}{where}",
            description=f"sweep {self.name}, sample {k}{where}",
        )

    def sampled_columns(
        self, k: int, controller: str, case_name: str | None = None
    ) -> dict[str, float]:
        """Sample k's drawn numbers as columns (a number the run does not take: NaN)."""
        out = {}
        for d, v in zip(self.dimensions, self.sample(k).values()):
            if not d.applies(controller, case_name or self.base_case):
                v = math.nan
            if isinstance(v, (list, tuple)):
                for j, x in enumerate(v, 1):
                    out[f"{d.label}_{j}"] = float(x)
            else:
                out[d.label] = float(v)
        return out

    def sampled_labels(self) -> list[str]:
        return list(self.sampled_columns(0, self.controllers[0]))


def load_spec(path: Path | str) -> SweepSpec:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SpecError(f"{path}: cannot read: {exc.strerror}") from None
    return parse_spec(text, path.stem, str(path))


def parse_spec(text: str, default_name: str = "sweep", where: str = "spec") -> SweepSpec:
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SpecError(f"{where}: not YAML: {exc}") from None
    if not isinstance(raw, dict):
        raise SpecError(f"{where}: must be a mapping with keys {', '.join(TOP_KEYS)}")

    def fail(key: str, msg: str):
        raise SpecError(f"{where}: {key}: {msg}")

    unknown = [k for k in raw if k not in TOP_KEYS]
    if unknown:
        fail(str(unknown[0]), f"unknown key; the keys are {', '.join(TOP_KEYS)}")
    runs, findings = _runs(raw, fail)
    if runs:  # the runs name their controllers
        if "controllers" in raw:
            fail("controllers", "given by `findings` or `cases`: leave it out")
        raw = dict(raw, controllers=list(dict.fromkeys(c for c, _ in runs)))
    for key in ("controllers", "seed"):
        if key not in raw:
            fail(key, "required")
    name = raw.get("name", default_name)
    if not isinstance(name, str) or not name or any(ch in name for ch in " /\\"):
        fail("name", f"must be a word without spaces or slashes, got {name!r}")
    controllers = raw["controllers"]
    if not isinstance(controllers, list) or not controllers:
        fail("controllers", f"must be a non-empty list of {', '.join(CONTROLLERS)}")
    for i, c in enumerate(controllers):
        if c not in CONTROLLERS:
            fail(
                f"controllers[{i}]",
                f"unknown controller {c!r}; choose from {', '.join(CONTROLLERS)}",
            )
    if len(set(controllers)) != len(controllers):
        fail("controllers", "lists a controller twice")
    controllers = tuple(controllers)

    base = raw.get("base", "baseline")
    settings = {}
    if isinstance(base, dict):
        settings = {k: v for k, v in base.items() if k != "case"}
        base_name = base.get("case", "baseline")
        for k in settings:
            if k not in SETTABLE:
                fail(f"base.{k}", f"not a case field; choose from case, {', '.join(SETTABLE)}")
    else:
        base_name = base
    if base_name not in CASES:
        fail(
            "base" if not isinstance(base, dict) else "base.case",
            f"unknown case {base_name!r}; choose from {', '.join(CASES)}",
        )
    if runs and base_name != "baseline":
        fail(
            "base" if not isinstance(base, dict) else "base.case",
            f"with `findings` or `cases` each run's named case is its own: base may only set "
            f"fields (on baseline), got case {base_name!r}",
        )
    for c, k in runs or [(c, base_name) for c in controllers]:
        try:
            with_settings(case(k, c), settings)
        except ValueError as exc:
            fail("base", f"{c}/{k}: {exc}")

    def integer(key: str, default, low: int):
        v = raw.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            fail(key, f"must be an integer >= {low}, got {v!r}")
        return v

    repetitions = integer("repetitions", 5, 1)
    samples = integer("samples", 1, 1)
    seed = integer("seed", None, 0)
    params_raw = raw.get("parameters") or {}
    if not isinstance(params_raw, dict):
        fail("parameters", f"must be a mapping of {', '.join(PARAMETERS)}")
    parameters = []
    for pname, entry in params_raw.items():
        if pname not in PARAMETERS:
            fail(f"parameters.{pname}", f"unknown parameter; choose from {', '.join(PARAMETERS)}")
        entries = (
            entry
            if (
                (pname in SCOPED or pname in PER_JOINT or runs)
                and isinstance(entry, list)
                and entry
                and isinstance(entry[0], dict)
            )
            else [entry]
        )
        dims = []
        taken: set[str] = set()
        run_cases = tuple(dict.fromkeys(k for _, k in runs))
        for i, e in enumerate(entries):
            key = f"parameters.{pname}" + (f"[{i}]" if len(entries) > 1 else "")
            new = _dimensions(pname, e, key, controllers, len(entries) > 1, fail, run_cases)
            dims += new
            for c in new[-1].controllers:
                if c in taken:
                    fail(key, f"controller {c} already has a {pname} entry")
                taken.add(c)
        labels = [d.label for d in dims]
        if len(set(labels)) != len(labels):
            fail(
                f"parameters.{pname}",
                "two entries draw the same joint"
                if pname in PER_JOINT
                else "two entries draw for the same runs: tell them apart by controllers or cases",
            )
        dims = _rest_of_the_cases(dims, run_cases, f"parameters.{pname}", fail)
        parameters.append(Parameter(pname, tuple(dims)))
    if "payload_estimate_error" in params_raw and "payload_mass_kg" not in params_raw:
        scales = {case(base_name, c).payload_scale for c in controllers}
        if scales == {0.0} and settings.get("payload_scale", 0) == 0:
            fail(
                "parameters.payload_estimate_error",
                "the base case has no payload: vary payload_mass_kg too, or base a case with one",
            )
    identify = raw.get("identify", False)
    if not isinstance(identify, bool):
        fail("identify", f"must be true or false, got {identify!r}")
    spec = SweepSpec(
        name,
        controllers,
        base_name,
        settings,
        repetitions,
        samples,
        seed,
        tuple(parameters),
        text,
        str(raw.get("description", "")),
        identify,
        runs,
        findings,
    )
    # every value the spec can give makes a valid Case (grid points; a draw's bounds)
    for c, cn in spec.run_keys:
        for k in range(len(spec.grid)):
            try:
                spec.case_of(k, c, cn)
            except ValueError as exc:
                fail("parameters", f"grid point {k} under {c}: {exc}")
    return spec


def _runs(raw: dict, fail) -> tuple[tuple[tuple[str, str], ...], tuple[str, ...]]:
    """The (controller, case) runs of each drawn arm from `findings` or `cases` (else none)."""
    if "findings" in raw and "cases" in raw:
        fail("cases", "give `findings` or `cases`, not both")
    if "findings" in raw:
        from .findings import runs_of

        items = raw["findings"]
        if not isinstance(items, list) or not items or not all(isinstance(x, str) for x in items):
            fail("findings", "must be a non-empty list of findings (SPEC section 8 statements)")
        runs: list[tuple[str, str]] = []
        for i, statement in enumerate(items):
            try:
                runs += runs_of(statement)
            except ValueError as exc:
                fail(f"findings[{i}]", str(exc))
        return tuple(dict.fromkeys(runs)), tuple(items)
    if "cases" not in raw:
        return (), ()
    cases = raw["cases"]
    if isinstance(cases, list):
        every = raw.get("controllers")
        if not isinstance(every, list) or not every:
            fail("cases", "a list of cases runs under `controllers`: give them")
        cases = {k: every for k in cases}
        raw.pop("controllers")
    if not isinstance(cases, dict) or not cases:
        fail("cases", "must be a list of named cases or a mapping case -> [controller, ...]")
    runs = []
    for k, cs in cases.items():
        if k not in CASES:
            fail(f"cases.{k}", f"unknown case; choose from {', '.join(CASES)}")
        if not isinstance(cs, list) or not cs:
            fail(f"cases.{k}", "must be a non-empty list of controllers")
        for c in cs:
            if c not in CONTROLLERS:
                fail(
                    f"cases.{k}", f"unknown controller {c!r}; choose from {', '.join(CONTROLLERS)}"
                )
            runs.append((c, k))
    return tuple(dict.fromkeys(runs)), ()


def _rest_of_the_cases(dims: list, run_cases: tuple, key: str, fail) -> list:
    """An entry without `cases` beside entries with them (the same joint) takes the other runs'
    cases; no case may be in two entries of the same joint."""
    cased: dict[str, set[str]] = {}
    for d in dims:
        base = d.label.removesuffix(f"[{','.join(d.cases)}]") if d.cases else d.label
        for c in d.cases:
            if c in cased.setdefault(base, set()):
                fail(key, f"case {c} is in two entries for {base}")
            cased[base].add(c)
    out = []
    for d in dims:
        if not d.cases and cased.get(d.label):
            rest = tuple(c for c in run_cases if c not in cased[d.label])
            if not rest:
                fail(key, f"the entry without `cases` for {d.label} is left no runs")
            d = replace(d, cases=rest)
        out.append(d)
    return out


def _number(v, key: str, fail) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        fail(key, f"must be a finite number, got {v!r}")
    return float(v)


def _in_domain(pname: str, v: float, key: str, fail) -> None:
    low, closed, what = PARAMETERS[pname]
    if v < low or (v == low and not closed):
        fail(
            key,
            f"{v!r} is out of range: {pname} ({what}) must be {'>=' if closed else '>'} {low:g}",
        )


def _dimensions(
    pname: str, entry, key: str, controllers, several: bool, fail, run_cases=()
) -> list[Dimension]:
    if isinstance(entry, list):
        entry = {"grid": entry}
    if not isinstance(entry, dict):
        fail(key, "must be a list (a grid) or a mapping with one of grid, uniform, normal")
    allowed = (
        ("grid", *DISTRIBUTIONS)
        + (("controllers",) if pname in SCOPED else ())
        + (("joints",) if pname in PER_JOINT else ())
        + (("cases",) if run_cases else ())
    )
    for k in entry:
        if k not in allowed:
            fail(f"{key}.{k}", f"unknown key; choose from {', '.join(allowed)}")
    kinds = [k for k in ("grid", *DISTRIBUTIONS) if k in entry]
    if len(kinds) != 1:
        fail(key, "needs exactly one of grid, uniform, normal")
    kind = kinds[0]
    applies: tuple[str, ...] = ()
    label = pname
    if pname in SCOPED:
        applies = entry.get("controllers", controllers)
        ckey = f"{key}.controllers"
        if not isinstance(applies, (list, tuple)) or not applies:
            fail(ckey, "must be a non-empty list of the sweep's controllers")
        applies = tuple(applies)
        for c in applies:
            if c not in controllers:
                fail(
                    ckey, f"{c!r} is not one of the sweep's controllers ({', '.join(controllers)})"
                )
        if several:
            label = f"{pname}[{','.join(applies)}]"
    cases: tuple[str, ...] = ()
    if "cases" in entry:
        cases = entry["cases"]
        cskey = f"{key}.cases"
        if not isinstance(cases, list) or not cases or len(set(cases)) != len(cases):
            fail(cskey, f"must be a list of distinct cases of the spec's runs, got {cases!r}")
        for c in cases:
            if c not in run_cases:
                fail(cskey, f"{c!r} is not a case of the spec's runs ({', '.join(run_cases)})")
        cases = tuple(cases)
        suffix = f"[{','.join(cases)}]"
    else:
        suffix = ""
    label += suffix
    joints = tuple(range(1, 8))
    if "joints" in entry:
        joints = entry["joints"]
        jkey = f"{key}.joints"
        if kind == "grid":
            fail(jkey, "a grid gives 7 factors (one per joint): `joints` is for a distribution")
        if (
            not isinstance(joints, list)
            or not joints
            or not all(
                isinstance(j, int) and not isinstance(j, bool) and 1 <= j <= 7 for j in joints
            )
            or len(set(joints)) != len(joints)
        ):
            fail(jkey, f"must be a list of distinct joints 1..7, got {joints!r}")
        joints = tuple(joints)
    if pname in GAINS:
        laws = {SCHEMES[c].law == "pd" for c in applies}
        if len(laws) > 1:
            fail(
                ckey if "controllers" in entry else key,
                "mixes PD (kp in 1/s) and CT/ECT (kp in 1/s^2); give each family its own entry (a "
                "list of entries with controllers)",
            )
        if pname == "kd" and "pd" in applies:
            fail(
                ckey if "controllers" in entry else key,
                "PD has no kd (its velocity loop is analog); name only CT/ECT controllers",
            )
    if kind == "grid":
        values = entry["grid"]
        if not isinstance(values, list) or not values:
            fail(f"{key}.grid", "must be a non-empty list")
        out = []
        for i, v in enumerate(values):
            vkey = f"{key}.grid[{i}]"
            if pname in PER_JOINT and isinstance(v, list):
                if len(v) != 7:
                    fail(vkey, f"must be one number or 7 (one per joint), got {len(v)}")
                vec = tuple(_number(x, f"{vkey}[{j}]", fail) for j, x in enumerate(v))
                for j, x in enumerate(vec):
                    _in_domain(pname, x, f"{vkey}[{j}]", fail)
                out.append(vec)
                continue
            x = _number(v, vkey, fail)
            _in_domain(pname, x, vkey, fail)
            if pname in PER_JOINT:  # one factor for every joint
                out.append((x,) * 7)
                continue
            if pname == "command_rate_hz":
                tick = PlantConfig().dt_s
                ticks = 1.0 / (x * tick)
                if abs(ticks - round(ticks)) > 1e-9 * ticks:
                    fail(
                        vkey,
                        f"{x:g} Hz: the period 1/rate = {1 / x:g} s must be a whole number of "
                        f"plant ticks ({tick:g} s)",
                    )
            out.append(x)
        if len(set(out)) != len(out):
            fail(f"{key}.grid", "lists a value twice")
        return [
            Dimension(
                label,
                pname,
                values=tuple(out),
                controllers=applies,
                scoped=pname in SCOPED,
                cases=cases,
            )
        ]
    if pname == "command_rate_hz":
        fail(
            f"{key}.{kind}",
            "the command rate takes a grid of whole plant ticks, not a distribution",
        )
    args = entry[kind]
    dkey = f"{key}.{kind}"
    names = DISTRIBUTIONS[kind]
    if not isinstance(args, dict):
        fail(dkey, f"must be a mapping with {', '.join(names)}")
    for k in args:
        if k not in names:
            fail(f"{dkey}.{k}", f"unknown key; choose from {', '.join(names)}")
    low_d, closed, what = PARAMETERS[pname]
    if kind == "uniform":
        for k in names:
            if k not in args:
                fail(f"{dkey}.{k}", "required")
        low, high = (_number(args[k], f"{dkey}.{k}", fail) for k in names)
        values = (low, high)
    else:
        for k in ("mean", "std"):
            if k not in args:
                fail(f"{dkey}.{k}", "required")
        mean = _number(args["mean"], f"{dkey}.mean", fail)
        std = _number(args["std"], f"{dkey}.std", fail)
        if std <= 0:
            fail(f"{dkey}.std", f"must be > 0, got {std!r}")
        if "low" not in args and not (low_d == -math.inf):
            fail(
                f"{dkey}.low",
                f"required: {pname} ({what}) must be {'>=' if closed else '>'} {low_d:g}",
            )
        low = _number(args["low"], f"{dkey}.low", fail)
        high = _number(args["high"], f"{dkey}.high", fail) if "high" in args else math.inf
        values = (mean, std, low, high)
    if not low < high:
        fail(f"{dkey}.high", f"must be > low ({low!r}), got {high!r}")
    _in_domain(pname, low, f"{dkey}.low", fail)
    if pname in PER_JOINT:
        return [
            Dimension(f"{pname}_{j}{suffix}", pname, kind=kind, args=values, joint=j, cases=cases)
            for j in joints
        ]
    return [
        Dimension(
            label,
            pname,
            kind=kind,
            args=values,
            controllers=applies,
            scoped=pname in SCOPED,
            cases=cases,
        )
    ]
