"""docs/clusters.md's dask-jobqueue recipes (the jobqueue extra): the SLURM and PBS clusters it
builds, run as written, write the batch scripts it promises. No queue system is needed:
``job_script()`` only writes the script; the scheduler starts in this process, no job is
submitted."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parent.parent / "docs" / "clusters.md"


def recipe(cluster_class: str) -> str:
    (block,) = [
        b
        for b in re.findall(r"^```python\n(.*?)^```$", DOC.read_text(), flags=re.S | re.M)
        if f"from dask_jobqueue import {cluster_class}" in b
    ]
    return block


def job_script(cluster_class: str, capsys: pytest.CaptureFixture[str]) -> list[str]:
    namespace: dict = {}
    exec(compile(recipe(cluster_class), f"docs/clusters.md {cluster_class}", "exec"), namespace)
    cluster = namespace["cluster"]
    try:
        script = cluster.job_script()
        assert capsys.readouterr().out.strip() == script.strip()  # the recipe prints it
        assert cluster.status.name == "running" and len(cluster.workers) == 0  # nothing submitted
    finally:
        cluster.close()
    return script.splitlines()


def directives_and_worker(
    cluster_class: str, prefix: str, capsys: pytest.CaptureFixture[str]
) -> tuple[list[str], list[str], str]:
    """The recipe's batch script: its lines, its ``prefix`` directive lines and its worker line,
    which starts 8 single-threaded worker processes."""
    lines = job_script(cluster_class, capsys)
    (worker,) = [line for line in lines if "distributed.cli.dask_worker" in line]
    assert "--nworkers 8" in worker and "--nthreads 1" in worker
    return lines, [line for line in lines if line.startswith(prefix)], worker


#: the resource lines each recipe's batch script starts with
SLURM_DIRECTIVES = [
    "#SBATCH -J dask-worker",
    "#SBATCH -p normal",
    "#SBATCH -A groove",
    "#SBATCH -n 1",
    "#SBATCH --cpus-per-task=8",
    "#SBATCH --mem=30G",  # 32 GB as GiB, rounded down
    "#SBATCH -t 02:00:00",
]
PBS_DIRECTIVES = [
    "#PBS -N dask-worker",
    "#PBS -q workq",
    "#PBS -l select=1:ncpus=8:mem=30GB",
    "#PBS -l walltime=02:00:00",
]


def test_the_slurm_recipe_writes_its_resource_lines(capsys) -> None:
    lines, directives, worker = directives_and_worker("SLURMCluster", "#SBATCH", capsys)
    assert directives == SLURM_DIRECTIVES
    assert "source ~/groovewear-venv/bin/activate" in lines
    # each worker process 1/8 of the 30 GiB
    assert re.search(r"--memory-limit 3\.73GiB", worker)
    assert re.search(r"dask_worker tcp://[\d.]+:\d+ ", worker)  # back to this scheduler


def test_the_pbs_recipe_writes_its_resource_lines(capsys) -> None:
    _, directives, _ = directives_and_worker("PBSCluster", "#PBS", capsys)
    assert directives == PBS_DIRECTIVES


def test_the_jobqueue_extra_is_declared() -> None:
    import tomllib

    pyproject = tomllib.loads((DOC.parent.parent / "pyproject.toml").read_text())
    extras = pyproject["project"]["optional-dependencies"]
    assert extras["jobqueue"] == ["dask-jobqueue>=0.9"]
    assert "dask-jobqueue>=0.9" in extras["test"]  # so that the suite runs these tests
