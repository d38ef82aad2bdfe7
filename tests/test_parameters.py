"""The drive-parameter loader refuses bad files with messages that name the joint and key."""

import re

import pytest
import yaml

from rrc_description.drive_params import DRIVES_PATH, PARAMETER_KEYS, load_drives
from rrc_description.payload import load_payload
from rrc_description.validation import ParameterError


def _write(tmp_path, mutate):
    raw = yaml.safe_load(DRIVES_PATH.read_text())
    mutate(raw)
    path = tmp_path / "drives.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_packaged_file_loads_seven_joints(drives):
    assert len(drives) == 7
    assert [j.name for j in drives.joints] == [f"joint_{i}" for i in range(1, 8)]


@pytest.mark.parametrize(
    "mutate, pattern",
    [
        (lambda r: r["joint_3"].pop("Kf"), r"joint_3: missing key\(s\) Kf"),
        (lambda r: r["joint_2"].update(Kf=0.0), r"joint_2: Kf must be positive, got 0"),
        (lambda r: r["joint_5"].update(Jm=-1e-5), r"joint_5: Jm must be positive"),
        (lambda r: r["joint_1"].update(T1=1e-4), r"joint_1: T1 \(0.0001 s\) must exceed T2"),
        (lambda r: r["joint_4"].update(q_min=0.5), r"joint_4: q_min must be negative"),
        (lambda r: r["joint_6"].update(q_max=-0.1), r"joint_6: q_max must be positive"),
        (lambda r: r["joint_7"].update(v_max=-3.0), r"joint_7: v_max must be positive"),
        (
            lambda r: r["joint_7"].update(tau_max="lots"),
            r"joint_7: tau_max must be a number, got 'lots'",
        ),
        (lambda r: r["joint_1"].update(Kc=float("nan")), r"joint_1: Kc must be finite"),
        (lambda r: r["joint_1"].update(Kcc=1.0), r"joint_1: unknown key\(s\) Kcc"),
        (lambda r: r.pop("joint_6"), r"missing key\(s\) joint_6"),
    ],
)
def test_bad_values_are_refused_naming_joint_and_key(tmp_path, mutate, pattern):
    with pytest.raises(ParameterError, match=pattern):
        load_drives(_write(tmp_path, mutate))


def test_malformed_and_missing_files(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("joint_1: [unclosed\n")
    with pytest.raises(ParameterError, match="cannot read drive parameter file"):
        load_drives(bad)
    with pytest.raises(ParameterError, match="cannot read"):
        load_drives(tmp_path / "absent.yaml")
    bad.write_text("- just\n- a list\n")
    with pytest.raises(ParameterError, match="must be a mapping"):
        load_drives(bad)


def test_every_value_carries_its_reason():
    tags = ("catalog:", "catalog+estimate:", "constraint:", "estimate:")
    lines = [ln for ln in DRIVES_PATH.read_text().splitlines() if re.match(r"^  \w+:", ln)]
    assert len(lines) == 7 * len(PARAMETER_KEYS)
    for line in lines:
        value, _, reason = line.partition("#")
        assert reason.strip().startswith(tags), line
        assert len(reason.strip()) > 15, line


def test_payload_loader_refuses_bad_mass(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("name: x\nmass_kg: -1\ncom_m: [0, 0, 0]\ninertia_diag_kg_m2: [1, 1, 1]\n")
    with pytest.raises(ParameterError, match="payload: mass_kg must be positive"):
        load_payload(path)
    path.write_text("name: x\nmass_kg: 1\ncom_m: [0, 0]\ninertia_diag_kg_m2: [1, 1, 1]\n")
    with pytest.raises(ParameterError, match="com_m must be three finite numbers"):
        load_payload(path)
