"""Command-line interface: ``mobman`` and its subcommands.

The subcommands are ``reproduce``, ``run``, ``interaction``, ``faults``, ``stress``, ``sim-to-real``, ``interfaces``,
``avoidance``, ``sweep``, ``inspect`` and ``native``.

Every option is checked before any work is done or anything is printed. Errors are printed as one line, with
the options they name spelled as this command line's flags (:data:`API_FLAGS`), and the exit code is 2 (bad
input or a failed run); ``--debug`` shows the traceback instead.

Modules: :mod:`.app` (the parser of every command and :func:`main`), :mod:`.common` (what the commands share:
the parser class, the loader's and the plant, actuation and sensing flags, the output directory), one module per
command group, :mod:`.reproduce`, :mod:`.run`, :mod:`.studies` (``interaction``, ``faults``, ``stress``,
``sim-to-real``, ``interfaces``, ``avoidance``) and :mod:`.native_inspect` (``native``, ``inspect``); the
``sweep`` command is :mod:`mobman.studies.sweep.cli`.
"""

from mobman.cli.app import API_FLAGS, build_parser, main

__all__ = ["API_FLAGS", "build_parser", "main"]
