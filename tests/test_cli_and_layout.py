"""The rrcsim command and the package layout."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Bottom-up: each package imports only packages listed before it (the layering, tested):
# the library (description, control, ROS helpers), one package per hardware block, the headless
# simulator, bags, the studies on the simulator, and bring-up (the graph's tooling and the
# `rrcsim` command, which dispatches to everything) on top.
PACKAGES = (
    "rrc_description",
    "rrc_control",
    "rrc_ros",
    "torque_loop_node",
    "arm_sim_node",
    "ct_controller_node",
    "trajectory_node",
    "metrics_node",
    "rrc_sim",
    "rrc_bags",
    "rrc_studies",
    "rrc_bringup",
)


def _rrcsim(*args, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )


def test_model_check_json_has_the_facts_and_exit_code_follows_them():
    run = _rrcsim("model", "--check", "--json", "-")
    facts = json.loads(run.stdout)
    assert len(facts["inertia_diag"]["nominal"]) == 7 and len(facts["inertia_diag"]["zero"]) == 7
    assert set(facts["gravity"]) == {"zero", "shoulder", "shoulder_elbow"}
    assert set(facts["drive_pole_limit"]) == {f"joint_{i}" for i in range(1, 8)}
    re1, im1 = facts["drive_pole_limit"]["joint_1"]
    assert abs(re1 + 12) < 0.6 and abs(im1 - 154) < 7.7
    lo, hi = facts["link_damping_ratio_joint_1"]
    assert lo < hi < 0
    assert facts["torque_loop_stable_all_inertias"] is True
    assert 300 <= facts["torque_loop_bandwidth_rad_s"]["joint_1"] <= 500
    assert set(facts["model_following_min_inv_M"]) == {f"joint_{i}" for i in range(1, 8)}
    failed = [c["name"] for c in facts["checks"] if not c["holds"]]
    assert run.returncode == (1 if failed else 0)
    assert failed == []


def test_model_without_check_prints_a_table_and_succeeds():
    run = _rrcsim("model")
    assert run.returncode == 0
    assert "12 of 12 stated facts hold" in run.stdout


def test_analyze_writes_every_figure_and_an_index(tmp_path):
    run = _rrcsim("analyze", "--out", str(tmp_path))
    assert run.returncode == 0, run.stderr
    index = (tmp_path / "index.md").read_text()
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    for fig in (
        "3_06",
        "3_07",
        "3_09",
        "3_10",
        "3_11",
        "3_15",
        "3_16",
        "3_18",
        "3_19",
        "3_20",
        "3_21",
        "3_22",
        "3_23",
        "4_08",
        "4_17",
    ):
        assert any(f"fig_{fig}" in name for name in pngs), fig
    # each scheme's step responses, in this order in the index, and the DC-gain table
    steps = [f"step_{scheme}.png" for scheme in ("pd", "ect", "ctcmf", "ctdmf")]
    assert [n for n in steps if n in pngs] == steps
    assert sorted(steps, key=index.index) == steps
    for name in steps:
        assert (tmp_path / name).stat().st_size > 20_000
    assert "dc_gains.csv" in index and (tmp_path / "dc_gains.csv").exists()
    assert "## DC gain of each scheme's torque or velocity loop" in index
    for name in pngs:
        assert name in index
        assert (tmp_path / name).stat().st_size > 10_000
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_json_keys():
    run = _rrcsim("bench", "--duration", "0.3", "--lanes", "1", "3", "--json", "-")
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["plant_rtf"] > 0 and out["rhs_us"] > 0
    assert out["kernels_load_s"] > 0 and list(out)[0] == "kernels_load_s"  # loaded first, apart
    assert set(out["closed_loop_rtf"]) == {"pd", "ect", "ctcmf", "ctdmf"}
    assert all(v > 0 for v in out["closed_loop_rtf"].values())
    assert set(out["batch_rtf"]) == {"1", "3"} and all(v > 0 for v in out["batch_rtf"].values())


def test_bad_parameter_file_is_a_clear_error_not_a_traceback(tmp_path, monkeypatch):
    from rrc_bringup import cli
    from rrc_description import drive_params

    bad = tmp_path / "drives.yaml"
    bad.write_text("joint_1: {N: 1}\n")
    monkeypatch.setattr(drive_params, "DRIVES_PATH", bad)
    monkeypatch.setattr(drive_params.load_drives, "__defaults__", (bad,))
    code = cli.main(["model"])
    assert code == 2


@pytest.mark.parametrize("pkg", PACKAGES)
def test_each_package_is_ament_python(pkg):
    base = ROOT / "src" / pkg
    xml = (base / "package.xml").read_text()
    assert (
        f"<name>{pkg}</name>" in xml
        and "<build_type>ament_python</build_type>" in xml
        and 'format="3"' in xml
    )
    assert (base / "resource" / pkg).exists()
    cfg = (base / "setup.cfg").read_text()
    assert f"script_dir=$base/lib/{pkg}" in cfg and f"install_scripts=$base/lib/{pkg}" in cfg
    setup = (base / "setup.py").read_text()
    assert "share/ament_index/resource_index/packages" in setup


def test_numerics_never_import_rclpy():
    offenders = []
    for path in (ROOT / "src").glob("*/*/*.py"):
        if path.name.endswith("_node.py") or path.name.startswith(
            "ros_"
        ):  # the ROS wrappers, by name
            continue
        if re.search(r"^\s*(import|from)\s+rclpy", path.read_text(), re.M):
            offenders.append(str(path))
    assert offenders == []


def _project_imports(pkg: str) -> set[str]:
    """The other project packages the modules of `pkg` import (at the top or in a function)."""
    imported = set()
    for path in (ROOT / "src" / pkg / pkg).glob("*.py"):
        for other in PACKAGES:
            if other != pkg and re.search(
                rf"^\s*(from\s+{other}(\.\w+)*\s+import\b|import\s+{other}\b)",
                path.read_text(),
                re.M,
            ):
                imported.add(other)
    return imported


@pytest.mark.parametrize("pkg", PACKAGES)
def test_each_package_imports_only_the_packages_below_it(pkg):
    """The layering is acyclic: a package imports only those before it in PACKAGES (bottom-up),
    so neither the headless simulator nor bags import a study or bring-up, and no study imports
    bring-up; every package of the source tree is in PACKAGES."""
    assert sorted(PACKAGES) == sorted(p.parent.name for p in (ROOT / "src").glob("*/package.xml"))
    below = set(PACKAGES[: PACKAGES.index(pkg)])
    assert _project_imports(pkg) <= below, (
        f"{pkg} imports {sorted(_project_imports(pkg) - below)}, not below it"
    )


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_states_every_project_package_it_imports(pkg):
    """The dependency graph follows the hardware: each package.xml lists (exec_depend) every
    project package its modules import, and no node package is imported by the plant or by a
    library package (rrc_description, rrc_control, rrc_ros)."""
    base = ROOT / "src" / pkg
    imported = _project_imports(pkg)
    declared = set(
        re.findall(
            r"<(?:exec_)?depend>([a-z_0-9]+)</(?:exec_)?depend>",
            (base / "package.xml").read_text(),
        )
    )
    assert imported <= declared, (
        f"{pkg} imports {sorted(imported - declared)} without declaring them"
    )
    if (
        pkg != "rrc_bringup"
    ):  # bring-up starts every node by module name, so it depends on all of them
        stale = (declared & set(PACKAGES)) - imported
        assert not stale, f"{pkg} declares {sorted(stale)} it does not use"
    nodes = {
        "arm_sim_node",
        "torque_loop_node",
        "ct_controller_node",
        "trajectory_node",
        "metrics_node",
        "rrc_bringup",
    }
    if pkg in ("rrc_description", "rrc_control", "rrc_ros", "arm_sim_node"):
        assert not imported & nodes, f"{pkg} imports node packages {sorted(imported & nodes)}"


def test_every_test_file_a_source_comment_cites_exists():
    cited = {
        (str(path.relative_to(ROOT)), name)
        for path in (ROOT / "src").glob("*/*/*.py")
        for name in re.findall(r"tests/(test_[a-z0-9_]+\.py)", path.read_text())
    }
    assert cited and [c for c in cited if not (ROOT / "tests" / c[1]).exists()] == []


def test_the_interface_document_has_a_row_for_every_topic_of_the_graph():
    """docs/interface.md is the plant's interface for users: every recorded topic, the control
    states and the recorder's two topics each have their row (type, publisher, rate, QoS)."""
    import re

    from rrc_bags.bag_tools import GRAPH_TOPICS
    from rrc_bringup.ros_recorder import MATCHED_TOPIC, PROGRESS_TOPIC
    from rrc_ros.messages import CONTROL_STATES

    text = (ROOT / "docs" / "interface.md").read_text()
    rows = set(re.findall(r"^\| `(/[a-z_/]+)`", text, re.M)) | set(
        re.findall(r"^\| `/tf`, `(/tf_static)`", text, re.M)
    )
    wanted = {*GRAPH_TOPICS, CONTROL_STATES, PROGRESS_TOPIC, MATCHED_TOPIC}
    assert wanted <= rows, sorted(wanted - rows)
    assert "../shared" not in (ROOT / "README.md").read_text()


