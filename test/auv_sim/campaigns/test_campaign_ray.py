"""A campaign on a real two-node Ray cluster on this machine (ray.cluster_utils.Cluster: a head
and one more node, 1 CPU each). The nodes run without the project on their PYTHONPATH or in
their cwd, so the cases run only if the code reaches them through the runtime environment;
the campaign connects by address (and by RAY_ADDRESS), and its rows equal the local backend's."""
import os
import sys
from pathlib import Path

import pytest

from auv_sim.campaigns import runner as campaign
from auv_sim.campaigns.campaign_store import same_rows

ray = pytest.importorskip('ray')
from ray.cluster_utils import Cluster  # noqa: E402

ROOT = Path(campaign.__file__).resolve().parents[2]
NODE = {'num_cpus': 1, 'object_store_memory': 80 * 2**20}  # this machine is shared: small nodes
CFG = {'duration': 2.0, 'scenarios': ['nominal'], 'seeds': [1, 2, 3, 4],
       'controllers': {'iagsta': {'grid': {'z.omega': [0.5, 1.0]}}, 'pid': {}}, 'plant_profile': 'pool'}


def _started(start, tries=3):
    """start() again when Ray's own start-up deadlines (a raylet waits ~15 s for its Python
    dashboard agent, the driver 30 s for the raylet) pass on a loaded machine."""
    for i in range(tries):
        try:
            return start()
        except Exception as err:  # noqa: BLE001 (Ray raises a bare Exception here)
            if 'timed out during startup' not in str(err) or i == tries - 1:
                raise
            if ray.is_initialized():
                ray.shutdown()


@pytest.fixture(scope='module')
def cluster(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.chdir(tmp_path_factory.mktemp('elsewhere'))  # the driver's cwd (Ray adds it to workers' paths)
    mp.delenv('PYTHONPATH', raising=False)  # what the nodes' processes inherit
    mp.delenv('RAY_ADDRESS', raising=False)
    c = _started(lambda: Cluster(initialize_head=True, head_node_args=dict(NODE, include_dashboard=False)))
    try:
        _started(lambda: c.add_node(**NODE))
        c.wait_for_nodes()
        yield c
    finally:
        if ray.is_initialized():
            ray.shutdown()
        c.shutdown()
        mp.undo()


@pytest.fixture(scope='module')
def local_rows(tmp_path_factory):
    return campaign.run(CFG, tmp_path_factory.mktemp('local'), 'local', workers=2, batch=3, progress=False).rows


def test_workers_import_the_code_shipped_in_the_runtime_environment(cluster):
    from auv_sim.campaigns.campaign_ray import RayBackend

    def where():
        import auv_sim.campaigns.campaign_task as task
        cached = len(list(Path(task.__file__).parents[2].glob('auv_sim/*/__pycache__/*.nbc')))
        return task.__file__, cached, os.environ.get('PYTHONPATH', ''), sys.path

    with RayBackend(address=cluster.address) as backend:
        assert backend.concurrency() == 2  # no --workers: the cluster's CPUs
        file, cached, pythonpath, path = ray.get(ray.remote(where).remote())
    assert not Path(file).resolve().is_relative_to(ROOT) and 'runtime_resources' in file
    assert cached > 0  # the compiled kernels went with the code
    assert not any(Path(p or '.').resolve() == ROOT for p in pythonpath.split(os.pathsep) + path)


def test_campaign_on_a_two_node_cluster_by_address_gives_the_local_rows(cluster, local_rows, tmp_path):
    res = campaign.run(CFG, tmp_path / 'a', 'ray', address=cluster.address, batch=2, progress=False)
    assert same_rows(res.rows, local_rows)


def test_campaign_finds_the_cluster_through_ray_address_or_the_callers_ray(cluster, local_rows, tmp_path, monkeypatch):
    monkeypatch.setenv('RAY_ADDRESS', cluster.address)
    res = campaign.run(CFG, tmp_path / 'b', 'ray', workers=1, batch=5, progress=False)
    assert same_rows(res.rows, local_rows)
    assert not ray.is_initialized()  # the campaign disconnected and left the cluster running
    ray.init(address=cluster.address)  # a Ray initialised by the caller: used as it is
    try:
        assert sum(n['Alive'] for n in ray.nodes()) == 2
        res = campaign.run(CFG, tmp_path / 'c', 'ray', batch=4, progress=False)
        assert same_rows(res.rows, local_rows) and ray.is_initialized()
    finally:
        ray.shutdown()


def test_ray_backend_on_its_own_local_instance_gives_identical_rows(local_rows, tmp_path, monkeypatch):
    monkeypatch.delenv('RAY_ADDRESS', raising=False)
    res = _started(lambda: campaign.run(CFG, tmp_path, 'ray', workers=1, batch=5, progress=False, restart=True))
    assert same_rows(res.rows, local_rows)


def test_a_ray_that_does_not_start_leaves_no_staged_copy_and_the_environment_as_it_was(tmp_path, monkeypatch):
    import tempfile

    from auv_sim.campaigns import campaign_ray

    def refuse(**kw):
        raise ConnectionError('no cluster there')

    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    monkeypatch.setattr(ray, 'init', refuse)
    monkeypatch.setenv(campaign_ray.EXCLUDES_ENV, 'mine')
    with pytest.raises(ConnectionError, match='no cluster'):
        with campaign_ray.RayBackend(address='127.0.0.1:1'):
            pass
    assert list(tmp_path.iterdir()) == [] and os.environ[campaign_ray.EXCLUDES_ENV] == 'mine'
