"""The docs' command lines and links still work: composed and parsed, never run.

Every ``python -m symsweep ...`` line of README.md and docs/*.md (fenced or inline) is composed
with Hydra's compose API on ``conf/``, as the command's own Hydra app would compose it, and
every ``python -m symsweep.<cmd> ...`` line whose command takes argparse options is parsed by
that command's own parser. An unknown override, config name or option fails. A line shown
failing on purpose carries ``# fails: <why>`` and is skipped. Every relative link, and every
``#anchor`` by GitHub's heading slugs, must resolve.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
from collections.abc import Iterator
from pathlib import Path
from unittest import mock

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser

from symsweep.sweep.grid import config_dir
from tests.helpers import docs
from tests.helpers.docs import Command

# Commands that compose a Hydra config from their arguments (symsweep.evaluate expands a
# multirun's cells, symsweep.train composes one recipe), and those with an argparse parser.
# Each Hydra command and its primary config (symsweep.search composes conf/search.yaml).
HYDRA = {"symsweep": "config", "symsweep.train": "config", "symsweep.evaluate": "config",
         "symsweep.search": "search"}
ARGPARSE = {"symsweep.report": "symsweep.report", "symsweep.compare": "symsweep.compare",
            "symsweep.export": "symsweep.export", "symsweep.schema": "symsweep.schema.help",
            "symsweep.data.record_minari": "symsweep.data.record_minari"}
MULTIRUN_FLAGS = {"-m", "--multirun"}
CONF = config_dir()


@pytest.fixture(scope="module")
def hydra_conf() -> Iterator[None]:
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        yield


def _is_group(key: str) -> bool:
    name = key.lstrip("+~")
    return (CONF / name).is_dir() or name.startswith("hydra/")


def _fill(word: str) -> str:
    """``+train=<recipe>``: the group's first option stands in for what the reader fills in."""
    key, _, _ = word.partition("=")
    if not _is_group(key.partition("@")[0]):
        raise ValueError(f"{word}: a placeholder value for {key}, which is not a config group")
    options = sorted(p.stem for p in (CONF / key.lstrip("+~")).glob("*.yaml"))
    return f"{key}={options[0]}"


def _jobs(args: tuple[str, ...]) -> tuple[list[str], list[tuple[str, str]]]:
    """What to check of one command line: its first job (each sweep at its first value), to
    compose, and the (group, option) of every other value of a swept config group, which must
    exist. Linear in the values, not their product: compose, never run."""
    flags = [a for a in args if a.startswith("-") and a not in MULTIRUN_FLAGS]
    if flags:
        raise ValueError(f"option {' '.join(flags)}: the docs test composes overrides only")
    words = [_fill(a) if docs.placeholder(a) else a for a in args if a not in MULTIRUN_FLAGS]
    first: dict[str, str] = {}
    options: list[tuple[str, str]] = []
    for o in OverridesParser.create().parse_overrides(words):
        key = o.get_key_element()
        if not o.is_sweep_override():
            first[key] = o.input_line
        elif o.is_discrete_sweep():
            values = list(o.sweep_string_iterator())
            first[key] = f"{key}={values[0]}"
            options = [x for x in options if x[0] != key.lstrip("+~")]  # a later override replaces it
            if _is_group(key.partition("@")[0]):
                options += [(key.lstrip("+~").partition("@")[0], v) for v in values[1:]]
        else:
            raise ValueError(f"{o.input_line}: the basic sweeper sweeps lists and ranges, not intervals")
    return list(first.values()), options


def _first_line(e: BaseException) -> str:
    text = str(e).strip() or type(e).__name__
    return f"{type(e).__name__}: {text.splitlines()[0]}"


def check_hydra(cmd: Command, cache: dict[tuple[str, ...], str | None]) -> str | None:
    """Why the line does not compose (None if it does, and every swept option exists)."""
    try:
        job, options = _jobs(cmd.args)
    except Exception as e:  # the override grammar's own errors, and the ones above
        return _first_line(e)
    key = (cmd.module, *job)
    if key not in cache:
        try:
            compose(HYDRA[cmd.module], overrides=job, return_hydra_config=True)
            cache[key] = None
        except Exception as e:  # Hydra's missing-config, override and interpolation errors
            cache[key] = f"{' '.join(job)}: {_first_line(e)}"
    if cache[key]:
        return cache[key]
    loader = GlobalHydra.instance().config_loader()
    for group, option in options:
        known = loader.get_group_options(group)
        if option not in known:
            return f"{group}={option}: no such option in {group}/ (known: {', '.join(known)})"
    return None


class _Parsed(Exception):
    """Raised by the command's own parser once it has parsed: the command itself never runs."""


