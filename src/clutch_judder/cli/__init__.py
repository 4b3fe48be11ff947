"""The command line: one small module per command, wired by ``cli/main.py``."""
