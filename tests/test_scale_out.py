"""Beyond one process: Hydra's submitit launcher. (A shared `mlflow server`: tests/test_mlflow_ui.py.)"""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir

from symsweep.sweep.grid import config_dir
from tests.helpers.cli import ONE_SPLIT, read_table, run_cli

TINY = ["transform=identity,c4", "data.n_traj=200", "discriminator.max_steps=6", *ONE_SPLIT]


def test_slurm_launcher_config_composes_to_hydras_submitit_slurm_launcher():
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=uav_wind", "hydra/launcher=slurm",
                                           "hydra.launcher.partition=cpu"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert launcher.partition == "cpu" and launcher.cpus_per_task == 2 and launcher.array_parallelism == 64


@pytest.mark.slow
def test_sweep_through_submitit_local_runs_each_cell_as_a_submitit_job(workdir):
    r = run_cli(["-m", "symsweep", "+experiment=quick", "hydra/launcher=submitit_local", *TINY, "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/quick/table.csv")
    assert {t for (_, _, t) in table} == {"identity", "c4"}
    # submitit kept each job's pickled call and logs: the cells really went through it.
    jobs = list(workdir.glob("multirun/quick/*/.submitit/*/*_result.pkl"))
    assert len(jobs) == 2, sorted(p.name for p in workdir.rglob("*"))[:50]
