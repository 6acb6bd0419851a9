"""Exit codes of every ``eft`` command, defined once.

``0`` success; ``1`` a limit exceeded (a capacity check that fails: ``eft run`` stops what
is downstream of it); ``2`` bad input (a file, line, key or option named in one ``error:`` line).
"""

EXIT_OK = 0
EXIT_LIMIT = 1
EXIT_INPUT = 2
