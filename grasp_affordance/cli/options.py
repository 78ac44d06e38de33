"""How every command line is built: one table of options over a config dataclass, and one table of commands.

An :class:`Option` names the config field it sets (dotted into nested configs); :func:`add_options` adds a
table's options to a parser, each defaulting to ``None`` so that the command sees what was given, with its
help ending in the default read from the config (imported only when help is shown, so that ``--help`` stays
instant). Where the config depends on a choice (FourRooms or Montezuma), the defaults are one config per label
and a field may say ``{label}`` for the chosen one. :func:`given` collects what a command line spelled out and
:func:`apply` sets it on a config. A :class:`Command` table makes the sub-commands (:func:`add_commands`), and
:func:`run_main` parses and dispatches by it: bad input is one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import functools
import inspect
import sys
from collections.abc import Callable, Mapping, Sequence
from types import SimpleNamespace
from typing import Any, NamedTuple, TypeVar

from grasp_affordance.cli.parser import explicit_options
from grasp_affordance.errors import GraspAffordanceError

C = TypeVar("C")


class Option(NamedTuple):
    """A command-line option and the config setting it sets."""

    field: str
    """The setting: a field of the command's config, dotted into a nested one (``td3.batch_size``)."""
    kind: Callable[[str], Any]
    """Parses the option's text."""
    help: str
    """What it does (its default is added to ``--help``)."""
    choices: tuple[str, ...] | None = None
    """The values it accepts, when it is a name."""
    default: str | None = None
    """The default to show in ``--help`` when it is not the config's."""
    many: bool = False
    """It takes one or more values (a sweep's grid)."""
    metavar: str | None = None
    """Its value's name in ``--help``, when not the option's."""
    switch: bool | None = None
    """The option takes no value and sets its field to this (``--no-hindsight`` sets ``hindsight`` False)."""
    aliases: tuple[str, ...] = ()
    """Other spellings of the option (``--learner`` beside ``--method``)."""
    group: str | None = None
    """Options of one group exclude each other."""
    required: bool = False
    """The command cannot run without it (in a group: without one of the group's)."""
    bare: str | None = None
    """The value when the option is given without one (``--rerun-connect`` alone: the local viewer)."""


Options = Mapping[str, Option]
"""Option name (``--`` + the name with ``-`` for ``_``) -> option."""


LABEL = "{label}"
"""Stands, in an option's field, for the label of the config the command chose (``{label}.horizon``)."""


def _config_value(config: Any, field: str) -> Any:
    return functools.reduce(getattr, field.split("."), config)


def _text(value: Any) -> str:
    if value is None or value == ():
        return "none"
    return " ".join(map(str, value)) if isinstance(value, (tuple, list)) else str(value)


class _DefaultsHelp(argparse.HelpFormatter):
    """Appends to a table option's help the default :func:`add_options` attached to it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        shown: Callable[[], str] | None = getattr(action, "shown_default", None)
        return (action.help or "") if shown is None else f"{action.help} (default: {shown()})"


def _shown(option: Option, defaults: Callable[[], Any]) -> Callable[[], str]:
    def text() -> str:
        if option.default is not None:
            return option.default
        configs = defaults()
        if not isinstance(configs, Mapping):
            return _text(_config_value(configs, option.field))
        values: dict[str, str] = {}
        for label, config in configs.items():
            try:
                values[label] = _text(_config_value(config, option.field.replace(LABEL, label)))
            except AttributeError:  # a label that does not take the option (a benchmark without it)
                continue
        if not values:  # a field no config has: a mistake in the table, not a default to leave out
            raise AttributeError(f"option {option.field!r} is a field of none of {', '.join(configs)}")
        if len(values) == len(configs) and len(set(values.values())) == 1:
            return next(iter(values.values()))
        return ", ".join(f"{label}: {value}" for label, value in values.items())

    return text


def add_options(parser: argparse.ArgumentParser, options: Options, defaults: Callable[[], Any]) -> None:
    """``options`` on ``parser``, each defaulting to ``None``; ``--help`` shows each one's ``default`` or else
    its field's value in ``defaults()``: the config a command starts from, or a mapping of labels to configs
    (one default shown per label that has the field, unless every label has the same)."""
    parser.formatter_class = _DefaultsHelp
    groups: dict[str, argparse._MutuallyExclusiveGroup] = {}
    for name, option in options.items():
        target: argparse.ArgumentParser | argparse._MutuallyExclusiveGroup = parser
        if option.group is not None:
            if option.group not in groups:
                groups[option.group] = parser.add_mutually_exclusive_group()
            target = groups[option.group]
            target.required |= option.required
        flags = (f"--{name.replace('_', '-')}", *option.aliases)
        kwargs: dict[str, Any] = {"dest": name, "default": None, "help": option.help}
        if option.group is None and option.required:
            kwargs["required"] = True
        if option.switch is not None:
            kwargs.update(action="store_const", const=option.switch)
        else:
            kwargs.update(type=option.kind, choices=option.choices, metavar=option.metavar)
            if option.many:
                kwargs["nargs"] = "+"
            elif option.bare is not None:
                kwargs.update(nargs="?", const=option.bare)
        action = target.add_argument(*flags, **kwargs)
        needed = option.required or (option.group is not None and groups[option.group].required)
        if option.switch is None and not needed:
            action.shown_default = _shown(option, defaults)  # type: ignore[attr-defined]


def signature_defaults(function: Callable[..., Any]) -> SimpleNamespace:
    """The keyword defaults of ``function``, read as a config: the defaults ``--help`` shows for a table whose
    options are that function's keywords."""
    parameters = inspect.signature(function).parameters.values()
    return SimpleNamespace(**{p.name: p.default for p in parameters if p.default is not p.empty})


