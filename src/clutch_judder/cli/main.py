"""The ``clutch-judder`` command: wires the per-command modules, nothing else."""

from __future__ import annotations

import importlib

import typer

app = typer.Typer(
    name="clutch-judder",
    help="Predict clutch take-up judder from a lining's mu-v curve.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    add_completion=False,
)

# (module, attribute, name): a Typer sub-app or a command function.
_COMMANDS = [
    ("simulate", "simulate", "simulate"),
    ("run", "run", "run"),
    ("report", "report", "report"),
    ("materials", "app", "materials"),
    ("signoff", "signoff", "signoff"),
    ("regress", "regress", "regress"),
]


def _register() -> None:
    for module_name, attr, name in _COMMANDS:
        try:
            module = importlib.import_module(f"clutch_judder.cli.{module_name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"clutch_judder.cli.{module_name}":
                continue  # command not built yet
            raise
        obj = getattr(module, attr)
        if isinstance(obj, typer.Typer):
            app.add_typer(obj, name=name)
        else:
            app.command(name=name)(obj)


_register()

if __name__ == "__main__":
    app()
