"""Exit codes of every ``eft`` command, defined once.

``0`` success; ``1`` a limit exceeded (a capacity check that fails: the Makefile stops the
chain); ``2`` bad input (a file, line, key or option named in one ``error:`` line).
"""

EXIT_OK = 0
EXIT_LIMIT = 1
EXIT_INPUT = 2
