"""env=minari through the real CLI: the minari experiment over two datasets as one multirun.

Small on purpose (CI is sized to ~20 minutes on 2 cores): 300 episodes of 100 steps and a
9-step GRU budget, so the verdicts themselves are not what is tested here except where the
effect is large (translate_x, interventional). The verdicts at the issue's 4,000 episodes
were measured once, outside CI (docs/bring-your-own.md#minari-datasets).
"""

from __future__ import annotations

import json
from pathlib import Path
from urllib.parse import urlparse

import pytest
from mlflow.tracking import MlflowClient

from symsweep.data.record_minari import record
from tests.helpers.cli import read_table, run_cli

pytestmark = pytest.mark.slow
pytest.importorskip("minari")

BOX, DICT = "symsweep/mountain-car-random-v0", "symsweep/mountain-car-dict-random-v0"
TINY = ["discriminator.max_steps=9", "hydra/launcher=basic"]


@pytest.fixture
def datasets(workdir, monkeypatch) -> dict[str, str]:
    root = workdir / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    record(BOX, "MountainCarContinuous-v0", 300, 100, seed=0)
    record(DICT, "MountainCarContinuous-v0", 300, 100, seed=0, dict_keys={"position": [0], "velocity": [1]})
    return {"MINARI_DATASETS_PATH": str(root)}


def _children(workdir: Path, experiment: str) -> list:
    client = MlflowClient(tracking_uri=f"sqlite:///{workdir / 'mlflow.db'}")
    exp = client.get_experiment_by_name(experiment)
    return [r for r in client.search_runs([exp.experiment_id]) if "mlflow.parentRunId" in r.data.tags]


def test_the_minari_experiment_runs_two_datasets_as_one_multirun(workdir, datasets):
    r = run_cli(["-m", "symsweep", "+experiment=minari", "transform=identity,reflect_x", *TINY, "-m"], workdir,
                env=datasets)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/minari/table.csv")
    assert {(e, t) for (e, _, t) in table} >= {(d, t) for d in (BOX, DICT) for t in ("identity", "reflect_x")}
    assert all(row["verdict"] != "failed" for row in table.values())
    # The Dict dataset holds the same episodes as the Box one, flattened to the same columns:
    # the same data gives the same cells, number for number.
    for t in ("identity", "reflect_x"):
        box, named = table[(BOX, "recorded", t)], table[(DICT, "recorded", t)]
        assert (box["verdict"], box["accuracy"]) == (named["verdict"], named["accuracy"])
    cells = _children(workdir, "minari")
    assert {c.data.tags["symsweep.env"] for c in cells} == {BOX, DICT}
    for c in cells:
        inputs = {i.tags[0].value: i.dataset for i in c.inputs.dataset_inputs}
        assert set(inputs) == {"rollout", "labelled", "minari"}
        minari_input = inputs["minari"]
        assert minari_input.name == c.data.tags["symsweep.env"]  # the Minari ID
        assert json.loads(minari_input.profile)["minari_id"] == minari_input.name
        assert Path(urlparse(json.loads(minari_input.source)["uri"]).path).is_dir()


def test_interventional_cells_re_simulate_in_the_recovered_env(workdir, datasets):
    """The Dict dataset: its env is recovered with the DictObservation wrapper its spec records,
    and started by MountainCar's built-in hook from the flat rows."""
    r = run_cli(["-m", "symsweep", "+experiment=minari", "test=interventional", "policy=random", f"env.dataset_id={DICT}",
                 "transform=identity,translate_x", "experiment_name=minari_int", *TINY, "-m"], workdir, env=datasets)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/minari_int/table.csv")
    assert table[(DICT, "random", "translate_x")]["verdict"] == "asymmetric"  # gravity depends on position
    cells = {(c.data.tags["symsweep.env"], c.data.tags["symsweep.transform"]): c for c in _children(workdir, "minari_int")}
    # translations move starts off the track's middle; MountainCar's hook takes them as given
    assert cells[(DICT, "translate_x")].data.metrics["n_restarted"] > 0
    assert cells[(DICT, "identity")].data.metrics["starts_altered_fraction"] == 0.0
