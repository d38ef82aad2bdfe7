"""Issue 14 through the node graph: an identification run recorded with `rrcsim bringup
--excitation --record`, identified with `rrcsim identify BAG` alone, recovers the hardware
case's hidden Kc pattern (within 3%) and Coulomb friction (within 10%) as `rrcsim run --json`
lists them; a run whose plant was given another hidden pattern (a parameter file) gives that
pattern; a bag without the torque command is refused with the reason."""

import json
import subprocess
import sys

import pytest
import yaml

from conftest import ros_env

pytestmark = pytest.mark.hang_guard(
    600, "two recorded lockstep excitation runs of the graph (module fixture) and rrcsim identify"
)

OTHER_KC = [0.9, 1.12, 0.88, 1.08, 0.92, 1.12, 0.9]
DURATION = "10"  # s of multi-sine: 11.5 s simulated per run


def _rrcsim(*args, env=None, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("identify")
    params = tmp / "other.yaml"
    params.write_text(
        yaml.safe_dump(
            {"arm_sim_node": {"ros__parameters": {"kc_scale": OTHER_KC, "friction_scale": 1.5}}}
        )
    )
    out = {}
    for name, extra in (("hardware", []), ("other", ["--params", str(params)])):
        run = _rrcsim(
            "bringup",
            "--controller",
            "ect",
            "--case",
            "hardware",
            "--excitation",
            "--excitation-duration",
            DURATION,
            "--record",
            str(tmp / name),
            "--logs",
            str(tmp / f"logs_{name}"),
            "--json",
            "-",
            *extra,
            env=ros_env(),
        )
        assert run.returncode == 0, run.stderr[-3000:]
        record = json.loads(run.stdout)
        assert record["faults"] == [] and record["bag"]["written"]["/joint_states"] > 11000
        out[name] = tmp / name
    return out


NOMINAL = ("--controller", "ect", "--case", "hardware", "--repetitions", "1", "--json", "-")


@pytest.fixture(scope="module")
def nominal():
    """`rrcsim run --json` of the hardware case under ECT with the nominal model, run once: its
    parameters are the truth the estimates are held to, its metrics the nominal model's (the
    same command gives the same record)."""
    run = _rrcsim("run", *NOMINAL)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout)


def _truth(nominal):
    return nominal["parameters"]


def _identify(bag, tmp_path):
    run = _rrcsim("identify", str(bag), "--json", "-", "--out", str(tmp_path / "ident"))
    assert run.returncode == 0, run.stderr[-3000:]
    assert (tmp_path / "ident" / "identify_residuals.png").stat().st_size > 10_000
    return json.loads(run.stdout)


def test_identify_recovers_the_hardware_cases_hidden_kc_and_friction_from_the_bag(
    bags, nominal, tmp_path
):
    truth = _truth(nominal)
    est = _identify(bags["hardware"], tmp_path)
    for j in range(7):
        e = est[f"joint_{j + 1}"]
        assert e["kc_scale"] == pytest.approx(truth["kc_scale"][j], rel=0.03), j
        assert e["coulomb_nm"] == pytest.approx(truth["coulomb_nm"][j], rel=0.10), j
        assert e["viscous_nm_s"] == pytest.approx(truth["viscous_nm_s"][j], rel=0.10), j
        assert e["kc_scale_ci95"][0] < e["kc_scale"] < e["kc_scale_ci95"][1]
    assert est["payload"]["identified"] and abs(est["payload"]["mass_kg"]) < 0.1  # none carried


def test_another_hidden_pattern_in_the_plant_gives_that_pattern(bags, nominal, tmp_path):
    est = _identify(bags["other"], tmp_path)
    truth = _truth(nominal)
    for j in range(7):
        e = est[f"joint_{j + 1}"]
        assert e["kc_scale"] == pytest.approx(OTHER_KC[j], rel=0.03), j
        assert e["coulomb_nm"] == pytest.approx(1.5 * truth["coulomb_nm"][j], rel=0.10), j
        assert abs(e["kc_scale"] - truth["kc_scale"][j]) > 0.1  # not the hardware case's pattern


def _rewrite(bag, out, drop=(), fault_at_ns=None):
    """The bag without the topics `drop`, and with an arm_sim_node ERROR on /diagnostics at
    fault_at_ns."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer

    from rrc_bags.bag_tools import GRAPH_TOPICS, TYPESTORE

    ts = TYPESTORE
    with (
        AnyReader([bag], default_typestore=ts) as reader,
        Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer,
    ):
        conns = {
            c.id: writer.add_connection(
                c.topic, c.msgtype, typestore=ts, offered_qos_profiles=[GRAPH_TOPICS[c.topic][1]]
            )
            for c in reader.connections
            if c.topic not in drop
        }
        for c, t, raw in reader.messages():
            if c.id in conns:
                writer.write(conns[c.id], t, raw)
        if fault_at_ns is not None:
            diag = next(c.id for c in reader.connections if c.topic == "/diagnostics")
            Time, Header = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
            Status, Array = (
                ts.types["diagnostic_msgs/msg/DiagnosticStatus"],
                ts.types["diagnostic_msgs/msg/DiagnosticArray"],
            )
            status = Status(
                level=2,
                name="arm_sim_node",
                message="joint_7: rate limit",
                hardware_id="",
                values=[],
            )
            msg = Array(
                header=Header(
                    stamp=Time(sec=fault_at_ns // 10**9, nanosec=fault_at_ns % 10**9), frame_id=""
                ),
                status=[status],
            )
            writer.write(
                conns[diag],
                fault_at_ns,
                ts.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray"),
            )
    return out


def test_a_bag_without_the_torque_command_or_that_tripped_is_refused_with_the_reason(
    bags, tmp_path
):
    run = _rrcsim(
        "identify",
        str(_rewrite(bags["hardware"], tmp_path / "no_command", drop=("/torque_command",))),
    )
    assert run.returncode == 1
    assert "identification needs the torque command Tc into the RRC loops" in run.stderr
    run = _rrcsim(
        "identify", str(_rewrite(bags["hardware"], tmp_path / "tripped", fault_at_ns=6 * 10**9))
    )
    assert run.returncode == 1
    assert "the run tripped (joint_7: rate limit): identify a run that completed" in run.stderr


def test_bringup_with_the_identified_model_runs_as_the_headless_run_does(bags, nominal, tmp_path):
    """`--model-from` reaches the controller node (model_kc_scale, model_coulomb_nm): the graph's
    metrics equal `rrcsim run --model-from`'s, and the orientation error falls far below the
    nominal model's."""
    ident = tmp_path / "ident.json"
    assert _rrcsim("identify", str(bags["hardware"]), "--json", str(ident)).returncode == 0
    graph = _rrcsim("bringup", *NOMINAL, "--model-from", str(ident), env=ros_env())
    assert graph.returncode == 0, graph.stderr[-3000:]
    headless = _rrcsim("run", *NOMINAL, "--model-from", str(ident))
    g, h = (json.loads(r.stdout)["metrics"] for r in (graph, headless))
    n = nominal["metrics"]
    assert g == pytest.approx(h, rel=1e-9)
    assert h["L2_O_mrad"] < 0.1 * n["L2_O_mrad"]
    assert json.loads(headless.stdout)["parameters"]["model_coulomb_nm"] == pytest.approx(
        [json.loads(ident.read_text())[f"joint_{j + 1}"]["coulomb_nm"] for j in range(7)]
    )