def test_the_readme_speaks_of_the_project_alone():
    """No path outside the repository, no working notes' issue numbers in its headings (a user
    who clones the project has neither)."""
    import re

    text = (ROOT / "README.md").read_text()
    assert "../shared" not in text and "/work/" not in text
    headings = [h for h in re.findall(r"^#+ .*$", text, re.M) if re.search(r"\bissue\b", h)]
    assert headings == [], headings


def test_the_parser_does_not_import_the_simulator():
    """Every `rrcsim` command builds the whole parser first: it must not import the plant (numba,
    scipy: 1.3-2 s before a bring-up could start its first node)."""
    code = (
        "import sys; from rrc_bringup.cli import build_parser; build_parser(); "
        "print(sorted(m for m in ('numba', 'scipy.linalg', 'arm_sim_node.plant', "
        "'rrc_studies.sweep') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", out.stdout


def _markdown_anchors(text):
    """GitHub's heading anchors: lower case, punctuation but - and _ dropped, spaces to -."""
    import re

    return {
        re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-")
        for h in re.findall(r"^#+ (.*)$", text, re.M)
    }


def test_the_readme_is_short_and_every_relative_link_resolves():
    """README.md is the user's guide (under 300 lines); the reference is in docs/. Every relative
    link of README.md and docs/*.md names a file that exists, and its #anchor a heading there."""
    import re

    readme = ROOT / "README.md"
    assert len(readme.read_text().splitlines()) < 300
    pages = [readme, *sorted((ROOT / "docs").glob("*.md"))]
    assert len(pages) > 2
    broken = []
    for page in pages:
        text = re.sub(r"^```.*?^```", "", page.read_text(), flags=re.M | re.S)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):
                continue  # http(s), mailto: not a file of the repository
            path, _, anchor = target.partition("#")
            linked = (page.parent / path).resolve() if path else page
            if not linked.is_file():
                broken.append(f"{page.name}: {target} (no file)")
            elif anchor and linked.suffix == ".md":
                if anchor not in _markdown_anchors(linked.read_text()):
                    broken.append(f"{page.name}: {target} (no such heading)")
    assert broken == [], broken


def test_the_readme_links_every_reference_page():
    """Every docs/ page is reachable from the README."""
    text = (ROOT / "README.md").read_text()
    missing = [p.name for p in (ROOT / "docs").glob("*.md") if f"(docs/{p.name}" not in text]
    assert missing == [], missing


def test_every_command_is_in_one_group_and_listed_once():
    """cli.py only dispatches: each command's parser is in one group module (cli_<group>.py),
    and HELP_ORDER lists each once, so `rrcsim --help` shows every command."""
    from rrc_bringup import cli

    names = [name for group in cli.GROUPS for name in group.PARSERS]
    assert len(names) == len(set(names)), names
    assert sorted(names) == sorted(cli.HELP_ORDER) and len(set(cli.HELP_ORDER)) == len(names)
    listed = cli.build_parser()._subparsers._group_actions[0].choices
    assert list(listed) == list(cli.HELP_ORDER)
    for group in cli.GROUPS:
        assert set(group.SELF_PARSING) <= set(group.PARSERS), group.__name__
