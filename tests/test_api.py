"""The Python API (exopin.api, the ``exopin`` namespace): its doctests, the README's example, and
that it is the command line's code path (the same numbers, bit for bit), not a second one."""

from __future__ import annotations

import doctest
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

import exopin
import exopin.api
from exopin.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("module", [exopin, exopin.api], ids=["exopin", "exopin.api"])
def test_the_docstring_examples_run(module):
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    result = doctest.testmod(module, extraglobs={"exopin": exopin}, optionflags=flags)
    assert result.failed == 0
    assert result.attempted >= (2 if module is exopin else 12)  # the examples were found and run


def test_every_public_name_resolves_and_unknown_names_are_refused():
    for name in exopin.__all__:
        assert getattr(exopin, name) is not None, name
    assert set(exopin.__all__) <= set(dir(exopin))
    assert exopin.load_robot is __import__("exopin.model.robot").model.robot.load_robot
    with pytest.raises(AttributeError, match="no_such_thing"):
        exopin.no_such_thing  # noqa: B018


def test_keywords_set_their_configuration_keys_and_overrides_win():
    values = {
        "trajectory": "second",
        "duration": 3.5,
        "uncertainty": 0.1,
        "seed": 7,
        "patient": "passive",
    }
    config = exopin.Scenario(**values).config
    for keyword, value in values.items():
        table, key = exopin.KEYWORDS[keyword].split(".")
        assert config[table][key] == value, keyword
    config = exopin.Scenario(seed=7, overrides={"scenario.seed": 9}).config
    assert config["scenario"]["seed"] == 9
    with pytest.raises(ConfigError, match="'speed'"):
        exopin.Scenario(speed=2.0)
    with pytest.raises(ConfigError, match="scenario.duration"):
        exopin.Scenario(duration=-1.0)


def test_a_file_and_keywords_merge_over_the_defaults(tmp_path):
    file = tmp_path / "mine.toml"
    file.write_text("[scenario]\nseed = 4\nduration = 3.0\n")
    scenario = exopin.Scenario(
        file, duration=2.0, urdf=ROOT / "urdf" / "exo_leg_2dof_sagittal.urdf"
    )
    assert scenario.files == [str(file)]
    assert (scenario.config["scenario"]["seed"], scenario.config["scenario"]["duration"]) == (
        4,
        2.0,
    )


def test_the_api_gives_the_command_lines_numbers_bit_for_bit():
    from exopin.io.config import load_config
    from exopin.simulation.comparison import run_comparison

    names = ["imp-asmc", "smc"]
    results = exopin.simulate(names, duration=0.4, seed=5)
    config = load_config(None, {"scenario.duration": 0.4, "scenario.seed": 5})
    direct = run_comparison(config, names, workers=1)
    assert list(results.metrics) == names
    assert json.dumps(results.metrics) == json.dumps(direct.metrics)  # every float, exactly
    for name in names:
        for signal in ("q", "qd", "tau", "tau_e"):
            a, b = getattr(results.logs[name], signal), getattr(direct.logs[name], signal)
            np.testing.assert_array_equal(a, b)


def test_results_save_writes_what_to_json_returns(tmp_path):
    results = exopin.simulate("ctc", duration=0.3, seed=2)
    paths = results.save(tmp_path / "out", plots=False)
    assert tmp_path / "out" / "metrics.json" in paths
    saved = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert (
        saved["controllers"]["ctc"]["rms_error_deg"]
        == results.to_json()["controllers"]["ctc"]["rms_error_deg"]
    )
    assert "ctc" in results.table() and repr(results).startswith("Results(ctc;")


def _readme_example() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## In Python", 1)
    assert len(section) == 2, "the README has no '## In Python' section"
    match = re.search(r"```python\n(.*?)```", section[1], re.S)
    assert match, "the README's '## In Python' section has no python block"
    return match.group(1)


def test_the_readmes_example_is_short_and_runs(tmp_path, monkeypatch):
    code = _readme_example()
    assert len(code.strip().splitlines()) <= 15
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - the README's own example
    assert set(namespace["results"].metrics) == {"imp-asmc", "asmc", "ctc"}
    assert namespace["design"].certified
    assert sorted(p.name for p in (tmp_path / "figures").glob("*.png"))  # some figures drawn
    page = tmp_path / "gait.html"
    assert page.stat().st_size > 100_000 and b"<html" in page.read_bytes()[:2000].lower()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]  # no staging left behind
