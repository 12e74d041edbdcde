"""config/SCHEMA.md documents every key the configuration loaders accept.

The loaders name their keys in `expect_keys({"a", "b", ...})` calls (src/ and apps/) and in the
key vectors `keys = {...}` of src/core/table_keys.cpp and src/core/testbed_config.cpp. Each such
name must appear in config/SCHEMA.md in backticks, either alone (`radius`) or as the last
component of a dotted key path (`propellant.tank.radius`, `beacons[].id`). Standard library only.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # tests/python/ -> the repository root
SCHEMA = ROOT / "config" / "SCHEMA.md"
KEY_VECTOR_FILES = ("src/core/table_keys.cpp", "src/core/testbed_config.cpp")
# Files whose keys the schema must cover; each must contribute keys, so a moved loader or a
# regex that no longer matches is noticed rather than passing on fewer keys.
EXPECTED_SOURCES = (
    "src/core/vehicle_config.cpp",
    "src/core/testbed_config.cpp",
    "src/core/table_keys.cpp",
    "src/plant/hardware_model.cpp",
    "src/plant/radio.cpp",
    "src/plant/scenario.cpp",
    "src/gnc/table_read.cpp",
    "src/estimation/pads_config.cpp",
    "src/estimation/bias_table.cpp",
    "apps/sphere_sim/campaign.cpp",
)
MIN_KEYS = 100  # distinct key names; the loaders have about 150

EXPECT_KEYS = re.compile(r"\bexpect_keys\s*\(\s*\{(?P<body>[^{}]*)\}", re.S)
KEY_VECTOR = re.compile(r"\bkeys\s*=\s*\{(?P<body>[^{}]*)\}", re.S)
STRING = re.compile(r'"((?:[^"\\\n]|\\.)*)"')
BACKTICKED = re.compile(r"`([^`\n]+)`")
PATH_COMPONENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\[[0-9]*\])?")


def _strip_comments(text: str) -> str:
    """C++ comments blanked out (line breaks kept, so offsets still give line numbers)."""
    out = re.sub(r"/\*.*?\*/", lambda m: re.sub(r"[^\n]", " ", m.group(0)), text, flags=re.S)
    return re.sub(r"//[^\n]*", lambda m: " " * len(m.group(0)), out)


def _keys_in(path: Path, pattern: re.Pattern[str]) -> list[tuple[str, str]]:
    """(key, "file:line") for every string literal in the braces of each match of `pattern`."""
    text = _strip_comments(path.read_text(encoding="utf-8"))
    rel = path.relative_to(ROOT).as_posix()
    found = []
    for m in pattern.finditer(text):
        start = m.start("body")
        for s in STRING.finditer(m.group("body")):
            line = text.count("\n", 0, start + s.start()) + 1
            found.append((s.group(1), f"{rel}:{line}"))
    return found


def scan_keys() -> dict[str, list[str]]:
    """Every key name the loaders accept → where it is named."""
    keys: dict[str, list[str]] = {}
    sources = sorted((ROOT / "src").rglob("*.cpp")) + sorted((ROOT / "apps").rglob("*.cpp"))
    for path in sources:
        for key, where in _keys_in(path, EXPECT_KEYS):
            keys.setdefault(key, []).append(where)
    for rel in KEY_VECTOR_FILES:
        for key, where in _keys_in(ROOT / rel, KEY_VECTOR):
            keys.setdefault(key, []).append(where)
    return keys


def documented_names(text: str) -> set[str]:
    """Names written in backticks: whole spans, and the last component of a dotted key path."""
    names = set()
    for m in BACKTICKED.finditer(text):
        span = m.group(1).strip()
        names.add(span)
        parts = span.split(".")
        if all(PATH_COMPONENT.fullmatch(p) for p in parts):
            names.add(re.sub(r"\[[0-9]*\]$", "", parts[-1]))
    return names


def test_scan_finds_the_loaders_keys():
    keys = scan_keys()
    assert len(keys) > MIN_KEYS, f"only {len(keys)} key names found: is the expect_keys pattern broken?"
    files = {where.rsplit(":", 1)[0] for places in keys.values() for where in places}
    missing_sources = [f for f in EXPECTED_SOURCES if f not in files]
    assert not missing_sources, f"no keys found in {missing_sources}"
    # A few keys from different loaders, multi-line lists included.
    for key in ("radius", "gyro_bias_walk", "transmitter_cone", "queue_capacity", "true_testbed",
                "reacquire_min_used", "calibration", "pads_master", "down", "bias"):
        assert key in keys, f"the scan missed '{key}'"


def test_schema_documents_every_key():
    assert SCHEMA.is_file(), f"{SCHEMA} is missing"
    documented = documented_names(SCHEMA.read_text(encoding="utf-8"))
    keys = scan_keys()
    missing = {k: v for k, v in sorted(keys.items()) if k not in documented}
    report = "\n".join(f"  `{k}` (named at {', '.join(v)})" for k, v in missing.items())
    if missing:
        print(f"config/SCHEMA.md does not document {len(missing)} key(s):\n{report}")
    assert not missing, f"config/SCHEMA.md does not document {len(missing)} key(s):\n{report}"
