"""The one input layer: every file the tool reads goes through here.

- :mod:`~clutch_judder.inputs.files`: the same guards for every file (missing, not regular,
  over 1 MiB, empty, binary, not UTF-8, TOML syntax with its line).
- :mod:`~clutch_judder.inputs.locate`: the one key-to-line locator of TOML fields.
- :mod:`~clutch_judder.inputs.fields`: :class:`Document` (errors name file, field, line and
  reason: ``InputError(source, field, reason, line)``, one line ``path[:line]: field:
  reason``), declarative :class:`Spec` s of a table's keys, typed value checks.

The file formats themselves live with their loaders: ``materials/toml_file.py`` (material TOML)
and ``materials/supplier_csv.py`` (a rig CSV), ``campaign/`` (``campaign/schema.py`` declares its
keys), ``model/vehicle.py``, the policy parser, ``regress.read_baseline`` and
``archive.read_archive``.
"""

from clutch_judder.inputs.fields import Document, Spec, optional, type_name  # noqa: F401
from clutch_judder.inputs.files import read_limited, read_text, read_toml  # noqa: F401
