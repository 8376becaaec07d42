"""``bench --executor ray`` when a machine of the cluster is lost mid-task: the task runs
again on another node and its row is the planned one. The cluster is simulated on this
machine (``ray.cluster_utils.Cluster``: a head without CPUs and two 1-CPU nodes, every
process on the loopback interface). Skipped without Ray."""
from __future__ import annotations

import os
import threading
import time

import pytest

from app.bench.jobs import benchmark_jobs, plan_job
from app.bench.ray_executor import LOOPBACK_ENV, RayExecutor
from app.config import load_config
from planning.case_io import resolve_case
from planning.planners import PlannerOptions

# Ray reads this when it is imported: the nodes of this test use loopback only.
os.environ.setdefault(LOOPBACK_ENV, "0")

#: Wall seconds allowed for the first attempt to start (the test then removes its node).
START_TIMEOUT_S = 120.0


@pytest.fixture(scope="module")
def two_nodes():
    """A head node with no CPUs and two worker nodes of 1 CPU; this process its driver."""
    ray = pytest.importorskip("ray")
    from ray.cluster_utils import Cluster
    cluster = Cluster(initialize_head=True,
                      head_node_args={"num_cpus": 0, "include_dashboard": False})
    nodes = [cluster.add_node(num_cpus=1) for _ in range(2)]
    ray.init(address=cluster.address, log_to_driver=False)
    cluster.wait_for_nodes()
    yield cluster, nodes
    ray.shutdown()
    cluster.shutdown()


def test_a_task_whose_node_is_lost_runs_again_on_another(tmp_path, two_nodes):
    cluster, nodes = two_nodes
    attempts = tmp_path / "attempts"
    attempts.mkdir()

    def on_a_lost_node(job, config):
        """Note the attempt and its node; the first waits (10 minutes at most) to be lost."""
        import ray
        n = len(list(attempts.iterdir()))
        (attempts / f"{n}_{ray.get_runtime_context().get_node_id()}").touch()
        if n == 0:
            for _ in range(6000):
                time.sleep(0.1)
        return plan_job(job, config)

    def remove_the_first_node():
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline and not list(attempts.iterdir()):
            time.sleep(0.05)
        first = next(iter(attempts.iterdir()), None)
        if first is not None:
            node_id = first.name.split("_", 1)[1]
            cluster.remove_node(next(n for n in nodes if n.node_id == node_id))

    jobs = benchmark_jobs([resolve_case("gen_4_a")], ["astar"], [None], 1, PlannerOptions())
    recorded = []
    remover = threading.Thread(target=remove_the_first_node, daemon=True)
    remover.start()
    with RayExecutor(task=on_a_lost_node) as executor:
        executor.run(jobs, load_config(None), lambda job, row, doc: recorded.append((row, doc)))
    remover.join()
    names = sorted(p.name for p in attempts.iterdir())
    assert [n.split("_")[0] for n in names] == ["0", "1"]
    assert names[0].split("_", 1)[1] != names[1].split("_", 1)[1]  # on two nodes
    [(row, doc)] = recorded
    assert row.solved and row.valid and not row.error and doc["solved"]
