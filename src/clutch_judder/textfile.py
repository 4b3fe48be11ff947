"""Thin alias of :mod:`clutch_judder.inputs.files` (the file guards), kept for old imports."""

from __future__ import annotations

import tomllib  # noqa: F401  (tests patch tomllib.loads through this module)

from clutch_judder.inputs.files import (MAX_FILE_BYTES, decode_text, line_of_offset,  # noqa: F401
                                        parse_toml, read_limited, read_text, read_toml)
