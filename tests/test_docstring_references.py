"""Every ``:func:`hallsnap....``` (and class, meth, mod, attr, data) reference resolves."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "hallsnap"
ROLE = re.compile(r":(?:func|class|meth|mod|attr|data|exc):`~?(hallsnap(?:\.\w+)+)`")


def references() -> list[tuple[str, str]]:
    found = set()
    for path in sorted(SRC.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        found |= {(str(path.relative_to(SRC)), m) for m in ROLE.findall(text)}
    return sorted(found)


def resolves(name: str) -> bool:
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            if not hasattr(obj, attr):
                slots = getattr(obj, "__dataclass_fields__", {})
                if attr not in slots:
                    return False
                obj = slots[attr]
                continue
            obj = getattr(obj, attr)
        return True
    return False


@pytest.mark.parametrize(("where", "name"), references())
def test_reference_resolves(where: str, name: str) -> None:
    assert resolves(name), f"{where}: {name} does not exist"
