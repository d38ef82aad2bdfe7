"""`rrcsim bench --graph`: the node graph's speed figures (a benchmark, never a test).

graph_costs: the lockstep node graph of each scheme (`rrcsim bringup`, one repetition of the ISO
path, 21.6 s simulated; each also with its controllers composed into the plant's process):
graph_rtf from t = 0 to the end, startup_s, and each node's CPU in us per simulated ms
(rrc_bringup.node_cpu), so anyone can see where the graph's time goes. The headless figures of
`rrcsim bench` are in bench.
"""

from __future__ import annotations

from rrc_control.schemes import CONTROLLERS

__all__ = ["GRAPH_RUNS", "graph_costs"]


# (label, scheme, composed): every scheme in separate processes, then with its controllers in
# the plant's process (--compose)
GRAPH_RUNS = (
    *((c, c, False) for c in CONTROLLERS),
    *((f"{c} composed", c, True) for c in CONTROLLERS),
)


def graph_costs(runs=GRAPH_RUNS, repetitions: int = 1, progress=None) -> dict:
    """{label: {graph_rtf, startup_s, cpu_us_per_sim_ms: {node: us}, fault}} of lockstep graph
    runs (the environment's ROS_DOMAIN_ID)."""
    from .bringup import run_graph

    out = {}
    for label, scheme, composed in runs:
        if progress:
            progress(f"graph {label}")
        record = run_graph(scheme, repetitions=repetitions, compose=composed)
        out[label] = {
            "graph_rtf": record["graph_rtf"],
            "startup_s": record["startup_s"],
            "cpu_us_per_sim_ms": record.get("cpu_us_per_sim_ms", {}),
            "fault": record["faults"][0]["message"] if record["faults"] else None,
        }
    return out
