"""Fuzzing of every eftcli reader (see fuzz/targets.py; `make fuzz` runs fuzz/run.py)."""
