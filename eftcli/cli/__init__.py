"""The ``eft`` command line: a thin typer layer over the :mod:`eftcli` library.

Each module here parses options, calls one library function, prints a summary and
writes files.  Library errors (:class:`eftcli.errors.EftError`) become a one-line
message and exit code 2 in one place, :class:`eftcli.cli.main.EftGroup`.
"""
