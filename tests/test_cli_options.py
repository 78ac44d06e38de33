"""The options table every command line is built from: defaults shown from the config, given options applied to
their (nested) fields, and the one-line errors of the command table."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field

import pytest

from grasp_affordance.cli.options import Command, Option, add_commands, add_options, apply, given, run_main
from grasp_affordance.cli.parser import OneLineParser, count_or_all
from grasp_affordance.errors import InputError
from grasp_affordance.runs import TrainConfig

OPTIONS = {
    "episodes": Option("episodes", int, "episodes"),
    "eval_starts": Option("eval_starts", count_or_all, "starts", default="fifty"),
    "batch_size": Option("td3.batch_size", int, "batch"),
}


def test_help_shows_the_configs_defaults_and_given_options_set_their_fields() -> None:
    parser = argparse.ArgumentParser()
    add_options(parser, OPTIONS, TrainConfig)
    shown = " ".join(parser.format_help().split())
    assert "episodes (default: 5000)" in shown and "starts (default: fifty)" in shown
    assert "batch (default: 256)" in shown
    args = parser.parse_args(["--batch-size", "32", "--eval-starts", "all"])
    values = given(args, OPTIONS)
    assert values == {"eval_starts": "all", "batch_size": 32}
    config = apply(TrainConfig(), values, OPTIONS)
    assert (config.td3.batch_size, config.eval_starts, config.episodes) == (32, None, 5000)
    with pytest.raises(InputError, match="episodes must be at least 1"):
        apply(TrainConfig(), {"episodes": 0}, OPTIONS)


def test_a_command_tables_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    def fail(args: argparse.Namespace) -> int:
        raise InputError("no such thing")

    def spelled(args: argparse.Namespace, given: set[str]) -> int:
        print(sorted(given))
        return 0

    commands = {
        "fail": Command("fails", lambda p: None, fail),
        "spell": Command(
            "prints what was given", lambda p: add_options(p, OPTIONS, TrainConfig), spelled, True
        ),
    }
    parser = OneLineParser(prog="tool")
    add_commands(parser, commands)
    assert run_main("tool", parser, commands, ["fail"]) == 2
    assert capsys.readouterr().err == "tool fail: error: no such thing\n"
    assert run_main("tool", parser, commands, ["spell", "--episodes", "5000"]) == 0
    assert capsys.readouterr().out == "['episodes']\n"
    assert run_main("tool", parser, commands, []) == 2


@dataclass(frozen=True)
class Room:
    horizon: int = 50


@dataclass(frozen=True)
class Setup:
    hindsight: bool = True
    small: Room = field(default_factory=Room)
    large: Room = field(default_factory=lambda: Room(200))


def test_switches_aliases_groups_and_labelled_defaults() -> None:
    options = {
        "no_hindsight": Option("hindsight", bool, "no relabelled copies", switch=False),
        "horizon": Option("{label}.horizon", int, "steps", aliases=("--max-steps",)),
        "out": Option("out", str, "file", group="sink", default="none"),
        "spawn": Option("spawn", bool, "viewer", switch=True, group="sink"),
    }
    parser = OneLineParser(prog="tool")
    add_options(parser, options, lambda: {"small": Setup(), "large": Setup()})
    assert "steps (default: small: 50, large: 200)" in " ".join(parser.format_help().split())
    args = parser.parse_args(["--no-hindsight", "--max-steps", "7", "--spawn"])
    values = given(args, options)
    assert values == {"no_hindsight": False, "horizon": 7, "spawn": True}
    del values["spawn"]
    assert apply(Setup(), values, options, label="large") == Setup(False, Room(), Room(7))
    with pytest.raises(ValueError, match="with a label"):
        apply(Setup(), values, options)
    with pytest.raises(SystemExit):
        parser.parse_args(["--out", "x", "--spawn"])
    # A labelled field that no config has is a mistake in the table, not a default left out.
    typo = OneLineParser(prog="tool")
    add_options(typo, {"horizon": Option("{label}.horizn", int, "steps")}, lambda: {"small": Setup()})
    with pytest.raises(AttributeError, match="field of none of small"):
        typo.format_help()


@pytest.mark.parametrize("cli", ["grasp_affordance.cli.main", "hrl.cli"])
def test_every_commands_help_renders_with_its_defaults(cli: str) -> None:
    import importlib

    module = importlib.import_module(cli)
    parser = module.build_parser()
    for name in module.COMMANDS:
        with pytest.raises(SystemExit) as stop:
            parser.parse_args([name, "--help"])
        assert stop.value.code == 0, name


def test_hrl_help_needs_no_torch_and_the_package_api_resolves_on_use() -> None:
    import subprocess
    import sys

    import hrl

    light = "import sys, hrl.cli; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", light], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
    for name in hrl.__all__:  # each name of the API is where the table says
        assert getattr(hrl, name) is not None, name
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        hrl.nothing  # noqa: B018
