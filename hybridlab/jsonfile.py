"""Reading a JSON file named on the command line: every way it can fail is one ConfigError naming it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hybridlab.errors import ConfigError


def read_json(path: Path, where: str) -> Any:
    """The parsed content of `path`; `where` names it in the error (e.g. "--lab")."""
    try:
        return json.loads(Path(path).read_text())
    except OSError as e:
        raise ConfigError(f"{where} {path}: {e.strerror}") from None
    except json.JSONDecodeError as e:
        raise ConfigError(f"{where} {path}: not valid JSON ({e.msg} at line {e.lineno})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{where} {path}: not UTF-8 text (expected JSON)") from None
