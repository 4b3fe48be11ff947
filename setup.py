"""Build hook: record the git revision of the checkout a wheel is built from.

``pip install .`` from a checkout builds a wheel in which ``clutch_judder/_revision.txt``
holds ``git rev-parse HEAD`` (``-dirty`` if the tree had changes), so an installed tool
that is no longer beside its ``.git`` still records where it came from
(``archive.git_revision``). Without git (an sdist), nothing is written and the provenance
states the installed version instead. Everything else is in pyproject.toml.
"""

import subprocess
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

REVISION_FILE = "_revision.txt"


def _git(*args: str) -> str:
    try:
        done = subprocess.run(["git", "-C", str(Path(__file__).parent), *args],
                              capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return ""
    return done.stdout.strip() if done.returncode == 0 else ""


class BuildWithRevision(build_py):
    """build_py that also writes the checkout's revision into the built package."""

    def run(self):
        super().run()
        head = _git("rev-parse", "HEAD")
        if head:
            dirty = "-dirty" if _git("status", "--porcelain", "--untracked-files=no") else ""
            target = Path(self.build_lib) / "clutch_judder" / REVISION_FILE
            target.write_text(head + dirty + "\n", encoding="utf-8")


setup(cmdclass={"build_py": BuildWithRevision})
