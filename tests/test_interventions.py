"""The interventional test modes: the reset_to contract of every simulator, the re-simulated
datasets, the initial-state control they make symmetric by construction, and the errors for
environments that cannot take a state."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from symsweep.data.labelled import TEST, Labelled
from symsweep.envs.billiard import BilliardSim
from symsweep.envs.gymnasium_sim import GymnasiumSim
from symsweep.envs.reset_hooks import resolve_hook
from symsweep.envs.uav_wind import UAVWindSim
from symsweep.schema.transforms import parse_transform
from symsweep.stages.discriminate import (
    cached_initial_state_control,
    control_key,
    initial_state_control,
    start_verdict,
)
from symsweep.stages.intervene import intervene
from symsweep.stages.report import to_csv, to_markdown
from symsweep.stages.simulate import Starts, run_batch
from symsweep.stages.spec import INTERVENTIONAL, REPLAY, InterventionSpec, TestSpec, VerdictSpec
from symsweep.stages.workers import rollout
from symsweep.sweep.systems import make_schema, resolve_cell, system, validate
from symsweep.tracking.results import Row
from symsweep.util.errors import SchemaError
from symsweep.util.seeding import rng_for
from symsweep.verdicts.discriminator import DiscriminatorConfig
from symsweep.verdicts.inputs import padded_features
from symsweep.verdicts.rule import decide, inside_margin
from tests.helpers.cli import ONE_SPLIT
from tests.helpers.config import compose_config


def _continue(sim, state, actions):
    """Observations (steps + 1, n, n_state) of ``state`` stepped through ``actions``."""
    out = [sim.observe(state).copy()]
    for a in actions:
        state = sim.step(state, a)
        out.append(sim.observe(state).copy())
    return np.array(out)


def _actions(sim, n, steps, seed=3):
    rng = np.random.default_rng(seed)
    return rng.uniform(sim.action_low, sim.action_high, size=(steps, n, len(sim.action_columns)))


# ---------------------------------------------------------------------- the contract


def test_billiard_reset_to_an_observation_continues_exactly_like_the_state():
    sim = BilliardSim()
    s = sim.reset(16, np.random.default_rng(0))
    acts = _actions(sim, 16, 40)
    again = sim.reset_to(sim.observe(s), np.random.default_rng(1))
    np.testing.assert_array_equal(_continue(sim, s, acts), _continue(sim, again, acts))


def test_billiard_folds_a_start_outside_the_box_back_in_as_its_walls_do():
    sim = BilliardSim()
    obs = np.array([[1.5, 0.0, 1.0, 0.0]])
    s = sim.reset_to(obs, np.random.default_rng(0))
    np.testing.assert_allclose(sim.observe(s), [[0.5, 0.0, -1.0, 0.0]])


def test_uav_reset_to_without_gusts_continues_exactly_like_the_state():
    """With no gusts nothing is hidden at a start but the hover thrust, which every start has."""
    sim = UAVWindSim(gusts=0, substeps=1)
    s = sim.reset(32, np.random.default_rng(0))
    acts = _actions(sim, 32, 60)
    again = sim.reset_to(sim.observe(s), np.random.default_rng(1))
    np.testing.assert_allclose(_continue(sim, again, acts), _continue(sim, s, acts), rtol=0, atol=1e-9)


def test_uav_reset_to_reproduces_the_observed_start_and_draws_gusts_given_it():
    """The gusts are hidden: re-drawn given the observed wind, the start observes exactly as
    asked, and the wind then varies as the wind of such starts does (not with a vertical mean
    that no original has, which drawing the gusts from the prior would give)."""
    sim = UAVWindSim(substeps=1)
    s = sim.reset(3000, np.random.default_rng(0))
    again = sim.reset_to(sim.observe(s).copy(), np.random.default_rng(1))
    np.testing.assert_allclose(sim.observe(again), sim.observe(s), rtol=0, atol=1e-9)
    hold = np.zeros((200, 3000, 4))
    a, b = _continue(sim, s, hold)[:, :, 13:16], _continue(sim, again, hold)[:, :, 13:16]
    # Per copy, the wind's mean over the episode less its start value: a spread each way.
    da, db = (x.mean(axis=0) - x[0] for x in (a, b))
    for j in range(3):
        ratio = db[:, j].std() / da[:, j].std()
        assert 0.93 < ratio < 1.07, (j, ratio)
        assert abs(db[:, j].mean()) < 0.1 * da[:, j].std() + 0.02
    # and the episodes differ: the gusts are drawn, not copied
    assert np.abs(a[-1] - b[-1]).max() > 0.1


def test_uav_reset_to_takes_a_start_below_the_ground_and_ends_it_at_once():
    sim = UAVWindSim(substeps=1)
    obs = sim.observe(sim.reset(4, np.random.default_rng(0))).copy()
    obs[:, 2] = 5.0  # z down: 5 m underground
    s = sim.reset_to(obs, np.random.default_rng(1))
    assert sim.done(s).all()


def test_pusher_reset_to_an_observation_continues_exactly_like_the_state():
    from symsweep.envs.pusher import PusherSim

    a, b = PusherSim(), PusherSim()
    try:
        s = a.reset(4, np.random.default_rng(0))
        acts = _actions(a, 4, 30)
        again = b.reset_to(a.observe(s).copy(), np.random.default_rng(1))
        np.testing.assert_allclose(_continue(b, again, acts), _continue(a, s, acts), rtol=0, atol=1e-9)
    finally:
        a.close()
        b.close()


def test_pusher_takes_a_translated_start_from_its_joints_and_clamps_the_ball_into_the_pen():
    from symsweep.envs.pusher import PusherSim

    sim = PusherSim()
    try:
        obs = sim.observe(sim.reset(2, np.random.default_rng(0))).copy()
        moved = obs.copy()
        moved[:, 4:6] += 0.1  # the fingertip, as a translation moves it
        moved[1, 6] = 0.9  # a ball beyond the wall at x = 0.3
        got = sim.observe(sim.reset_to(moved))
        np.testing.assert_allclose(got[:, 4:6], obs[:, 4:6], atol=1e-9)  # the tip follows the joints
        assert got[1, 6] == pytest.approx(sim.half_width - moved[1, 10])
    finally:
        sim.close()


@pytest.mark.parametrize("env_id", ["CartPole-v1", "MountainCar-v0", "MountainCarContinuous-v0", "Pendulum-v1",
                                    "Acrobot-v1"])
def test_classic_control_hooks_continue_like_the_state(env_id):
    """The observation is float32, so the state it sets differs from the original by rounding."""
    a, b = GymnasiumSim(env_id, horizon=30), GymnasiumSim(env_id, horizon=30)
    s = a.reset(6, np.random.default_rng(0))
    if a.discrete_actions:
        acts = np.random.default_rng(3).integers(0, a.discrete_actions, size=(20, 6, 1)).astype(float)
    else:
        acts = _actions(a, 6, 20)
    again = b.reset_to(a.observe(s).copy(), np.random.default_rng(1))
    np.testing.assert_allclose(_continue(b, again, acts), _continue(a, s, acts), rtol=0, atol=1e-4)


def test_mountain_car_hook_clips_a_start_off_the_track_as_its_step_does():
    sim = GymnasiumSim("MountainCar-v0")
    s = sim.reset_to(np.array([[-2.0, 0.5]]), np.random.default_rng(0))
    np.testing.assert_allclose(sim.observe(s), [[-1.2, 0.07]], atol=1e-6)


# ---------------------------------------------------------------------- errors before any work


def test_an_interventional_test_on_recorded_data_is_refused_naming_the_mode(tmp_path):
    cfg = compose_config("env=parquet", "policy=recorded", f"env.path={tmp_path}/x.parquet", "test=interventional",
                         "env.schema={frame: {dim: 2d, axes: [x, y]}, fields: {p: {kind: point, columns: [x, y]}}}")
    with pytest.raises(SchemaError, match=r"test=interventional .*\(a Parquet dataset\).*use test=observational"):
        validate(cfg)


def test_a_gymnasium_env_without_a_hook_is_refused_before_any_work():
    cfg = compose_config("env=gymnasium", "env.id=Blackjack-v1", "test=replay",
                         "env.schema={frame: {dim: 1d, axes: [x]}, fields: {s: {kind: scalar, obs: [0]}}}")
    with pytest.raises(SchemaError, match=r"Blackjack-v1.* cannot start from given states.*env.reset_to"):
        validate(cfg)


@pytest.mark.parametrize("name, message", [("nocolon", "as 'module:function'"),
                                           ("no_such_module_xyz:f", "does not import"),
                                           ("symsweep.envs.reset_hooks:BUILT_IN", "is not a function")])
def test_a_bad_reset_hook_name_says_what_is_wrong(name, message):
    with pytest.raises(SchemaError, match=message):
        resolve_hook("Anything-v0", name)


def test_a_user_hook_is_used_instead_of_the_built_in_one():
    calls = []

    def hook(env, obs, rng):
        calls.append(obs.copy())
        env.unwrapped.state = np.array(obs, dtype=np.float64)
        return np.array(obs, dtype=np.float32)

    import sys
    import types

    module = types.ModuleType("user_hooks_for_test")
    module.hook = hook
    sys.modules["user_hooks_for_test"] = module
    try:
        sim = GymnasiumSim("CartPole-v1", reset_to="user_hooks_for_test:hook")
        sim.reset_to(np.zeros((3, 4)), np.random.default_rng(0))
    finally:
        del sys.modules["user_hooks_for_test"]
    assert len(calls) == 3


def test_an_unknown_test_mode_names_the_group():
    cfg = compose_config("test=observational", "test.mode=sideways")
    with pytest.raises(SchemaError, match=r"test.mode 'sideways'.*test=observational, test=interventional, test=replay"):
        validate(cfg)


def test_interventional_cells_have_their_own_keys_and_no_matching(tmp_path):
    base = ["transform=translate_x", f"paths.data={tmp_path}"]
    obs, inter = resolve_cell(compose_config(*base)), resolve_cell(compose_config(*base, "test=interventional"))
    assert obs.key != inter.key and obs.labels.key != inter.labels.key and obs.source.key == inter.source.key
    assert obs.matching == "auto" and inter.matching == "off"
    assert inter.labels.intervention.mode == INTERVENTIONAL and obs.labels.intervention is None
    assert inter.test.mode == INTERVENTIONAL and inter.params["test.mode"] == INTERVENTIONAL


# ---------------------------------------------------------------------- the datasets


def _billiard_data(n: int = 1200, seed: int = 0):
    cfg = compose_config()
    sys_ = system(cfg.env, cfg.policy)
    trajs = rollout(sys_, n, seed, batch=4096, workers=1, metrics=False).trajs
    schema = make_schema(cfg.env, cfg.policy)
    return sys_, trajs, schema


FRACTIONS = {"train": 0.5, "val": 0.1, "test": 0.4}


def test_replay_of_an_identity_reruns_deterministic_billiard_exactly():
    """Billiard is deterministic given its actions, so re-running a trajectory's own actions
    from its own start gives that trajectory back, and from g s0 with g a_t it gives g tau."""
    sys_, trajs, schema = _billiard_data(200)
    spec = InterventionSpec(mode=REPLAY, system=sys_, stride=1, batch=4096)
    for name in ("identity", "reflect_x", "c4"):
        data, report = intervene(trajs, schema, parse_transform(name, schema), 0, FRACTIONS, spec)
        t = parse_transform(name, schema)
        R, b = t.sample(trajs.n_traj, rng_for(0, "transform", t.spec, REPLAY), trajs.initial(["x0", "y0"]))
        expected = t.apply({c: trajs.columns[c] for c in schema.columns}, R, b, trajs.row_traj, schema.fields)
        for c in schema.fed_columns:
            np.testing.assert_allclose(data.trajs.columns[c], expected[c], atol=2e-5, err_msg=f"{name} {c}")
        assert report.altered == 0.0 and report.ended == 0.0 and report.n_started == int(data.label.sum())


def test_interventional_class_one_is_new_episodes_from_the_transformed_starts():
    sys_, trajs, schema = _billiard_data(200)
    spec = InterventionSpec(mode=INTERVENTIONAL, system=sys_, stride=1, batch=64)
    t = parse_transform("c3", schema)
    data, _ = intervene(trajs, schema, t, 0, FRACTIONS, spec)
    R, b = t.sample(trajs.n_traj, rng_for(0, "transform", t.spec, INTERVENTIONAL), trajs.initial(["x0", "y0"]))
    moved = t.apply({c: trajs.columns[c] for c in schema.columns}, R, b, trajs.row_traj, schema.fields)
    one = data.label == 1
    first = data.trajs.offsets[:-1]
    src_first = trajs.offsets[:-1]
    for c in schema.fed_columns:
        # both classes start at g s0 ...
        np.testing.assert_allclose(data.trajs.columns[c][first], moved[c][src_first], atol=1e-6)
    # ... class 0 is g tau itself, class 1 goes its own way (a new random policy's kicks)
    zero_rows, one_rows = ~one[data.trajs.row_traj], one[data.trajs.row_traj]
    np.testing.assert_allclose(data.trajs.columns["x0"][zero_rows], moved["x0"][~one[trajs.row_traj]], atol=1e-6)
    assert np.abs(data.trajs.columns["x0"][one_rows] - moved["x0"][one[trajs.row_traj]]).max() > 0.05


def test_a_pusher_translation_reports_every_restarted_start_as_altered():
    cfg = compose_config("env=pusher", "policy=random_pusher")
    sys_ = system(cfg.env, cfg.policy)
    trajs = rollout(sys_, 12, 0, batch=64, workers=1, metrics=False).trajs
    schema = make_schema(cfg.env, cfg.policy)
    spec = InterventionSpec(mode=INTERVENTIONAL, system=sys_, stride=1, batch=64)
    _, shifted = intervene(trajs, schema, parse_transform("translate_x", schema), 0, FRACTIONS, spec)
    _, turned = intervene(trajs, schema, parse_transform("c4", schema), 0, FRACTIONS, spec)
    assert shifted.altered == 1.0  # the tip moved, the joints did not
    assert turned.altered == 0.0


def test_a_start_difference_confounds_on_its_p_value_alone_however_small():
    """53% on 5,000 starts is a real difference (p ~ 1e-5) although its interval lies inside the
    margin; the trajectory test, whose first step is the start, sees it as well and would call
    the cell asymmetric on its p alone. So the control calls it apart at the same level, and the
    cell is confounded and re-run, not read as a broken symmetry (the UAV search's translate_x)."""
    rule = VerdictSpec()
    small, none = decide(2650, 5000), decide(2500, 5000)
    assert inside_margin(small.ci_low, small.ci_high, rule.margin) and small.p_value < 1e-4
    assert start_verdict(2 * small.p_value, [small, none], rule) == "asymmetric"
    assert start_verdict(2 * none.p_value, [none, decide(2520, 5000)], rule) == "symmetric"
    unsure = decide(60, 100)  # 60%: p 0.03, and an interval far wider than the margin
    assert start_verdict(unsure.p_value, [unsure], rule) == "inconclusive"


def _re_simulated_starts(n: int):
    """billiard's translate_x, re-simulated from the translated starts: both classes start alike."""
    sys_, trajs, schema = _billiard_data(n)
    spec = InterventionSpec(mode=INTERVENTIONAL, system=sys_, stride=1, batch=4096)
    data, _ = intervene(trajs, schema, parse_transform("translate_x", schema), 0, FRACTIONS, spec)
    return data, schema, *padded_features(data.trajs, schema)


def test_the_initial_state_control_is_symmetric_by_construction_in_the_interventional_mode():
    """Observationally, translate_x moves billiard's starts (the control fires: confounded).
    Re-simulated, both classes start from g s0 (exactly: the test above), so the control,
    at the sweep's default size, shows the starts alike within the margin."""
    data, schema, x, lengths = _re_simulated_starts(5000)
    disc = DiscriminatorConfig(min_steps=150, max_steps=300, eval_every=50, patience=100)
    result, _ = initial_state_control(x, lengths, data, schema, disc, VerdictSpec(), 0)
    assert result.verdict == "symmetric", result
    assert result.n == int((data.split == TEST).sum())


def test_the_start_control_finds_a_rare_blatant_start_difference_that_accuracy_cannot():
    """The trajectory test judges a cell by every statistic of both discriminators, the tail
    count among them, and the trees see each start among their summaries; so must the control,
    or a start difference only they find reads as a broken symmetry. Here 3% of class 1 start
    far outside every other start: accuracy cannot tell (a few points at most), the tails can."""
    data, schema, x, lengths = _re_simulated_starts(3000)
    disc = DiscriminatorConfig(min_steps=50, max_steps=100, eval_every=50, patience=100)
    alike, _ = initial_state_control(x, lengths, data, schema, disc, VerdictSpec(), 0)
    rare = np.flatnonzero(data.label == 1)[::33]  # 3% of class 1
    x = x.copy()
    x[rare, 0, :2] = 8.0  # the ball starts far outside the table
    found, _ = initial_state_control(x, lengths, data, schema, disc, VerdictSpec(), 0)
    assert alike.verdict != "asymmetric" and found.verdict == "asymmetric", (alike, found)
    assert decide(found.correct, found.n).p_value > 0.01, found  # its accuracy alone would not have fired


def test_the_cells_that_run_the_start_control_are_keyed_by_its_rule(tmp_path, monkeypatch):
    from symsweep.sweep import systems

    def key(*overrides):
        return resolve_cell(compose_config(f"paths.data={tmp_path}", "transform=translate_x", *overrides)).key

    with_control, without = key(), key("control.initial_state=false")
    monkeypatch.setattr(systems, "CONFOUND_RULE", systems.CONFOUND_RULE + 1)
    assert key() != with_control and key("control.initial_state=false") == without


def test_run_batch_replays_only_the_steps_each_copy_has():
    sim = BilliardSim(horizon=20)
    obs = sim.observe(sim.reset(3, np.random.default_rng(0)))
    acts = np.zeros((3, 20, 2))
    steps = np.array([5, 20, 1])
    batch = run_batch(sim, None, 3, np.random.default_rng(0), 1, False, starts=Starts(obs, acts, steps))
    assert batch.lengths.tolist() == [5, 20, 1]


# ---------------------------------------------------------------------- the report


def _row(test: str, acc: float, verdict: str) -> Row:
    return Row("uav_wind", "rl", "rotate_z", acc, acc - 0.02, acc + 0.02, 0.5, verdict, 2000, 0.0, 1, 0.5, "", test=test)


def test_the_report_shows_the_modes_side_by_side_and_the_csv_has_a_test_column():
    rows = [_row("observational", 0.81, "asymmetric"), _row("replay", 0.50, "symmetric"),
            _row("interventional", 0.80, "asymmetric")]
    md = to_markdown(rows)
    assert "| transform | rl (observational) | rl (interventional) | rl (replay) |" in md
    assert "| rotate_z | 81.0 | 80.0 | **50.0**✓ |" in md
    header = to_csv(rows).splitlines()[0].split(",")
    assert header[:10] == ["env", "policy", "transform", "accuracy", "ci_low", "ci_high", "p_value", "verdict",
                           "n_test", "test"]
    assert "| transform | rl |" in to_markdown(rows[:1])  # one mode: the plain policy column


# ---------------------------------------------------------------------- end to end


@pytest.mark.slow
def test_a_sweep_over_the_three_modes_through_the_cli(tmp_path):
    """``test=observational,interventional,replay -m``: one row per mode, side by side, and
    the interventional rows neither confounded nor matched, the confounded observational one
    answered by its ``@intervened`` re-run (no ``@matched``); refused modes exit non-zero."""
    import csv

    from tests.helpers.cli import run_cli

    tiny = [*ONE_SPLIT, "data.n_traj=200", "discriminator.min_steps=40", "discriminator.max_steps=80", "experiment_name=modes",
            "sensitivity.enabled=false", "hydra/launcher=basic"]
    r = run_cli(["-m", "symsweep", "transform=identity,translate_x", "test=observational,interventional,replay", *tiny, "-m"],
                tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(tmp_path / "outputs/modes/table.csv") as fh:
        table = list(csv.DictReader(fh))
    assert {(row["transform"], row["test"]) for row in table if "@" not in row["transform"]} == {
        (t, m) for t in ("identity", "translate_x") for m in ("observational", "interventional", "replay")}
    raw = next(row for row in table if (row["transform"], row["test"]) == ("translate_x", "observational"))
    # a confounded cell's re-run is interventional, in the cell's own family; nothing is matched
    assert {(row["transform"], row["test"]) for row in table if "@" in row["transform"]} == (
        {("translate_x@intervened", "observational")} if raw["verdict"] == "confounded" else set())
    assert all(row["verdict"] != "confounded" for row in table if row["test"] != "observational")
    assert "| transform | random (observational) | random (interventional) | random (replay) |" in (
        tmp_path / "outputs/modes/table.md").read_text()
    assert list((tmp_path / "data/labelled/billiard/random/translate_x").glob("interventional/seed0-*.parquet"))
    refused = run_cli(["-m", "symsweep", "env=gymnasium", "env.id=Blackjack-v1", "test=replay",
                       "env.schema={frame: {dim: 1d, axes: [x]}, fields: {s: {kind: scalar, obs: [0]}}}", *tiny],
                      tmp_path)
    assert refused.returncode != 0 and "cannot start from given states" in refused.stdout + refused.stderr
    assert not (tmp_path / "data/rollouts/Blackjack-v1").exists()


def test_holm_runs_over_each_test_mode_apart():
    """A mode's verdicts must not weaken because other modes were swept beside it."""
    from symsweep.stages.report import _correct_for_sweep
    from symsweep.stages.spec import VerdictSpec

    def row(test: str, transform: str, p_eq: float) -> Row:
        r = Row("billiard", "random", transform, 0.5, 0.48, 0.52, 1.0, "", 2000, 0.0, 1, 0.5, "", test=test,
                p_equivalence=p_eq, trees_accuracy=0.5, learned=True, planted_rarity=0.02, planted_required=0.05)
        return r

    rows = [row("observational", "c4", 0.01), row("observational", "c2", 0.001)]
    rows += [row("interventional", t, 1e-3) for t in ("a", "b", "c", "d", "e", "f")]
    _correct_for_sweep(rows, [VerdictSpec()] * len(rows))
    assert [r.holm_family for r in rows] == [2, 2, 6, 6, 6, 6, 6, 6]
    assert rows[0].p_equivalence_adjusted == pytest.approx(0.01)  # not 0.01 x 8
    assert rows[0].verdict == "symmetric"


def test_the_initial_state_control_is_computed_once_for_starts_that_are_the_same_bytes(tmp_path):
    """For a fixed element g, the interventional and the replay cell both start class 0 from
    g s0 and class 1 from g s0': the control reads the same bytes, so the second cell reuses
    the first's result (one file), which is exactly what running it again gives."""
    sys_, trajs, schema = _billiard_data(600)
    disc = DiscriminatorConfig(min_steps=50, max_steps=100, eval_every=50, patience=50)
    test = TestSpec(discriminator=disc, verdict=VerdictSpec(), initial_state=True, seed=0, control_cache=tmp_path)
    found = {}
    for mode in (INTERVENTIONAL, REPLAY):
        spec = InterventionSpec(mode=mode, system=sys_, stride=1, batch=4096)
        data, _ = intervene(trajs, schema, parse_transform("c2", schema), 0, FRACTIONS, spec)
        x, lengths = padded_features(data.trajs, schema)
        found[mode] = (control_key(x, lengths, data, schema, test),
                       cached_initial_state_control(x, lengths, data, schema, test), (x, lengths, data))
    assert found[INTERVENTIONAL][0] == found[REPLAY][0]
    assert [p.name for p in tmp_path.glob("*.json")] == [f"{found[REPLAY][0]}.json"]
    x, lengths, data = found[REPLAY][2]
    assert found[REPLAY][1] == found[INTERVENTIONAL][1] == initial_state_control(x, lengths, data, schema, disc,
                                                                                   VerdictSpec(), 0)
    # Anything the control reads changes the key: a label, a start, a setting.
    flipped = Labelled(data.trajs, 1 - data.label, data.split)
    moved = x.copy()
    moved[0, 0, 0] += 1e-3
    keys = {control_key(x, lengths, flipped, schema, test), control_key(moved, lengths, data, schema, test),
            control_key(x, lengths, data, schema, replace(test, seed=1)), found[REPLAY][0]}
    assert len(keys) == 4
    # ... but a later step, which the control never reads, does not.
    later = x.copy()
    later[:, 1:] += 1.0
    assert control_key(later, lengths, data, schema, test) == found[REPLAY][0]


def test_a_damaged_cached_control_is_rebuilt_not_trusted(tmp_path):
    """A control file that is not one (truncated by hand, or an older format) is made again,
    with the same result, rather than failing the cell with a JSON error."""
    _, trajs, schema = _billiard_data(300)
    data = Labelled(trajs, (np.arange(trajs.n_traj) % 2).astype(np.int8),
                    np.repeat(np.arange(3, dtype=np.int8), [150, 30, 120]))
    disc = DiscriminatorConfig(min_steps=20, max_steps=40, eval_every=20, patience=20)
    test = TestSpec(discriminator=disc, verdict=VerdictSpec(), initial_state=True, seed=0, control_cache=tmp_path)
    x, lengths = padded_features(data.trajs, schema)
    first = cached_initial_state_control(x, lengths, data, schema, test)
    path = tmp_path / f"{control_key(x, lengths, data, schema, test)}.json"
    for damage in ('{"field": "all", "resu', '{"field": "all"}', '[]'):
        path.write_text(damage)
        assert cached_initial_state_control(x, lengths, data, schema, test) == first
    assert json.loads(path.read_text())["field"] == first[1]
