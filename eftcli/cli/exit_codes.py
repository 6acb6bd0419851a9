"""Exit codes of every ``eft`` command, defined once.

``0`` success; ``1`` a limit exceeded (a capacity check that fails: ``eft run`` stops what
is downstream of it); ``2`` bad input (a file, line, key or option named in one ``error:`` line);
``3`` an internal error (an exception eftcli did not foresee: a bug, printed as one
``internal error:`` line; never ``1``, which would read as a failed capacity check).
"""

EXIT_OK = 0
EXIT_LIMIT = 1
EXIT_INPUT = 2
EXIT_INTERNAL = 3