def given(args: argparse.Namespace, options: Options) -> dict[str, Any]:
    """The options of ``options`` that ``args`` holds a value for, by name."""
    return {name: getattr(args, name) for name in options if getattr(args, name) is not None}


def apply(config: C, values: Mapping[str, Any], options: Options, label: str | None = None) -> C:
    """``config`` with each option of ``values`` (by name, as :func:`given` returns them) set on its field
    (``{label}`` in a field read as ``label``), ``"all"`` standing for ``None``, and validated again."""
    from grasp_affordance.runs.config import config_from_dict, config_to_dict

    data = config_to_dict(config)
    for name, value in values.items():
        field = options[name].field
        if LABEL in field:
            if label is None:
                raise ValueError(f"option {name!r} sets {field!r}: apply it with a label")
            field = field.replace(LABEL, label)
        *parents, last = field.split(".")
        target = data
        for part in parents:
            target = target[part]
        target[last] = None if value == "all" else value
    return config_from_dict(type(config), data)


class Command(NamedTuple):
    """A sub-command: its one-line help, its options and what runs it."""

    help: str
    """One line for the command list and the command's ``--help``."""
    add_arguments: Callable[[argparse.ArgumentParser], None]
    """Adds its options to its parser."""
    run: Callable[..., int]
    """Runs it on the parsed arguments (and, with ``spelled``, the options the command line spelled out);
    returns the exit code."""
    spelled: bool = False
    """``run`` also takes the destinations of the options given (a resumed run may be given only some)."""


Commands = Mapping[str, Command]
"""Sub-command name -> command, in the order ``--help`` lists them."""


def add_commands(parser: argparse.ArgumentParser, commands: Commands) -> None:
    """Every command of ``commands`` as a sub-command of ``parser`` (chosen one under ``args.command``)."""
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, command in commands.items():
        command.add_arguments(sub.add_parser(name, help=command.help, description=command.help))


def run_main(
    prog: str, parser: argparse.ArgumentParser, commands: Commands, argv: Sequence[str] | None
) -> int:
    """Parse ``argv`` with ``parser`` (built with :func:`add_commands`) and run the chosen command; returns the
    exit code. Bad input (a ``GraspAffordanceError``, a refused file) is one line on stderr and exit code 2,
    never a traceback."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version, or a usage error already printed as one line
        return stop.code if isinstance(stop.code, int) else 2
    if args.command is None:
        parser.print_help()
        return 2
    command = commands[args.command]
    try:
        if command.spelled:
            return command.run(args, explicit_options(command.add_arguments, argv[1:]))
        return command.run(args)
    except GraspAffordanceError as exc:
        print(f"{prog} {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        # A file system refusal found only while writing (a full disk, a folder made read-only meanwhile).
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"{prog} {args.command}: error: cannot access{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog} {args.command}: interrupted", file=sys.stderr)
        return 130


__all__ = [
    "LABEL",
    "Command",
    "Commands",
    "Option",
    "Options",
    "add_commands",
    "add_options",
    "apply",
    "given",
    "run_main",
    "signature_defaults",
]