def check_argparse(cmd: Command) -> str | None:
    """Why the command's own argparse parser rejects the line (None if it parses)."""
    module = importlib.import_module(ARGPARSE[cmd.module])
    if not cmd.args:
        return None  # the command named in prose: that it imports is the check
    parse = argparse.ArgumentParser.parse_args

    def parse_then_stop(self, args=None, namespace=None):
        raise _Parsed(parse(self, args, namespace))

    args = ["x" if docs.placeholder(a) else a for a in cmd.args]
    err = io.StringIO()
    with mock.patch.object(argparse.ArgumentParser, "parse_args", parse_then_stop), contextlib.redirect_stderr(err):
        try:
            module.main(args)
        except _Parsed:
            return None
        except SystemExit:
            return err.getvalue().strip().splitlines()[-1]
    return "main() returned before parsing its arguments"


def check(cmd: Command, cache: dict) -> str | None:
    if cmd.error:
        return cmd.error
    if cmd.module in HYDRA:
        return check_hydra(cmd, cache)
    if cmd.module in ARGPARSE:
        return check_argparse(cmd)
    return f"{cmd.module}: no such command (known: {', '.join(sorted(set(HYDRA) | set(ARGPARSE)))})"


def test_every_command_line_in_the_docs_composes_or_parses(hydra_conf):
    found = docs.commands()
    assert len(found) >= 60, len(found)  # the README and docs/ show dozens: the reader found them
    cache: dict = {}
    broken = [f"{c.where}\n    -> {why}" for c in found if (why := check(c, cache))]
    assert not broken, "\n".join(broken)


def test_every_relative_link_and_anchor_resolves():
    broken = [f"{doc.relative_to(docs.ROOT)}:{line}: ({target}) {why}"
              for doc in docs.DOCS for line, target in docs.links(doc)
              if (why := docs.broken_link(doc, target))]
    assert not broken, "\n".join(broken)


def _doc(tmp_path: Path, text: str) -> Path:
    (tmp_path / "docs").mkdir(exist_ok=True)
    path = tmp_path / "docs" / "x.md"
    path.write_text(text)
    return path


def test_the_checker_rejects_unknown_overrides_options_and_config_names(hydra_conf, tmp_path, monkeypatch):
    monkeypatch.setattr(docs, "ROOT", tmp_path)
    doc = _doc(tmp_path, "\n".join([
        "```bash",
        "python -m symsweep +experiment=quick data.n_trajectories=10 -m   # an unknown key",
        "python -m symsweep +experiment=quick transform=c4,c77 -m        # an unknown option, second in a sweep",
        "python -m symsweep +experiment=quik -m",
        "python -m symsweep +experiment=quick \\",
        "    hydra.launcher.n_job=1 -m",
        "python -m symsweep.export quick --env billiard --policy random --tset replay",
        "python -m symsweep.report",
        "python -m symsweep +experiment=nope -m   # fails: shown failing on purpose",
        "```",
        "and inline: `python -m symsweep.train +train=uav_rll`, `python -m symsweep.nope x`.",
        "These hold: `python -m symsweep +experiment=quick seed=0,1 transform=rotate_by 'transform.angle=range(0,10,5)' -m`,",
        "`python -m symsweep.train +train=<recipe>`, `python -m symsweep.compare <experiment> --baseline <id>`.",
    ]))
    found = docs.commands([doc])
    assert [c.line for c in found] == [2, 3, 4, 5, 7, 8, 11, 11, 12, 13, 13]
    results = [check(c, {}) for c in found]
    assert "Could not override 'data.n_trajectories'" in results[0]
    assert "transform=c77: no such option" in results[1] and "experiment/quik" in results[2]
    assert "hydra.launcher.n_job" in results[3]
    assert "unrecognized arguments: --tset replay" in results[4]
    assert results[5] is None  # a command named in prose
    assert "train/uav_rll" in results[6] and "no such command" in results[7]
    assert results[8:] == [None, None, None]


def test_slugs_and_links_follow_githubs_rules(tmp_path, monkeypatch):
    monkeypatch.setattr(docs, "ROOT", tmp_path)
    assert docs.slug("At 10,000 trajectories per policy") == "at-10000-trajectories-per-policy"
    assert docs.slug("Calibration (measured)") == "calibration-measured"
    assert docs.slug("`python -m symsweep.compare`: what changed") == "python--m-symsweepcompare-what-changed"
    assert docs.slug("The [pusher](pusher.md) & C_N") == "the-pusher--c_n"
    doc = _doc(tmp_path, "# Top\n\n## Top\n\n```bash\n# not a heading\n```\n"
                         "[a](#top-1) [b](#not-a-heading) [c](x.md#top) [d](missing.md) [e](https://x.org/#y)\n")
    assert docs.anchors(doc) == {"top", "top-1"}
    targets = [t for _, t in docs.links(doc)]
    assert [docs.broken_link(doc, t) for t in targets] == [
        None, f"#not-a-heading: no such heading in {doc.relative_to(docs.ROOT)}", None, "missing.md: no such file", None]
